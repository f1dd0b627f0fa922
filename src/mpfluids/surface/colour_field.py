"""Per-phase colour fields: particle volumes (Eq. 9), the grid they live on, and one field per phase.

:func:`particle_volumes` gives every particle's volume 1/delta_i from the number density
over all phases (the modified density model, Eqs. 7 and 9). :func:`covering_grid` is the
one grid all phases share. :func:`isotropic_kernels` are the kernels W(r, h) of the
symmetric colour field (Eq. 22, Mueller et al. 2003; :func:`symmetric_colour_field`), in
the terms of :mod:`mpfluids.surface.splat`. :func:`per_phase_fields` splats one colour field per phase from
that phase's kernels alone (the symmetric and anisotropic baselines, Eqs. 22 and 25) minus
the iso value, with the narrow band (:mod:`mpfluids.surface.narrowband`) or exactly.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..grid import Grid, bounding_box
from ..kernels import cubic_w
from ..neighbours import (REACH, CellGrid, assign_cells, counting_sort, gather_run, near_in_run, point_cell,
                          run_buffers, run_capacity, sorted_columns)
from ..particles import check_particle_arrays
from ..parallel import GRAIN_PARTICLES, for_chunks
from .narrowband import splat_narrow
from .params import ExtractParams
from .splat import splat, splat_sparse

__all__ = ["check_positions", "check_particles", "number_density", "particle_volumes", "isotropic_kernels", "symmetric_colour_field",
           "covering_grid", "band_levels", "per_phase_fields"]




#: Cells of the runs of the number density's gathered search (cells of h / REACH hold about one
#: particle each): 8 measured best (4 and 16 about 5-10% slower).
_RUN_CELLS = 8


@nb.njit(cache=True, nogil=True)
def _number_density(beg, end, x0, x1, x2, order, cell_start, origin, inv_cell, dims, h, invert, cap, out):
    """delta_i (or 1 / delta_i with ``invert``) into ``out[order[i]]``: kernel_sum's terms in its
    order, by the gathered search of runs of _RUN_CELLS cells (cells of h / REACH)."""
    g0, g1, g2, gx, r2, near, w = run_buffers(cap, True)
    run_y = -1
    run_z = -1
    run_lo = 0
    run_hi = -1
    m = 0
    for i in range(beg, end):  # of x0.shape[0], in chunks (for_chunks)
        xi0, xi1, xi2 = x0[i], x1[i], x2[i]
        cx, cy, cz = point_cell(xi0, xi1, xi2, origin, inv_cell, dims)
        if cy != run_y or cz != run_z or cx < run_lo or cx > run_hi:
            run_y, run_z, run_lo = cy, cz, cx
            m, run_hi = gather_run(x0, x1, x2, cell_start, origin, inv_cell, dims, i, end, cx, cy, cz, _RUN_CELLS,
                                   REACH, h, g0, g1, g2, gx, True)
        k = near_in_run(xi0, xi1, xi2, cx, REACH, h, g0, g1, g2, gx, True, m, r2, near, w)
        wk = w[:k]
        for t in range(k):  # vectorised
            wk[t] = cubic_w(math.sqrt(wk[t]), h)
        acc = 0.0
        for t in range(k):
            acc += wk[t]
        out[order[i]] = 1.0 / acc if invert else acc


def check_positions(positions) -> np.ndarray:
    """Validated particle positions.

    Parameters
    ----------
    positions : array_like, shape (n, 3)
        Positions [m], finite.

    Returns
    -------
    ndarray, shape (n, 3), float64, C-contiguous [m]. ValueError if not that shape or not finite.
    """
    x = np.ascontiguousarray(positions, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"positions must have shape (n, 3), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("positions must be finite")
    return x


def check_particles(positions, phase, rest_density, particle_diameter: float, support_radius: float):
    """Validated inputs of an extraction (one check for every method).

    Parameters
    ----------
    positions : array_like, shape (n, 3)
        Particle positions [m], finite, n >= 1.
    phase : array_like of int, shape (n,)
        Phase of each particle, in ``0 .. len(rest_density) - 1``.
    rest_density : array_like, shape (n_phases,)
        Rest density of each phase [kg/m^3].
    particle_diameter, support_radius : float
        d and h [m], positive.

    Returns
    -------
    x : ndarray, shape (n, 3), float64
    phase : ndarray, shape (n,), int64
    rest_density : ndarray, shape (n_phases,), float64
    """
    x, ph, rest = check_particle_arrays(positions, phase, rest_density, allow_empty=False)
    if not particle_diameter > 0:
        raise ValueError(f"particle_diameter must be positive [m], got {particle_diameter!r}")
    if not support_radius > 0:
        raise ValueError(f"support_radius must be positive [m], got {support_radius!r}")
    return x, ph, rest


def number_density(positions, support_radius: float) -> np.ndarray:
    """Number density delta_i = sum_j W(|x_i - x_j|, h) over all particles (Eq. 7).

    Parameters
    ----------
    positions : array_like, shape (n, 3)
        Particle positions [m] (all phases; the original, unsmoothed positions).
    support_radius : float
        Kernel support radius h [m], positive.

    Returns
    -------
    ndarray, shape (n,), float64 [1/m^3]; the particle itself is included.
    """
    return _density(positions, support_radius, invert=False)


def _density(positions, support_radius: float, *, invert: bool) -> np.ndarray:
    """number_density, or its reciprocal with ``invert`` (one pass)."""
    x = check_positions(positions)
    if not support_radius > 0:
        raise ValueError(f"support_radius must be positive [m], got {support_radius!r}")
    n = x.shape[0]
    if n == 0:
        return np.zeros(0)
    cg = CellGrid.covering(*bounding_box(x), support_radius / REACH)
    order, cell_start = counting_sort(assign_cells(x, cg), cg)
    xt = sorted_columns(x, order)  # cell-sorted, one contiguous array per axis
    out = np.empty(n)
    for_chunks(_number_density, n, xt[0], xt[1], xt[2], order, cell_start, cg.origin, 1.0 / cg.cell_size, cg.dims,
               float(support_radius), bool(invert), run_capacity(cell_start, cg, reach=REACH, run_cells=_RUN_CELLS),
               out, grain=GRAIN_PARTICLES)
    return out


def particle_volumes(positions, support_radius: float) -> np.ndarray:
    """Particle volumes m_j / rho_j = 1 / delta_j of the modified density model (Eq. 9).

    Parameters
    ----------
    positions : array_like, shape (n, 3)
        Particle positions of all phases [m].
    support_radius : float
        Kernel support radius h [m], positive.

    Returns
    -------
    ndarray, shape (n,), float64 [m^3].
    """
    return _density(positions, support_radius, invert=True)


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
        :func:`particle_volumes`).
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


def covering_grid(positions, centres, extent, cell_size: float) -> Grid:
    """The shared grid over particles and kernel supports.

    Parameters
    ----------
    positions : ndarray, shape (n, 3), float64
        Particle positions [m].
    centres, extent : ndarray, shape (n, 3), float64
        Kernel centres and support half extents [m] (see :mod:`mpfluids.surface.splat`).
    cell_size : float
        Grid spacing [m].

    Returns
    -------
    Grid covering both boxes plus the largest (possibly stretched) support and one cell.
    """
    (plo, phi), (clo, chi) = bounding_box(positions), bounding_box(centres)
    return Grid.covering(np.minimum(plo, clo), np.maximum(phi, chi), cell_size, float(extent.max()) + cell_size)


def band_levels(iso: float) -> dict:
    """Narrow-band settings of a per-phase field (about 1 inside, >= 0) with surface at ``iso``.

    Parameters
    ----------
    iso : float
        Surface level [1].

    Returns
    -------
    dict of keyword arguments of :func:`~mpfluids.surface.narrowband.splat_narrow`: blocks
    whose corners all reach iso + 0.65 (1 - iso) are filled with 1 (inside).
    """
    return dict(hi_level=float(iso), hi_thr=float(iso) + 0.65 * (1.0 - float(iso)), hi_fill=1.0)


def per_phase_fields(grid: Grid, phase, centres, metric, det, extent, volumes, *, n_phases: int, iso: float,
                     narrow_band: bool = ExtractParams.narrow_band, stats: dict | None = None) -> list:
    """One colour field per phase, from that phase's kernels only, minus ``iso`` (Eqs. 22, 25).

    Parameters
    ----------
    grid : Grid
    phase : ndarray of int64, shape (n,)
        Phase of each particle, in 0 .. n_phases - 1.
    centres, metric, det, extent : ndarray, shapes (n, 3), (n, 6), (n,), (n, 3)
        Kernel data of every particle (:mod:`mpfluids.surface.splat`).
    volumes : ndarray, shape (n,)
        Particle volumes 1/delta_j [m^3] (:func:`particle_volumes`).
    n_phases : int
    iso : float
        Surface level [1]; the fields are positive inside.
    narrow_band : bool
        Exact only in the blocks that can hold the surface (:func:`band_levels`); else exact everywhere.
    stats : dict, optional
        Filled with the narrow band's block fractions, key ``phase_<k>``.

    Returns
    -------
    list of SparseField, one per phase, float32 [1].
    """
    fields = []
    for k in range(n_phases):
        # One phase holds every particle: no copies of the kernel data.
        kernels = ((centres, metric, det, extent, volumes) if n_phases == 1 else
                   tuple(a[phase == k] for a in (centres, metric, det, extent, volumes)))
        if narrow_band:
            st = {}
            fields.append(splat_narrow(grid, *kernels, offset=np.float32(iso), stats=st, sparse=True,
                                       **band_levels(iso)))
            if stats is not None:
                stats[f"phase_{k}"] = st
        else:
            fields.append(splat_sparse(grid, *kernels, offset=np.float32(iso)))
    return fields
