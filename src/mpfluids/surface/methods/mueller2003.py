"""Mueller, Charypar & Gross 2003: the symmetric colour field, one field per phase (the paper's Eq. 22).

phi_k(x) = sum_{j in phase k} V_j W(|x - x_j|, h), V_j = 1/delta_j over all phases (Eq. 9);
the phase's surface is phi_k = iso. In the splatting kernel's terms G_j = I/h, c_j = x_j.
"""

from __future__ import annotations

import numpy as np

from ...grid import Grid
from ..colour_field import check_positions, per_phase_fields
from ..splat import splat

__all__ = ["isotropic_kernels", "symmetric_colour_field", "kernels", "fields"]


def isotropic_kernels(positions, support_radius: float):
    """Kernel data (centres, metric M = G^T G, det G, half extents) of W(r, h), for :func:`~mpfluids.surface.splat.splat`.

    Parameters
    ----------
    positions : array_like, shape (n, 3)
        Particle positions [m].
    support_radius : float
        Kernel support radius h [m].

    Returns
    -------
    centres : ndarray, shape (n, 3), float64 [m]
    metric : ndarray, shape (n, 6), float64, (M00, M01, M02, M11, M12, M22) [1/m^2]
    det : ndarray, shape (n,), float64 [1/m^3]
    extent : ndarray, shape (n, 3), float64, half extent of the support along x, y, z [m]
    """
    x = check_positions(positions)
    n = x.shape[0]
    h = float(support_radius)
    metric = np.zeros((n, 6))
    metric[:, [0, 3, 5]] = 1.0 / (h * h)
    return x, metric, np.full(n, 1.0 / h**3), np.full((n, 3), h)


def symmetric_colour_field(grid: Grid, positions, volumes, support_radius: float, *, out=None) -> np.ndarray:
    """Symmetric colour field phi(x) = sum_j V_j W(|x - x_j|, h) on the grid (Eq. 22, Mueller et al. 2003).

    Parameters
    ----------
    grid : Grid
    positions : array_like, shape (n, 3)
        Positions of the particles that make up this field (one phase) [m].
    volumes : array_like, shape (n,)
        m_j / rho_j = 1 / delta_j [m^3], delta over all phases (see
        :func:`~mpfluids.surface.colour_field.particle_volumes`).
    support_radius : float
        h [m], positive.
    out : ndarray of float32, shape ``grid.shape``, optional
        Field to add into.

    Returns
    -------
    ndarray of float32, shape ``grid.shape`` [1]; about 1 inside the fluid, 0 outside.
    """
    if not support_radius > 0:
        raise ValueError(f"support_radius must be positive [m], got {support_radius!r}")
    c, m, det, ext = isotropic_kernels(positions, support_radius)
    return splat(grid, c, m, det, ext, volumes, out=out)


def kernels(positions, phase, p: dict):
    """Kernel data of every particle: W(r, h) at its own position (``p["support_radius"]``)."""
    return isotropic_kernels(positions, p["support_radius"])


def fields(grid: Grid, phase, kernels, volumes, n_phases: int, p: dict, stats: dict) -> list:
    """One colour field per phase minus ``p["iso"]`` (Eq. 22)."""
    return per_phase_fields(grid, phase, *kernels, volumes, n_phases=n_phases, iso=p["iso"],
                            narrow_band=p["narrow_band"], stats=stats)
