"""Mueller, Charypar & Gross 2003: the symmetric colour field, one field per phase (the paper's Eq. 22).

phi_k(x) = sum_{j in phase k} V_j W(|x - x_j|, h), V_j = 1/delta_j over all phases (Eq. 9);
the phase's surface is phi_k = iso. In the splatting kernel's terms G_j = I/h, c_j = x_j
(:func:`~mpfluids.surface.colour_field.isotropic_kernels`; the field of one set of particles alone is
:func:`~mpfluids.surface.colour_field.symmetric_colour_field`, which the measures use).
"""

from __future__ import annotations

from ...grid import Grid
from ..colour_field import isotropic_kernels, per_phase_fields
from ..result import SurfaceResult
from .kernel_fields import extract_with

__all__ = ["kernels", "fields", "extract"]


def extract(positions, phase, rest_density, p: dict, *, compute_meshes: bool = True) -> SurfaceResult:
    """The ``symmetric`` method (the methods' protocol: checked particles and the resolved
    parameters in, a SurfaceResult out; :func:`.kernel_fields.extract_with`)."""
    return extract_with("symmetric", kernels, fields, positions, phase, rest_density, p,
                        compute_meshes=compute_meshes)


def kernels(positions, phase, p: dict):
    """Kernel data of every particle: W(r, h) at its own position (Eq. 22).

    Parameters
    ----------
    positions : ndarray, shape (n, 3), float64
        Particle positions [m].
    phase : ndarray of int64, shape (n,)
        Unused: the symmetric kernel is the same for every phase.
    p : dict
        Resolved parameters; uses ``support_radius`` [m].

    Returns
    -------
    tuple (centres, metric, det, extent), see
    :func:`~mpfluids.surface.colour_field.isotropic_kernels`.
    """
    return isotropic_kernels(positions, p["support_radius"])


def fields(grid: Grid, phase, kernels, volumes, n_phases: int, p: dict, stats: dict) -> list:
    """One colour field per phase minus ``p["iso"]`` (Eq. 22; with other kernels, Eq. 25).

    The registry's ``fields`` step of both per-phase methods (the fields differ only in
    their kernels). Parameters and result: :func:`~mpfluids.surface.colour_field.per_phase_fields`
    with ``kernels`` = (centres, metric, det, extent), ``p`` the resolved parameters (uses
    ``iso`` and ``narrow_band``) and ``stats`` filled per phase.
    """
    return per_phase_fields(grid, phase, *kernels, volumes, n_phases=n_phases, iso=p["iso"],
                            narrow_band=p["narrow_band"], stats=stats)
