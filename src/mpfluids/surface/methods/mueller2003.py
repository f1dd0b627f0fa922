"""Mueller, Charypar & Gross 2003: the symmetric colour field, one field per phase (the paper's Eq. 22).

phi_k(x) = sum_{j in phase k} V_j W(|x - x_j|, h), V_j = 1/delta_j over all phases (Eq. 9);
the phase's surface is phi_k = iso. In the splatting kernel's terms G_j = I/h, c_j = x_j
(:func:`~mpfluids.surface.colour_field.isotropic_kernels`; the field of one set of particles alone is
:func:`~mpfluids.surface.colour_field.symmetric_colour_field`, which the measures use).
"""

from __future__ import annotations

from ...grid import Grid
from ..colour_field import isotropic_kernels, per_phase_fields

__all__ = ["kernels", "fields"]


def kernels(positions, phase, p: dict):
    """Kernel data of every particle: W(r, h) at its own position.

    Parameters
    ----------
    positions : ndarray, shape (n, 3), float64
        Particle positions [m].
    phase : ndarray of int64, shape (n,)
        Phase of each particle.
    p : dict
        Resolved parameters (``SurfaceResult.params``): support_radius [m].

    Returns
    -------
    centres, metric, det, extent : ndarray, shapes (n, 3), (n, 6), (n,), (n, 3), float64
        Kernel data for :mod:`mpfluids.surface.splat` [m, 1/m^2, 1/m^3, m].
    """
    return isotropic_kernels(positions, p["support_radius"])


def fields(grid: Grid, phase, kernels, volumes, n_phases: int, p: dict, stats: dict) -> list:
    """One colour field per phase minus ``p["iso"]`` (Eq. 22).

    Parameters
    ----------
    grid : Grid
    phase : ndarray of int64, shape (n,)
    kernels : tuple (centres, metric, det, extent)
        From :func:`kernels`.
    volumes : ndarray, shape (n,)
        Particle volumes 1/delta_j [m^3].
    n_phases : int
    p : dict
        Resolved parameters: iso, narrow_band.
    stats : dict
        Filled with the narrow band's block fractions.

    Returns
    -------
    list of SparseField, one per phase, float32 [1], positive inside.
    """
    return per_phase_fields(grid, phase, *kernels, volumes, n_phases=n_phases, iso=p["iso"],
                            narrow_band=p["narrow_band"], stats=stats)
