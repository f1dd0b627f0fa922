"""Uniform-grid cell lists over particles sorted by cell (counting sort).

One cell list serves every neighbour loop of a step: particles are reordered so that
each cell's particles are contiguous, and a loop over the 3 x 3 rows of neighbouring
cells visits three consecutive cells (x fastest) as one contiguous index range. The
linear cell index is ``cx + nx * (cy + ny * cz)``.

Particles outside the grid are clamped into its border cells; the grid is built with a
margin so that this only happens to particles that have left the domain.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

__all__ = ["CellGrid", "assign_cells", "counting_sort", "neighbor_pairs"]


@dataclass(frozen=True)
class CellGrid:
    """Uniform cell grid.

    Attributes
    ----------
    origin : ndarray, shape (3,)
        Lower corner [m].
    cell_size : float
        Cell edge [m]; at least the neighbour radius of the loops that use it.
    dims : ndarray of int64, shape (3,)
        Number of cells along x, y, z.
    """

    origin: np.ndarray
    cell_size: float
    dims: np.ndarray

    @classmethod
    def covering(cls, lower, upper, cell_size: float, *, margin_cells: int = 1) -> "CellGrid":
        """Grid covering the box [lower, upper] plus ``margin_cells`` cells on every side."""
        if not cell_size > 0:
            raise ValueError(f"cell_size must be positive, got {cell_size!r}")
        lower = np.asarray(lower, dtype=np.float64) - margin_cells * cell_size
        upper = np.asarray(upper, dtype=np.float64) + margin_cells * cell_size
        dims = np.maximum(np.ceil((upper - lower) / cell_size).astype(np.int64), 1)
        return cls(origin=lower, cell_size=float(cell_size), dims=dims)

    @property
    def n_cells(self) -> int:
        return int(np.prod(self.dims))


@nb.njit(cache=True, inline="always")
def cell_coord(value: float, origin: float, inv_cell: float, n: int) -> int:
    c = int(np.floor((value - origin) * inv_cell))
    if c < 0:
        return 0
    if c >= n:
        return n - 1
    return c


@nb.njit(cache=True, inline="always")
def row_range(cell_start, dims, cx, cy, cz):
    """Index range [start, end) of the three cells (cx-1..cx+1, cy, cz), clipped to the grid."""
    nx = dims[0]
    ny = dims[1]
    if cy < 0 or cy >= ny or cz < 0 or cz >= dims[2]:
        return 0, 0
    base = nx * (cy + ny * cz)
    lo = cx - 1 if cx > 0 else 0
    hi = cx + 1 if cx + 1 < nx else nx - 1
    return cell_start[base + lo], cell_start[base + hi + 1]


@nb.njit(cache=True, inline="always")
def row_range_reach(cell_start, dims, cx, cy, cz, reach):
    """Index range of the 2 * reach + 1 cells (cx-reach..cx+reach, cy, cz), clipped to the grid.

    With cells of h / reach, the (2 reach + 1)^3 cells around a particle hold its neighbours
    within h; reach 2 visits about 125 / 216 of the candidates that reach 1 visits.
    """
    nx = dims[0]
    ny = dims[1]
    if cy < 0 or cy >= ny or cz < 0 or cz >= dims[2]:
        return 0, 0
    base = nx * (cy + ny * cz)
    lo = cx - reach if cx >= reach else 0
    hi = cx + reach if cx + reach < nx else nx - 1
    return cell_start[base + lo], cell_start[base + hi + 1]


@nb.njit(cache=True, parallel=True)
def _assign_cells(x, n, origin, inv_cell, dims, cell_of):
    for i in nb.prange(n):
        cx = cell_coord(x[i, 0], origin[0], inv_cell, dims[0])
        cy = cell_coord(x[i, 1], origin[1], inv_cell, dims[1])
        cz = cell_coord(x[i, 2], origin[2], inv_cell, dims[2])
        cell_of[i] = cx + dims[0] * (cy + dims[1] * cz)


@nb.njit(cache=True)
def _counting_sort(cell_of, n, cell_start, order):
    # Stable, so that the order (and every sum over neighbours) is deterministic.
    cell_start[:] = 0
    for i in range(n):
        cell_start[cell_of[i] + 1] += 1
    for c in range(1, cell_start.shape[0]):
        cell_start[c] += cell_start[c - 1]
    # cell_start[c] is now the first slot of cell c; use a running cursor per cell.
    for i in range(n):
        c = cell_of[i]
        slot = cell_start[c]
        order[slot] = i
        cell_start[c] = slot + 1
    # Shift back: the cursors ended at the next cell's start.
    for c in range(cell_start.shape[0] - 1, 0, -1):
        cell_start[c] = cell_start[c - 1]
    cell_start[0] = 0


def assign_cells(positions: np.ndarray, grid: CellGrid, *, out: np.ndarray | None = None, n: int | None = None):
    """Linear cell index of each of the first ``n`` particles (int64)."""
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    n = positions.shape[0] if n is None else n
    if out is None:
        out = np.empty(n, dtype=np.int64)
    _assign_cells(positions, n, grid.origin, 1.0 / grid.cell_size, grid.dims, out)
    return out


def counting_sort(cell_of: np.ndarray, grid: CellGrid, *, n: int | None = None,
                  cell_start: np.ndarray | None = None, order: np.ndarray | None = None):
    """Stable counting sort by cell.

    Returns
    -------
    order : ndarray of int64, shape (n,)
        Permutation: ``positions[order]`` is cell-sorted.
    cell_start : ndarray of int64, shape (n_cells + 1,)
        Particles of cell c occupy ``[cell_start[c], cell_start[c + 1])`` in sorted order.
    """
    n = cell_of.shape[0] if n is None else n
    if cell_start is None:
        cell_start = np.empty(grid.n_cells + 1, dtype=np.int64)
    if order is None:
        order = np.empty(n, dtype=np.int64)
    _counting_sort(cell_of, n, cell_start, order)
    return order, cell_start


@nb.njit(cache=True, parallel=True)
def _count_pairs(xs, cell_start, origin, inv_cell, dims, radius, counts):
    r2 = radius * radius
    for i in nb.prange(xs.shape[0]):
        cx = cell_coord(xs[i, 0], origin[0], inv_cell, dims[0])
        cy = cell_coord(xs[i, 1], origin[1], inv_cell, dims[1])
        cz = cell_coord(xs[i, 2], origin[2], inv_cell, dims[2])
        c = 0
        for dz in range(-1, 2):
            for dy in range(-1, 2):
                s, e = row_range(cell_start, dims, cx, cy + dy, cz + dz)
                for j in range(s, e):
                    d0 = xs[i, 0] - xs[j, 0]
                    d1 = xs[i, 1] - xs[j, 1]
                    d2 = xs[i, 2] - xs[j, 2]
                    if d0 * d0 + d1 * d1 + d2 * d2 <= r2:
                        c += 1
        counts[i] = c


@nb.njit(cache=True, parallel=True)
def _fill_pairs(xs, cell_start, origin, inv_cell, dims, radius, offsets, nbr):
    r2 = radius * radius
    for i in nb.prange(xs.shape[0]):
        cx = cell_coord(xs[i, 0], origin[0], inv_cell, dims[0])
        cy = cell_coord(xs[i, 1], origin[1], inv_cell, dims[1])
        cz = cell_coord(xs[i, 2], origin[2], inv_cell, dims[2])
        k = offsets[i]
        for dz in range(-1, 2):
            for dy in range(-1, 2):
                s, e = row_range(cell_start, dims, cx, cy + dy, cz + dz)
                for j in range(s, e):
                    d0 = xs[i, 0] - xs[j, 0]
                    d1 = xs[i, 1] - xs[j, 1]
                    d2 = xs[i, 2] - xs[j, 2]
                    if d0 * d0 + d1 * d1 + d2 * d2 <= r2:
                        nbr[k] = j
                        k += 1


def neighbor_pairs(positions, radius: float):
    """All neighbours within ``radius`` of every point (itself included), as CSR.

    Parameters
    ----------
    positions : array_like, shape (n, 3)
        Points [m].
    radius : float
        Neighbour radius [m], positive.

    Returns
    -------
    offsets : ndarray of int64, shape (n + 1,)
    neighbors : ndarray of int64, shape (offsets[-1],)
        Neighbours of point i (indices into ``positions``) are
        ``neighbors[offsets[i]:offsets[i + 1]]``, in ascending order of cell.
    """
    x = np.ascontiguousarray(positions, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"positions must have shape (n, 3), got {x.shape}")
    if not radius > 0:
        raise ValueError(f"radius must be positive, got {radius!r}")
    n = x.shape[0]
    if n == 0:
        return np.zeros(1, dtype=np.int64), np.zeros(0, dtype=np.int64)
    grid = CellGrid.covering(x.min(axis=0), x.max(axis=0), radius)
    cell_of = assign_cells(x, grid)
    order, cell_start = counting_sort(cell_of, grid)
    xs = x[order]
    counts = np.empty(n, dtype=np.int64)
    _count_pairs(xs, cell_start, grid.origin, 1.0 / grid.cell_size, grid.dims, radius, counts)
    offsets_sorted = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets_sorted[1:])
    nbr_sorted = np.empty(offsets_sorted[-1], dtype=np.int64)
    _fill_pairs(xs, cell_start, grid.origin, 1.0 / grid.cell_size, grid.dims, radius, offsets_sorted, nbr_sorted)
    # Back to the caller's numbering.
    inverse = np.empty(n, dtype=np.int64)
    inverse[order] = np.arange(n)
    counts_orig = counts[inverse]
    offsets = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts_orig, out=offsets[1:])
    # Gather each original particle's range of the sorted CSR, then renumber.
    shift = np.repeat(offsets_sorted[inverse] - offsets[:-1], counts_orig)
    neighbors = order[nbr_sorted[np.arange(offsets[-1]) + shift]]
    return offsets, neighbors
