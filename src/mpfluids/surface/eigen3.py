"""Eigen-decomposition of symmetric 3x3 matrices inside numba kernels (cyclic Jacobi).

Used by the anisotropic kernels (the covariance's principal axes, Eq. 29) and by the
narrow band (the largest semi-axis of a support ellipsoid). A device function: called
from other ``@njit`` code on scratch arrays, so it allocates nothing.
"""

from __future__ import annotations

import math

import numba as nb

__all__ = ["jacobi_eigen3"]


@nb.njit(cache=True)
def jacobi_eigen3(a, v):
    """Eigen-decomposition of a symmetric 3x3 ``a`` in place: diag(a) = eigenvalues, columns of v = vectors.

    Parameters
    ----------
    a : ndarray, shape (3, 3), float64
        Symmetric matrix; overwritten, its diagonal holds the eigenvalues on return (unordered).
    v : ndarray, shape (3, 3), float64
        Output: the eigenvectors as columns (orthonormal).

    Returns
    -------
    None (in place).
    """
    for p in range(3):
        for q in range(3):
            v[p, q] = 1.0 if p == q else 0.0
    for _sweep in range(50):
        off = a[0, 1] ** 2 + a[0, 2] ** 2 + a[1, 2] ** 2
        scale = a[0, 0] ** 2 + a[1, 1] ** 2 + a[2, 2] ** 2
        if off <= 1e-30 * scale or off == 0.0:
            break
        for pq in range(3):
            p = 0 if pq < 2 else 1
            q = 2 if pq > 0 else 1
            apq = a[p, q]
            if apq == 0.0:
                continue
            theta = (a[q, q] - a[p, p]) / (2.0 * apq)
            if abs(theta) > 1e150:
                t = 0.5 / theta
            else:
                t = (1.0 if theta >= 0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1.0))
            c = 1.0 / math.sqrt(t * t + 1.0)
            s = t * c
            for k in range(3):
                akp = a[k, p]
                akq = a[k, q]
                a[k, p] = c * akp - s * akq
                a[k, q] = s * akp + c * akq
            for k in range(3):
                apk = a[p, k]
                aqk = a[q, k]
                a[p, k] = c * apk - s * aqk
                a[q, k] = s * apk + c * aqk
            for k in range(3):
                vkp = v[k, p]
                vkq = v[k, q]
                v[k, p] = c * vkp - s * vkq
                v[k, q] = s * vkp + c * vkq
