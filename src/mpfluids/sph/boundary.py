"""Boundary particles with volumes (Akinci et al. 2012, "Versatile rigid-fluid coupling").

Each boundary particle b has the volume V_b = gamma / sum_b' W_bb' over boundary
neighbours (itself included), so that a sparse or dense wall sampling contributes the
same. Akinci's gamma = 1 makes a single wall layer count as more than one lattice layer
(a particle resting by a flat wall gets 6% too much density, at an edge 15%, and the
pressure kicks the fluid off the walls); we take gamma = delta_plane / delta_lattice, the
kernel sum of a square lattice plane over that of the cubic lattice (0.70 for h = 2d), so
that a flat wall sampled at the lattice spacing d, d from the fluid's outermost sites,
acts exactly as the next lattice layer. To a
fluid particle's number density it adds (V_b / V0) W_ib, V0 = 1 / delta_lattice being the
rest volume of a fluid particle; its pressure force mirrors the fluid particle's own
pressure (p_b = p_i, V_b' = V_i). Walls are free-slip (no boundary viscosity).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..kernels import cubic_w, kernel_value, lattice_number_density
from ..neighbors import CellGrid, assign_cells, cell_coord, counting_sort, row_range

__all__ = ["BoundarySet", "boundary_volumes", "build_boundary", "wall_volume_factor"]


def wall_volume_factor(d: float, h: float) -> float:
    """gamma = (kernel sum over a square lattice plane) / (kernel sum over the cubic lattice)."""
    n = int(math.ceil(h / d)) + 1
    ax = np.arange(-n, n + 1) * d
    gx, gy = np.meshgrid(ax, ax, indexing="ij")
    plane = float(np.sum(kernel_value(np.sqrt(gx**2 + gy**2), h)))
    return plane / lattice_number_density(d, h)


@nb.njit(cache=True, parallel=True)
def _volumes(xb, cell_start, origin, inv_cell, dims, h, gamma, out):
    h2 = h * h
    for i in nb.prange(xb.shape[0]):
        cx = cell_coord(xb[i, 0], origin[0], inv_cell, dims[0])
        cy = cell_coord(xb[i, 1], origin[1], inv_cell, dims[1])
        cz = cell_coord(xb[i, 2], origin[2], inv_cell, dims[2])
        s_w = 0.0
        for dz in range(-1, 2):
            for dy in range(-1, 2):
                s, e = row_range(cell_start, dims, cx, cy + dy, cz + dz)
                for j in range(s, e):
                    d0 = xb[i, 0] - xb[j, 0]
                    d1 = xb[i, 1] - xb[j, 1]
                    d2 = xb[i, 2] - xb[j, 2]
                    r2 = d0 * d0 + d1 * d1 + d2 * d2
                    if r2 < h2:
                        s_w += cubic_w(math.sqrt(r2), h)
        out[i] = gamma / s_w


class BoundarySet:
    """Static boundary particles sorted by the simulation's cell grid.

    Attributes
    ----------
    positions : ndarray, shape (nb, 3) [m], cell-sorted
    volumes : ndarray, shape (nb,) [m^3]
    cell_start : ndarray of int64, shape (n_cells + 1,)
    """

    def __init__(self, positions: np.ndarray, volumes: np.ndarray, grid: CellGrid):
        cell_of = assign_cells(positions, grid)
        order, cell_start = counting_sort(cell_of, grid)
        self.positions = np.ascontiguousarray(positions[order])
        self.volumes = np.ascontiguousarray(volumes[order])
        self.cell_start = cell_start

    def __len__(self):
        return self.positions.shape[0]


def boundary_volumes(positions: np.ndarray, h: float, *, gamma: float = 1.0) -> np.ndarray:
    """Akinci volumes V_b = gamma / sum_b' W(x_b - x_b', h) [m^3] of boundary particles (nb, 3)."""
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    if positions.shape[0] == 0:
        return np.zeros(0)
    grid = CellGrid.covering(positions.min(axis=0), positions.max(axis=0), h)
    cell_of = assign_cells(positions, grid)
    order, cell_start = counting_sort(cell_of, grid)
    xs = positions[order]
    vol_sorted = np.empty(len(xs))
    _volumes(xs, cell_start, grid.origin, 1.0 / grid.cell_size, grid.dims, h, float(gamma), vol_sorted)
    vol = np.empty_like(vol_sorted)
    vol[order] = vol_sorted
    return vol


def build_boundary(container, d: float, h: float, grid: CellGrid) -> BoundarySet:
    """Sample the container's walls at spacing d, compute volumes and sort them into ``grid``."""
    pos = np.ascontiguousarray(container.sample_wall(d), dtype=np.float64)
    return BoundarySet(pos, boundary_volumes(pos, h, gamma=wall_volume_factor(d, h)), grid)
