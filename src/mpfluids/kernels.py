"""Cubic spline SPH kernel with compact support radius ``h``.

The form SPlisHSPlasH uses (METHOD-NOTES, "Kernel"): with q = r / h and
k = 8 / (pi h^3),

    W(q) = k (6 q^3 - 6 q^2 + 1)   for 0 <= q <= 1/2
    W(q) = 2 k (1 - q)^3           for 1/2 < q <= 1
    W(q) = 0                        beyond.

``h`` is the *support radius* (the paper's Tables 1 and 2: h = 0.2 m for d = 0.1 m),
not the smoothing length of some other texts. The scalar ``@njit`` functions are
shared by the simulation and the surface stages; the array wrappers are for tests and
users.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

__all__ = ["cubic_w", "cubic_dw", "kernel_value", "kernel_gradient", "lattice_number_density"]


@nb.njit(cache=True, fastmath=False, inline="always")
def cubic_w(r: float, h: float) -> float:
    """Kernel value W(r, h) [1/m^3] for a distance r [m] and support radius h [m]."""
    q = r / h
    k = 8.0 / (math.pi * h * h * h)
    if q <= 0.5:
        return k * (6.0 * q * q * q - 6.0 * q * q + 1.0)
    if q <= 1.0:
        f = 1.0 - q
        return 2.0 * k * f * f * f
    return 0.0


@nb.njit(cache=True, fastmath=False, inline="always")
def cubic_dw(r: float, h: float) -> float:
    """Radial derivative dW/dr [1/m^4]; the gradient is ``cubic_dw(r, h) * r_vec / r``."""
    q = r / h
    k = 8.0 / (math.pi * h * h * h)
    if q <= 0.5:
        return k * (18.0 * q * q - 12.0 * q) / h
    if q <= 1.0:
        f = 1.0 - q
        return -6.0 * k * f * f / h
    return 0.0


def kernel_value(r, h: float) -> np.ndarray:
    """Vectorised W for an array of distances.

    Parameters
    ----------
    r : array_like, any shape
        Distances [m], non-negative.
    h : float
        Support radius [m], positive.

    Returns
    -------
    ndarray, same shape as ``r``, [1/m^3].
    """
    if not h > 0:
        raise ValueError(f"support radius h must be positive, got {h!r}")
    r = np.asarray(r, dtype=np.float64)
    q = r / h
    k = 8.0 / (np.pi * h**3)
    inner = k * (6.0 * q**3 - 6.0 * q**2 + 1.0)
    outer = 2.0 * k * np.clip(1.0 - q, 0.0, None) ** 3
    return np.where(q <= 0.5, inner, np.where(q <= 1.0, outer, 0.0))


def kernel_gradient(rvec, h: float) -> np.ndarray:
    """Vectorised gradient of W with respect to the first point, for offsets x_i - x_j.

    Parameters
    ----------
    rvec : array_like, shape (..., 3)
        Offsets x_i - x_j [m].
    h : float
        Support radius [m].

    Returns
    -------
    ndarray, shape (..., 3), [1/m^4]; zero at r = 0 and beyond h.
    """
    if not h > 0:
        raise ValueError(f"support radius h must be positive, got {h!r}")
    rvec = np.asarray(rvec, dtype=np.float64)
    r = np.linalg.norm(rvec, axis=-1)
    q = r / h
    k = 8.0 / (np.pi * h**3)
    dw = np.where(
        q <= 0.5,
        k * (18.0 * q**2 - 12.0 * q) / h,
        np.where(q <= 1.0, -6.0 * k * np.clip(1.0 - q, 0.0, None) ** 2 / h, 0.0),
    )
    with np.errstate(invalid="ignore", divide="ignore"):
        factor = np.where(r > 0, dw / r, 0.0)
    return rvec * factor[..., None]


def lattice_number_density(spacing: float, h: float) -> float:
    """Kernel sum delta of a particle fully surrounded by a cubic lattice [1/m^3].

    Each phase's mass is set to ``rest_density / lattice_number_density(d, h)`` so that
    a particle at rest spacing has modified density exactly rho0 (METHOD-NOTES, Eq. 7).
    """
    n = int(math.ceil(h / spacing)) + 1
    ax = np.arange(-n, n + 1) * spacing
    gx, gy, gz = np.meshgrid(ax, ax, ax, indexing="ij")
    r = np.sqrt(gx**2 + gy**2 + gz**2)
    return float(np.sum(kernel_value(r, h)))
