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

from ..kernels import cubic_w
from ..neighbors import kernel_sum, neighbour_row, offset, point_cell, row_count

__all__ = ["density_pass", "densities_both"]


@nb.njit(cache=True, parallel=True)
def density_pass(n, x, phase, cell_start, bx, bvol, bcell_start, origin, inv_cell, dims, reach, h,
                 mass, rest_density, tait_b, gamma, delta_lattice, modified,
                 delta, density, volume, pressure, nbr, nbr_count):
    """Fill delta, density (the model's), volume and clamped pressure of the first n particles,
    and the fluid neighbour list the later passes of the step reuse.

    ``x``/``phase`` are cell-sorted with ``cell_start``; ``bx``/``bvol`` likewise with
    ``bcell_start`` on the same grid. ``nbr[i, :nbr_count[i]]`` receives the fluid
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
        count = 0
        for row in range(row_count(reach)):
            for j in range(*neighbour_row(cell_start, dims, cx, cy, cz, row, reach)):
                r2 = offset(xi0, xi1, xi2, x, j)[3]
                if r2 < h2:
                    w = cubic_w(math.sqrt(r2), h)
                    sum_w += w
                    sum_mw += mass[phase[j]] * w
                    if count < stride:
                        nbr[i, count] = j
                    count += 1
        sum_bw = kernel_sum(xi0, xi1, xi2, bx, bvol, bcell_start, dims, cx, cy, cz, reach, h)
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


def densities_both(positions, phase, rest_density, *, particle_diameter, support_radius,
                   boundary_positions=None, boundary_volumes=None):
    """Modified (Eq. 8) and standard (Eq. 3) density of every particle, for Figure 2.

    Parameters
    ----------
    positions : ndarray, shape (n, 3) [m]
    phase : ndarray of int, shape (n,)
    rest_density : ndarray, shape (n_phases,) [kg/m^3]
    particle_diameter, support_radius : float [m], keyword-only

    Returns
    -------
    modified, standard : ndarray, shape (n,) [kg/m^3], in the input order.
    """
    from ..kernels import lattice_number_density
    from ..neighbors import CellGrid, assign_cells, counting_sort

    x = np.ascontiguousarray(positions, dtype=np.float64)
    phase = np.ascontiguousarray(phase, dtype=np.int32)
    rest_density = np.asarray(rest_density, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3 or phase.shape != (x.shape[0],):
        raise ValueError(f"positions must be (n, 3) and phase (n,), got {x.shape} and {phase.shape}")
    h, d = float(support_radius), float(particle_diameter)
    bxp = np.zeros((0, 3)) if boundary_positions is None else np.ascontiguousarray(boundary_positions, float)
    bv = np.zeros(0) if boundary_volumes is None else np.ascontiguousarray(boundary_volumes, float)
    allp = np.vstack([x, bxp]) if len(bxp) else x
    grid = CellGrid.covering(allp.min(axis=0), allp.max(axis=0), h)
    order, cs = counting_sort(assign_cells(x, grid), grid)
    border, bcs = counting_sort(assign_cells(bxp, grid), grid) if len(bxp) else (np.zeros(0, np.int64), np.zeros(grid.n_cells + 1, np.int64))
    dlat = lattice_number_density(d, h)
    mass = rest_density / dlat
    tait_b = np.ones_like(rest_density)
    out = {}
    n = len(x)
    nbr, nbr_count = np.empty((n, 0), np.int32), np.empty(n, np.int32)  # no list needed here
    for model, flag in (("modified", True), ("standard", False)):
        delta, rho, vol, p = (np.empty(n) for _ in range(4))
        density_pass(n, x[order], phase[order], cs, bxp[border], bv[border], bcs, grid.origin, 1.0 / h,
                     grid.dims, 1, h, mass, rest_density, tait_b, 7.0, dlat, flag, delta, rho, vol, p,
                     nbr, nbr_count)
        res = np.empty(n)
        res[order] = rho
        out[model] = res
    return out["modified"], out["standard"]
