"""Number density, modified and standard density, Tait pressure (paper Eqs. 3, 4, 7-10).

- Number density (Eq. 7): delta_i = sum_j W_ij over fluid neighbours of every phase,
  i included, plus the boundary's (V_b / V0) W_ib.
- Modified density (Eq. 8): rho'_i = m_i delta_i; volume (Eq. 9) V_i = 1 / delta_i.
- Standard density (Eq. 3): rho_i = sum_j m_j W_ij, boundary as rho0_i V_b W_ib; V_i = m_i / rho_i.
- Tait (Eqs. 4, 10): p_i = B_k ((rho_i / rho0_k)^gamma - 1), B_k = rho0_k c_s^2 / gamma, with
  negative pressures clamped to zero (the usual WCSPH choice at a free surface).

The masses m_k = rho0_k / delta_lattice make a particle at rest lattice spacing have
rho' = rho0 exactly (METHOD-NOTES).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..kernels import cubic_w, lattice_number_density
from ..neighbors import CellGrid, assign_cells, counting_sort, neighbour_row, offset, point_cell, row_count

__all__ = ["densities_both"]

#: Cells of h / REACH, searched REACH cells deep: with 2, about 125 / 216 of the candidates
#: of cells of h. A compile-time constant, so that the row arithmetic of
#: :func:`mpfluids.neighbors.neighbour_row` divides by a constant (a runtime reach made the
#: passes about 30% slower).
REACH = 2


@nb.njit(cache=True, parallel=True)
def _density_pass(n, x, phase, cell_start, bx, bvol, bcell_start, origin, inv_cell, dims, h,
                 mass, rest_density, tait_b, gamma, delta_lattice, modified,
                 delta, density, volume, pressure, nbr, nbr_count):
    """Fill delta, density (the model's), volume and clamped pressure of the first n particles,
    and the fluid neighbour list the later passes of the step reuse.

    ``x``/``phase`` are cell-sorted with ``cell_start``; ``bx``/``bvol`` likewise with
    ``bcell_start`` on the same grid of cells of h / REACH. ``nbr[i, :nbr_count[i]]`` receives the fluid
    neighbours j with |x_ij| < h (i itself included), in the order of the cell search;
    ``nbr_count[i]`` counts them all, also beyond ``nbr.shape[1]`` (then the caller must
    enlarge ``nbr`` and call again). Each iteration writes only particle i.
    """
    h2 = h * h
    stride = nbr.shape[1]
    for i in nb.prange(n):
        xi0 = x[i, 0]
        xi1 = x[i, 1]
        xi2 = x[i, 2]
        cx, cy, cz = point_cell(xi0, xi1, xi2, origin, inv_cell, dims)
        sum_w = 0.0
        sum_mw = 0.0
        sum_bw = 0.0
        count = 0
        for row in range(row_count(REACH)):
            for j in range(*neighbour_row(cell_start, dims, cx, cy, cz, row, REACH)):
                r2 = offset(xi0, xi1, xi2, x, j)[3]
                if r2 < h2:
                    w = cubic_w(math.sqrt(r2), h)
                    sum_w += w
                    sum_mw += mass[phase[j]] * w
                    if count < stride:
                        nbr[i, count] = j
                    count += 1
            for b in range(*neighbour_row(bcell_start, dims, cx, cy, cz, row, REACH)):
                r2 = offset(xi0, xi1, xi2, bx, b)[3]
                if r2 < h2:
                    sum_bw += bvol[b] * cubic_w(math.sqrt(r2), h)
        nbr_count[i] = count
        k = phase[i]
        dl = sum_w + delta_lattice * sum_bw
        delta[i] = dl
        if modified:
            rho = mass[k] * dl  # Eq. 8
        else:
            rho = sum_mw + mass[k] * delta_lattice * sum_bw  # Eq. 3, boundary mirrors rho0_i
        density[i] = rho
        volume[i] = mass[k] / rho
        p = tait_b[k] * ((rho / rest_density[k]) ** gamma - 1.0)
        pressure[i] = p if p > 0.0 else 0.0


def _check_particles(positions, phase, rest_density):
    """Validated float64 (n, 3) positions, int32 (n,) phases in 0 .. n_phases - 1, positive densities."""
    x = np.ascontiguousarray(positions, dtype=np.float64)
    ph = np.asarray(phase)
    rho0 = np.ascontiguousarray(rest_density, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3 or ph.shape != (x.shape[0],):
        raise ValueError(f"positions must be (n, 3) and phase (n,), got {x.shape} and {ph.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("positions must be finite")
    if rho0.ndim != 1 or rho0.size == 0 or not np.all(rho0 > 0):
        raise ValueError(f"rest_density must list one positive density per phase [kg/m^3], got {rho0.tolist()}")
    if ph.size and (not np.issubdtype(ph.dtype, np.integer) or ph.min() < 0 or ph.max() >= rho0.size):
        raise ValueError(f"phase must hold integers in 0..{rho0.size - 1} (one per rest_density entry)")
    return x, np.ascontiguousarray(ph, dtype=np.int32), rho0


def _sorted_densities(x, phase, rest_density, d, h, boundary_positions, boundary_volumes, *, modified, tait_b,
                      gamma, slots):
    """Cell-sort checked particles (and boundary) on cells of h / REACH and run :func:`_density_pass`.

    Returns a dict of the sorted state: ``order`` (sorted slot -> input index), ``x``,
    ``phase``, ``grid``, ``bx``, ``bv``, ``bcs``, ``mass``, ``delta_lattice`` and the
    pass's ``delta``, ``density``, ``volume``, ``pressure``, ``nbr``, ``nbr_count``.
    """
    bxp = np.zeros((0, 3)) if boundary_positions is None else np.ascontiguousarray(boundary_positions, float)
    bv = np.zeros(0) if boundary_volumes is None else np.ascontiguousarray(boundary_volumes, float)
    if bxp.ndim != 2 or bxp.shape[1] != 3 or bv.shape != (bxp.shape[0],):
        raise ValueError(f"boundary_positions must be (nb, 3) and boundary_volumes (nb,), got {bxp.shape}, {bv.shape}")
    allp = np.vstack([x, bxp]) if len(bxp) else x
    grid = CellGrid.covering(allp.min(axis=0), allp.max(axis=0), h / REACH)
    order, cs = counting_sort(assign_cells(x, grid), grid)
    border, bcs = counting_sort(assign_cells(bxp, grid), grid) if len(bxp) else \
        (np.zeros(0, np.int64), np.zeros(grid.n_cells + 1, np.int64))
    dlat = lattice_number_density(d, h)
    n = len(x)
    st = dict(order=order, x=x[order], phase=phase[order], grid=grid, bx=bxp[border], bv=bv[border], bcs=bcs,
              mass=rest_density / dlat, delta_lattice=dlat)
    st.update((k, np.empty(n)) for k in ("delta", "density", "volume", "pressure"))
    st["nbr_count"] = np.empty(n, np.int32)
    while True:
        st["nbr"] = np.empty((n, slots), np.int32)
        _density_pass(n, st["x"], st["phase"], cs, st["bx"], st["bv"], bcs, grid.origin, 1.0 / grid.cell_size, grid.dims, h,
                      st["mass"], rest_density, tait_b, gamma, dlat, modified, st["delta"], st["density"],
                      st["volume"], st["pressure"], st["nbr"], st["nbr_count"])
        most = int(st["nbr_count"].max()) if n else 0
        if slots == 0 or most <= slots:
            return st
        slots = most


def densities_both(positions, phase, rest_density, *, particle_diameter, support_radius,
                   boundary_positions=None, boundary_volumes=None):
    """Modified (Eq. 8) and standard (Eq. 3) density of every particle, for Figure 2.

    Parameters
    ----------
    positions : array_like of float, shape (n, 3)
        Particle centres [m].
    phase : array_like of int, shape (n,)
        Phase index of each particle, 0 .. n_phases - 1.
    rest_density : array_like of float, shape (n_phases,)
        rho0 of each phase [kg/m^3]; the masses are rho0 / delta_lattice (Eq. 7).
    particle_diameter : float, keyword-only
        Lattice spacing d [m].
    support_radius : float, keyword-only
        Kernel support h [m].
    boundary_positions : array_like of float, shape (nb, 3), optional, keyword-only
        Akinci boundary particles [m].
    boundary_volumes : array_like of float, shape (nb,), optional, keyword-only
        Their volumes V_b [m^3] (:func:`mpfluids.sph.boundary.boundary_volumes`).

    Returns
    -------
    modified, standard : ndarray of float64, shape (n,)
        Densities [kg/m^3], in the input order.
    """
    x, phase, rest_density = _check_particles(positions, phase, rest_density)
    h, d = float(support_radius), float(particle_diameter)
    if not (h > 0 and d > 0):
        raise ValueError(f"particle_diameter and support_radius must be positive [m], got {d}, {h}")
    tait_b = np.ones_like(rest_density)  # pressures are not wanted here
    out = {}
    for model, flag in (("modified", True), ("standard", False)):
        st = _sorted_densities(x, phase, rest_density, d, h, boundary_positions, boundary_volumes, modified=flag,
                               tait_b=tait_b, gamma=7.0, slots=0)  # no neighbour list needed
        res = np.empty(len(x))
        res[st["order"]] = st["density"]
        out[model] = res
    return out["modified"], out["standard"]
