"""Cubic spline SPH kernel W(r, h) (paper Eq. 1's W) with compact support radius ``h``.

The form SPlisHSPlasH uses (docs/method.md, "Kernel"): with q = r / h and
k = 8 / (pi h^3),

    W(q) = k (6 q^3 - 6 q^2 + 1)   for 0 <= q <= 1/2
    W(q) = 2 k (1 - q)^3           for 1/2 < q <= 1
    W(q) = 0                        beyond.

``h`` is the *support radius* (the paper's Tables 1 and 2: h = 0.2 m for d = 0.1 m),
not the smoothing length of some other texts. The scalar ``@njit`` functions
:func:`cubic_w` and :func:`cubic_dw` are the one implementation: the simulation and the
surface stages inline them into their kernels, and the array functions below loop over
them.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .lattice import site_offsets

__all__ = ["cubic_w", "cubic_dw", "cubic_pair", "kernel_value", "kernel_gradient", "lattice_kernel_sum",
           "lattice_number_density"]


@nb.njit(cache=True, fastmath=False, inline="always")
def cubic_w(r: float, h: float) -> float:
    """Kernel value W(r, h) of the cubic spline (Eq. 1's W; docs/method.md, "Kernel").

    Parameters
    ----------
    r : float
        Distance [m], non-negative.
    h : float
        Support radius [m], positive (not checked: this is the inner-loop form).

    Returns
    -------
    float
        W [1/m^3]; zero for r >= h.
    """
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
    """Radial derivative dW/dr of :func:`cubic_w`; the gradient is ``cubic_dw(r, h) * r_vec / r``.

    Parameters
    ----------
    r : float
        Distance [m], non-negative.
    h : float
        Support radius [m], positive (not checked).

    Returns
    -------
    float
        dW/dr [1/m^4]; zero for r >= h and at r = 0.
    """
    q = r / h
    k = 8.0 / (math.pi * h * h * h)
    if q <= 0.5:
        return k * (18.0 * q * q - 12.0 * q) / h
    if q <= 1.0:
        f = 1.0 - q
        return -6.0 * k * f * f / h
    return 0.0


@nb.njit(cache=True, fastmath=False, inline="always")
def cubic_pair(r2: float, h: float):
    """W and (dW/dr) / r of :func:`cubic_w` for a pair at squared distance ``r2`` < h^2.

    The inner-loop form of the simulation's pair passes: one square root and, outside
    q = 1/2, one division, where ``cubic_w`` and ``cubic_dw(r, h) / r`` take four. The
    gradient is ``g * r_vec``.

    Parameters
    ----------
    r2 : float
        Squared distance [m^2], 0 <= r2 < h^2 (not checked).
    h : float
        Support radius [m], positive (not checked).

    Returns
    -------
    w : float
        W [1/m^3].
    g : float
        dW/dr / r [1/m^5]; 0 at r = 0 (a particle and itself exert no force).
    """
    r = math.sqrt(r2)
    q = r / h
    kw = 8.0 / (math.pi * h * h * h)
    kg = kw / (h * h)  # dW/dr / r = (k / h^2) W'(q) / q
    if q <= 0.5:
        w = kw * ((6.0 * q - 6.0) * q * q + 1.0)
        g = kg * (18.0 * q - 12.0) if r2 > 0.0 else 0.0
    else:
        f = 1.0 - q
        w = 2.0 * kw * f * f * f
        g = -6.0 * kg * f * f / q
    return w, g


@nb.njit(cache=True)
def _w_of(r, h, out):
    for i in range(r.shape[0]):
        out[i] = cubic_w(r[i], h)


@nb.njit(cache=True)
def _gradient_of(rvec, h, out):
    for i in range(rvec.shape[0]):
        r = math.sqrt(rvec[i, 0] * rvec[i, 0] + rvec[i, 1] * rvec[i, 1] + rvec[i, 2] * rvec[i, 2])
        g = cubic_dw(r, h) / r if r > 0.0 else 0.0
        for c in range(3):
            out[i, c] = g * rvec[i, c]


def _check_support(support_radius) -> float:
    h = float(support_radius)
    if not (math.isfinite(h) and h > 0):
        raise ValueError(f"support radius must be a positive finite number [m], got {support_radius!r}")
    return h


def kernel_value(r, support_radius: float) -> np.ndarray:
    """W(r, h) (:func:`cubic_w`) for an array of distances.

    Parameters
    ----------
    r : array_like of float, any shape
        Distances [m], non-negative.
    support_radius : float
        Support radius h [m], positive.

    Returns
    -------
    ndarray of float64, same shape as ``r``
        W [1/m^3].
    """
    h = _check_support(support_radius)
    r = np.asarray(r, dtype=np.float64)
    out = np.empty(r.shape)  # 0-d for a scalar r
    _w_of(np.ascontiguousarray(r).reshape(-1), h, out.reshape(-1))
    return out


def kernel_gradient(rvec, support_radius: float) -> np.ndarray:
    """grad_i W(x_i - x_j, h) (:func:`cubic_dw` times the unit offset) for an array of offsets.

    Parameters
    ----------
    rvec : array_like of float, shape (..., 3)
        Offsets x_i - x_j [m].
    support_radius : float
        Support radius h [m], positive.

    Returns
    -------
    ndarray of float64, shape (..., 3)
        Gradient [1/m^4]; zero at r = 0 and for r >= h.
    """
    h = _check_support(support_radius)
    rvec = np.ascontiguousarray(rvec, dtype=np.float64)
    if rvec.ndim == 0 or rvec.shape[-1] != 3:
        raise ValueError(f"offsets must have shape (..., 3), got {rvec.shape}")
    out = np.empty_like(rvec)
    _gradient_of(rvec.reshape(-1, 3), h, out.reshape(-1, 3))
    return out


def lattice_kernel_sum(offsets, support_radius: float) -> float:
    """sum_j W(|o_j|, h) over lattice offsets o_j (itself included if o = 0 is listed).

    Parameters
    ----------
    offsets : array_like of float, shape (n, 3)
        Offsets of the lattice sites from the particle [m] (e.g. :func:`mpfluids.lattice.site_offsets`).
    support_radius : float
        Support radius h [m], positive.

    Returns
    -------
    float
        The kernel sum [1/m^3].
    """
    o = np.asarray(offsets, dtype=np.float64)
    r = np.sqrt(o[:, 0] ** 2 + o[:, 1] ** 2 + o[:, 2] ** 2)
    return float(np.sum(kernel_value(r, support_radius)))


def lattice_number_density(particle_diameter: float, support_radius: float) -> float:
    """Number density delta (Eq. 7) of a particle fully surrounded by a cubic lattice.

    Each phase's mass is set to ``rest_density / lattice_number_density(d, h)`` so that
    a particle at rest spacing has modified density exactly rho0 (Eq. 8; docs/method.md, "Number density and the modified density").

    Parameters
    ----------
    particle_diameter : float
        Lattice spacing d [m], positive.
    support_radius : float
        Support radius h [m], positive.

    Returns
    -------
    float
        delta [1/m^3].
    """
    h = _check_support(support_radius)
    reach = int(math.ceil(h / particle_diameter)) + 1
    return lattice_kernel_sum(site_offsets(reach, particle_diameter), h)
