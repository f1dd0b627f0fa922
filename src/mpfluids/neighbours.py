"""Uniform-grid cell lists over particles sorted by cell (counting sort).

One cell list serves every neighbour loop of a step: particles are reordered so that
each cell's particles are contiguous, and a loop over the 3 x 3 rows of neighbouring
cells visits three consecutive cells (x fastest) as one contiguous index range. The
linear cell index is ``cx + nx * (cy + ny * cz)``.

Particles outside the grid are clamped into its border cells; the grid is built with a
margin so that this only happens to particles that have left the domain.

The inlined ``@njit`` helpers are the one neighbour loop of every kernel (simulation and
surfaces): :func:`point_cell` (a point's cell), :func:`row_count` / :func:`neighbour_row`
(the rows of cells within ``reach``), :func:`offset` (x_i - y_j and its squared length),
and the sum built from them, :func:`kernel_sum` (sum_j w_j W_ij, Eq. 7's form). They are
not in ``__all__``: they take
the cell-sorted arrays of :func:`counting_sort` and check nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from .grid import bounding_box
from .kernels import cubic_w
from .parallel import GRAIN_PARTICLES, for_chunks

__all__ = ["CellGrid", "assign_cells", "counting_sort", "cells_near_points", "neighbour_pairs", "nearest_points",
           "run_buffers", "run_capacity", "sorted_columns", "REACH"]

#: Cells of the search radius / REACH, searched REACH cells deep: with 2, about 125 / 216 of the
#: candidates of cells of one radius (measured best for the SPH lists, the number density and
#: the anisotropic kernels; more reach means more row look-ups). A compile-time constant, so
#: that :func:`neighbour_row`'s arithmetic divides by a constant (a runtime reach made the
#: search about 30% slower).
REACH = 2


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
        """Grid covering the box [lower, upper] plus ``margin_cells`` cells on every side.

        Parameters
        ----------
        lower, upper : array_like of float, shape (3,)
            Corners of the box [m].
        cell_size : float
            Cell edge [m], positive: the neighbour radius divided by the loops' ``reach``.
        margin_cells : int, optional, keyword-only
            Cells added on every side.

        Returns
        -------
        CellGrid
        """
        if not cell_size > 0:
            raise ValueError(f"cell_size must be positive, got {cell_size!r}")
        lower = np.asarray(lower, dtype=np.float64) - margin_cells * cell_size
        upper = np.asarray(upper, dtype=np.float64) + margin_cells * cell_size
        dims = np.maximum(np.ceil((upper - lower) / cell_size).astype(np.int64), 1)
        return cls(origin=lower, cell_size=float(cell_size), dims=dims)

    @property
    def n_cells(self) -> int:
        """Number of cells."""
        return int(np.prod(self.dims))


@nb.njit(cache=True, inline="always")
def cell_coord(value: float, origin: float, inv_cell: float, n: int) -> int:
    """Cell index along one axis of a coordinate [m], clamped to 0 .. n - 1."""
    c = int(np.floor((value - origin) * inv_cell))
    if c < 0:
        return 0
    if c >= n:
        return n - 1
    return c


@nb.njit(cache=True, inline="always")
def point_cell(x0, x1, x2, origin, inv_cell, dims):
    """Cell (cx, cy, cz) of the point (x0, x1, x2) [m], clamped into the grid."""
    return (cell_coord(x0, origin[0], inv_cell, dims[0]), cell_coord(x1, origin[1], inv_cell, dims[1]),
            cell_coord(x2, origin[2], inv_cell, dims[2]))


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


@nb.njit(cache=True, inline="always")
def row_range(cell_start, dims, cx, cy, cz):
    """Index range [start, end) of the three cells (cx-1..cx+1, cy, cz), clipped to the grid."""
    return row_range_reach(cell_start, dims, cx, cy, cz, 1)


@nb.njit(cache=True, inline="always")
def row_count(reach):
    """Number of rows, (2 reach + 1)^2, of the cells within ``reach`` of a cell (see :func:`neighbour_row`)."""
    w = 2 * reach + 1
    return w * w


@nb.njit(cache=True, inline="always")
def neighbour_row(cell_start, dims, cx, cy, cz, row, reach):
    """Index range [start, end) of row ``row`` (0 .. row_count(reach) - 1) of the cells around (cx, cy, cz).

    Rows run z slowest, then y; each is the 2 reach + 1 cells along x, one contiguous
    range of the cell-sorted points. The one neighbour loop of every kernel::

        for row in range(row_count(reach)):
            for j in range(*neighbour_row(cell_start, dims, cx, cy, cz, row, reach)):
                ...
    """
    w = 2 * reach + 1
    return row_range_reach(cell_start, dims, cx, cy + row % w - reach, cz + row // w - reach, reach)


@nb.njit(cache=True, inline="always")
def offset(xi0, xi1, xi2, y, j):
    """Offset x_i - y_j [m] and its squared length [m^2], as (d0, d1, d2, r2)."""
    d0 = xi0 - y[j, 0]
    d1 = xi1 - y[j, 1]
    d2 = xi2 - y[j, 2]
    return d0, d1, d2, d0 * d0 + d1 * d1 + d2 * d2


@nb.njit(cache=True, inline="always")
def kernel_sum(xi0, xi1, xi2, y, weight, cell_start, dims, cx, cy, cz, reach, h):
    """sum_j weight_j W(|x_i - y_j|, h) over the cell-sorted points y within h of x_i.

    ``(cx, cy, cz)`` is x_i's cell on a grid of cells of h / reach that ``cell_start``
    sorts ``y`` into; the terms are added in the order of the cell search.
    """
    h2 = h * h
    acc = 0.0
    for row in range(row_count(reach)):
        for j in range(*neighbour_row(cell_start, dims, cx, cy, cz, row, reach)):
            r2 = offset(xi0, xi1, xi2, y, j)[3]
            if r2 < h2:
                acc += weight[j] * cubic_w(math.sqrt(r2), h)
    return acc


# The gathered search: the particles of a run of cells along x share the candidates of their
# rows, gathered once (with those too far from the run's particles dropped) into contiguous
# struct-of-arrays buffers in the cell-search order. Each particle then tests the whole block in
# one vectorised pass and compacts its neighbours (branch-free), where the row search spent most
# of its time on short rows, mispredicted tests and index wrap-around checks.


@nb.njit(cache=True, nogil=True)
def _sorted_columns(x, order, out):
    for i in range(order.shape[0]):
        j = order[i]
        out[0, i] = x[j, 0]
        out[1, i] = x[j, 1]
        out[2, i] = x[j, 2]


def sorted_columns(positions: np.ndarray, order: np.ndarray) -> np.ndarray:
    """The coordinates of ``positions[order]`` as one contiguous array per axis (struct of arrays).

    Parameters
    ----------
    positions : ndarray, shape (n, 3), float64
        Points [m].
    order : ndarray of int64, shape (n,)
        A permutation (:func:`counting_sort`).

    Returns
    -------
    ndarray, shape (3, n), float64 [m]; one pass, where ``positions[order].T`` copied twice.
    """
    if positions.ndim != 2 or positions.shape[1] != 3 or order.shape != (positions.shape[0],):
        raise ValueError(f"positions must have shape (n, 3) and order (n,), got {positions.shape}, {order.shape}")
    out = np.empty((3, order.shape[0]))
    _sorted_columns(positions, order, out)
    return out


def run_capacity(cell_start: np.ndarray, grid: CellGrid, *, reach: int, run_cells: int) -> int:
    """Buffer length for :func:`gather_run`: (2 reach + 1)^2 times the most points of any
    run_cells + 2 reach consecutive cells of a row (at least the points of any run's rows).

    Parameters
    ----------
    cell_start : ndarray of int64, shape (n_cells + 1,)
        Cell starts of the cell-sorted points (:func:`counting_sort` on ``grid``).
    grid : CellGrid
    reach, run_cells : int, keyword-only
        Cells searched on every side, and cells of a run (>= 1).

    Returns
    -------
    int, at least 1 and at most the number of points.
    """
    nx = int(grid.dims[0])
    width = min(int(run_cells) + 2 * int(reach), nx)
    # Cells are numbered x fastest: the points of cells c .. c + width - 1 of a row, as
    # differences of cell_start (windows that run into the next row only overcount).
    row = cell_start[width:] - cell_start[:-width]
    n = int(cell_start[-1])
    return max(min((2 * int(reach) + 1) ** 2 * int(row.max()), n), 1)


@nb.njit(cache=True, inline="always")
def _box_slab_gap(lo, hi, origin, cs, c, n, slack):
    """Distance [m] from the interval [lo, hi] to the slab of cells c along one axis (0 where they
    overlap; the first and last slabs reach on to infinity, as cell_coord clamps), less ``slack``,
    at least 0."""
    s_lo = origin + c * cs
    g = 0.0
    if c > 0 and hi < s_lo:
        g = s_lo - hi
    elif c < n - 1 and lo > s_lo + cs:
        g = lo - (s_lo + cs)
    return max(0.0, g - slack)


@nb.njit(cache=True, inline="always")
def run_buffers(cap, tagged):
    """The scratch of :func:`gather_run` and :func:`near_in_run`, ``cap`` long
    (:func:`run_capacity`): ``(g0, g1, g2, gx, r2, near, near_r2)``, ``gx`` empty unless ``tagged``."""
    return (np.empty(cap), np.empty(cap), np.empty(cap), np.empty(cap if tagged else 0, dtype=np.int64),
            np.empty(cap), np.empty(cap, dtype=np.uint64), np.empty(cap))


@nb.njit(cache=True, inline="always")
def gather_run(x0, x1, x2, cell_start, origin, inv_cell, dims, i, end, cx, cy, cz, run_cells, reach, radius,
               g0, g1, g2, gx, tagged):
    """The candidates of the points from i on in the run of cells cx .. cx + run_cells - 1 of row (cy, cz).

    ``x0, x1, x2`` are the cell-sorted coordinates and point i is the first of the run's points
    in [i, end). Copies into ``g0, g1, g2`` the points of the rows within ``reach`` of the run,
    cells cx - reach .. cx + run_cells - 1 + reach, in the order of the cell search, leaving out
    those farther than ``radius`` (less rounding slack) from the box of the run's points, which
    are no point's neighbours; with ``tagged``, each one's cell x index into ``gx`` (for
    :func:`near_in_run`, when a run has more than one cell).

    Returns
    -------
    m : int
        Candidates gathered (``g*[:m]``).
    run_hi : int
        The run's last cell along x.
    """
    nx = dims[0]
    ny = dims[1]
    nz = dims[2]
    run_hi = min(cx + run_cells - 1, nx - 1)
    lo0 = hi0 = x0[i]
    lo1 = hi1 = x1[i]
    lo2 = hi2 = x2[i]
    for p in range(i + 1, min(cell_start[run_hi + 1 + nx * (cy + ny * cz)], end)):
        lo0 = min(lo0, x0[p])
        hi0 = max(hi0, x0[p])
        lo1 = min(lo1, x1[p])
        hi1 = max(hi1, x1[p])
        lo2 = min(lo2, x2[p])
        hi2 = max(hi2, x2[p])
    rr = radius * radius
    # Distances below that of the box are below every point's: relative slacks far above rounding.
    keep2 = rr * (1.0 + 1e-9)
    cs = 1.0 / inv_cell
    slack = 1e-9 * radius
    m = np.uint64(0)  # unsigned indices: no wrap-around checks
    for z in range(max(cz - reach, 0), min(cz + reach, nz - 1) + 1):
        gz = _box_slab_gap(lo2, hi2, origin[2], cs, z, nz, slack)
        for y in range(max(cy - reach, 0), min(cy + reach, ny - 1) + 1):
            # Only the rows, and the cells of each row, that reach within radius of the box.
            gy = _box_slab_gap(lo1, hi1, origin[1], cs, y, ny, slack)
            rem = rr - gy * gy - gz * gz
            if rem <= 0.0:
                continue
            half = math.sqrt(rem) + slack
            lo = max(cx - reach, cell_coord(lo0 - half, origin[0], inv_cell, nx))
            hi = min(run_hi + reach, cell_coord(hi0 + half, origin[0], inv_cell, nx))
            base = nx * (y + ny * z)
            s = cell_start[base + lo]
            e = cell_start[base + hi + 1]
            a0 = x0[s:e]
            a1 = x1[s:e]
            a2 = x2[s:e]
            for t in range(a0.shape[0]):
                p0 = a0[t]
                p1 = a1[t]
                p2 = a2[t]
                e0 = max(max(lo0 - p0, p0 - hi0), 0.0)
                e1 = max(max(lo1 - p1, p1 - hi1), 0.0)
                e2 = max(max(lo2 - p2, p2 - hi2), 0.0)
                g0[m] = p0
                g1[m] = p1
                g2[m] = p2
                if tagged:
                    gx[m] = cell_coord(p0, origin[0], inv_cell, nx)
                m += np.uint64(e0 * e0 + e1 * e1 + e2 * e2 <= keep2)
    return np.int64(m), run_hi


@nb.njit(cache=True, inline="always")
def near_in_run(xi0, xi1, xi2, cx, reach, radius, g0, g1, g2, gx, tagged, m, r2, near, near_r2):
    """Point (xi0, xi1, xi2) of cell x index cx: its candidates of :func:`gather_run` within ``radius``.

    Those (with ``tagged``, of the cells within ``reach`` of cx along x: the row search's) at
    squared distance below radius^2, in the buffers' order: their indices into ``g*`` in ``near``
    (uint64) and their squared distances (|x_i - g_t|^2, as :func:`offset`) in ``near_r2``.
    ``r2`` is scratch of length >= m.

    Returns
    -------
    int
        Neighbours found (``near[:k]``, ``near_r2[:k]``).
    """
    rr = radius * radius
    c0 = g0[:m]
    c1 = g1[:m]
    c2 = g2[:m]
    d = r2[:m]
    if tagged:
        cc = gx[:m]
        for t in range(m):  # vectorised
            d0 = xi0 - c0[t]
            d1 = xi1 - c1[t]
            d2 = xi2 - c2[t]
            d[t] = d0 * d0 + d1 * d1 + d2 * d2 if abs(cc[t] - cx) <= reach else np.inf
    else:
        for t in range(m):  # vectorised
            d0 = xi0 - c0[t]
            d1 = xi1 - c1[t]
            d2 = xi2 - c2[t]
            d[t] = d0 * d0 + d1 * d1 + d2 * d2
    k = np.uint64(0)
    for t in range(m):  # branch-free compaction
        near[k] = t
        near_r2[k] = d[t]
        k += np.uint64(d[t] < rr)
    return np.int64(k)


@nb.njit(cache=True, nogil=True)
def _assign_cells(beg, end, x, n, origin, inv_cell, dims, cell_of):
    for i in range(beg, end):  # of n (one thread: see assign_cells)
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
    """Linear cell index ``cx + nx (cy + ny cz)`` of each of the first ``n`` particles.

    Parameters
    ----------
    positions : array_like of float, shape (cap, 3)
        Points [m]; outside the grid they are clamped into its border cells.
    grid : CellGrid
    out : ndarray of int64, shape (>= n,), optional, keyword-only
        Preallocated result (the time loop's).
    n : int, optional, keyword-only
        Points to assign (default all).

    Returns
    -------
    ndarray of int64, shape (n,) (``out`` if given)
    """
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    n = positions.shape[0] if n is None else n
    if out is None:
        out = np.empty(n, dtype=np.int64)
    # One thread: the simulation's steps call this, and the pool's thread would wait for the cores
    # its prange kernels' OpenMP threads spin on between steps (about 10 ms at 256k points).
    _assign_cells(0, n, positions, n, grid.origin, 1.0 / grid.cell_size, grid.dims, out)
    return out


def counting_sort(cell_of: np.ndarray, grid: CellGrid, *, n: int | None = None,
                  cell_start: np.ndarray | None = None, order: np.ndarray | None = None):
    """Stable counting sort by cell.

    Parameters
    ----------
    cell_of : ndarray of int64, shape (>= n,)
        Cell of each point (:func:`assign_cells`).
    grid : CellGrid
    n, cell_start, order : optional, keyword-only
        Points to sort (default all) and preallocated results.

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


def cells_near_points(cell_start: np.ndarray, grid: CellGrid, *, reach: int) -> np.ndarray:
    """Which cells have a point of a cell-sorted set within ``reach`` cells (the (2 reach + 1)^3 block).

    A loop over neighbours within ``reach`` cells can skip its search of that set for a
    point in a cell marked false (e.g. the simulation's static boundary particles, which
    most fluid particles are far from).

    Parameters
    ----------
    cell_start : ndarray of int64, shape (n_cells + 1,)
        The set's cell starts (:func:`counting_sort` on ``grid``).
    grid : CellGrid
    reach : int, keyword-only
        Cells searched on every side, >= 0.

    Returns
    -------
    ndarray of bool, shape (n_cells,)
    """
    if cell_start.shape != (grid.n_cells + 1,) or cell_start.dtype != np.int64:
        raise ValueError(f"cell_start must be int64 of shape ({grid.n_cells + 1},), got {cell_start.dtype} "
                         f"{cell_start.shape}")
    if reach < 0:
        raise ValueError(f"reach must be >= 0, got {reach}")
    nx, ny, nz = (int(k) for k in grid.dims)
    near = (cell_start[1:] > cell_start[:-1]).reshape(nz, ny, nx)  # occupied cells, [cz, cy, cx]
    # The block is a box: grow the occupied cells by ``reach`` along each axis in turn (array
    # operations: no kernel to compile for a call made once per simulation).
    for axis in range(3):
        grown = np.moveaxis(near.copy(), axis, 0)
        along = np.moveaxis(near, axis, 0)
        for s in range(1, min(int(reach), along.shape[0] - 1) + 1):
            grown[s:] |= along[:-s]
            grown[:-s] |= along[s:]
        near = np.moveaxis(grown, 0, axis)
    return np.ascontiguousarray(near).reshape(-1)


@nb.njit(cache=True, nogil=True)
def _pairs(beg, end, xs, cell_start, origin, inv_cell, dims, radius, fill, offsets, nbr, counts):
    # Two passes over the same search: count (fill False) into counts, then fill nbr from offsets.
    r2 = radius * radius
    for i in range(beg, end):  # of xs.shape[0], in chunks (for_chunks)
        xi0, xi1, xi2 = xs[i, 0], xs[i, 1], xs[i, 2]
        cx, cy, cz = point_cell(xi0, xi1, xi2, origin, inv_cell, dims)
        k = offsets[i] if fill else 0
        for row in range(row_count(1)):
            for j in range(*neighbour_row(cell_start, dims, cx, cy, cz, row, 1)):
                if offset(xi0, xi1, xi2, xs, j)[3] <= r2:
                    if fill:
                        nbr[k] = j
                    k += 1
        if not fill:
            counts[i] = k


def neighbour_pairs(positions, radius: float):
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
    neighbours : ndarray of int64, shape (offsets[-1],)
        Neighbours of point i (indices into ``positions``) are
        ``neighbours[offsets[i]:offsets[i + 1]]``, in ascending order of cell.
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
    offsets_sorted = np.zeros(n + 1, dtype=np.int64)
    args = (xs, cell_start, grid.origin, 1.0 / grid.cell_size, grid.dims, float(radius))
    for_chunks(_pairs, n, *args, False, offsets_sorted, offsets_sorted, counts,
               grain=GRAIN_PARTICLES)  # nbr unused when counting
    np.cumsum(counts, out=offsets_sorted[1:])
    nbr_sorted = np.empty(offsets_sorted[-1], dtype=np.int64)
    for_chunks(_pairs, n, *args, True, offsets_sorted, nbr_sorted, counts, grain=GRAIN_PARTICLES)
    # Back to the caller's numbering.
    inverse = np.empty(n, dtype=np.int64)
    inverse[order] = np.arange(n)
    counts_orig = counts[inverse]
    offsets = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts_orig, out=offsets[1:])
    # Gather each original particle's range of the sorted CSR, then renumber.
    shift = np.repeat(offsets_sorted[inverse] - offsets[:-1], counts_orig)
    neighbours = order[nbr_sorted[np.arange(offsets[-1]) + shift]]
    return offsets, neighbours


@nb.njit(cache=True, nogil=True)
def _nearest(beg, end, xs, order, cell_start, origin, cell, dims, queries, index, dist2):
    inv_cell = 1.0 / cell
    nx, ny, nz = dims[0], dims[1], dims[2]
    widest = max(nx, max(ny, nz))
    for i in range(beg, end):  # of queries.shape[0], in chunks (for_chunks)
        q0, q1, q2 = queries[i, 0], queries[i, 1], queries[i, 2]
        cx, cy, cz = point_cell(q0, q1, q2, origin, inv_cell, dims)
        best = np.inf
        best_j = -1
        for r in range(widest + 1):
            # The cells at Chebyshev distance r from the query's (its shell): each row of x
            # cells whole where y or z is on the shell, else only its two ends.
            for z in range(max(cz - r, 0), min(cz + r, nz - 1) + 1):
                for y in range(max(cy - r, 0), min(cy + r, ny - 1) + 1):
                    whole = abs(z - cz) == r or abs(y - cy) == r
                    for x in range(max(cx - r, 0), min(cx + r, nx - 1) + 1):
                        if not whole and abs(x - cx) != r:
                            continue
                        c = x + nx * (y + ny * z)
                        for j in range(cell_start[c], cell_start[c + 1]):
                            d0 = xs[j, 0] - q0
                            d1 = xs[j, 1] - q1
                            d2 = xs[j, 2] - q2
                            dd = d0 * d0 + d1 * d1 + d2 * d2
                            if dd < best or (dd == best and order[j] < best_j):
                                best = dd
                                best_j = order[j]
            # Every point not yet seen lies in a farther shell, at least r cells away.
            reach = r * cell
            if best_j >= 0 and best <= reach * reach:
                break
        index[i] = best_j
        dist2[i] = best


_MAX_CELL_VISITS = 2e8


@nb.njit(cache=True, nogil=True)
def _nearest_of_some(beg, end, queries, some, out):
    """out[i] = the squared distance from query i to the nearest of the points ``some``."""
    for i in range(beg, end):  # of queries.shape[0], in chunks (for_chunks)
        best = np.inf
        for s in range(some.shape[0]):
            d0 = queries[i, 0] - some[s, 0]
            d1 = queries[i, 1] - some[s, 1]
            d2 = queries[i, 2] - some[s, 2]
            dd = d0 * d0 + d1 * d1 + d2 * d2
            if dd < best:
                best = dd
        out[i] = best


def nearest_points(points, queries):
    """The nearest of ``points`` to each query: exact, ties to the lowest index.

    Cells of a uniform grid searched shell by shell around each query's cell, until no
    farther shell can hold a nearer point (:func:`_nearest`); the queries run in parallel.
    Queries far from the points (more than about 2e8 cell visits in all) go to scipy's
    k-d tree instead (ties there: either). The tests compare both with the brute force.

    Parameters
    ----------
    points : array_like, shape (n, 3), n >= 1
        Points [m].
    queries : array_like, shape (q, 3)
        Query points [m]; anywhere (inside the points' box or not).

    Returns
    -------
    index : ndarray of int64, shape (q,)
        Index into ``points`` of each query's nearest point.
    distance : ndarray of float64, shape (q,)
        Its distance [m].
    """
    x = np.ascontiguousarray(points, dtype=np.float64)
    q = np.ascontiguousarray(queries, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3 or x.shape[0] == 0:
        raise ValueError(f"points must have shape (n, 3) with n >= 1, got {x.shape}")
    if q.ndim != 2 or q.shape[1] != 3:
        raise ValueError(f"queries must have shape (q, 3), got {q.shape}")
    n = x.shape[0]
    lo, hi = bounding_box(x)
    ext = hi - lo
    # About four points per cell of the box, on a grid of at most ~4 n + 64 cells (points
    # on a surface leave most cells empty; they only make the shells wider, never wrong).
    cell = max(float(np.cbrt(np.prod(np.maximum(ext, 1e-12)) * 4.0 / n)), float(ext.max()) / 1024, 1e-12)
    while np.prod(np.ceil(ext / cell) + 1) > 4 * n + 64:
        cell *= 1.5
    # The shells reach as far as a query's nearest point: far queries (as far as the box is
    # wide, in cells) would visit millions of cells each. Bounded from above by the nearest of
    # up to 256 of the points; past ~2e8 cell visits a k-d tree (scipy's) answers instead.
    upper2 = np.empty(q.shape[0])
    for_chunks(_nearest_of_some, q.shape[0], q, np.ascontiguousarray(x[:: max(n // 256, 1)][:256]), upper2,
               grain=GRAIN_PARTICLES)
    if float(((2 * np.ceil(np.sqrt(upper2) / cell) + 3) ** 3).sum()) > _MAX_CELL_VISITS:
        from scipy.spatial import cKDTree

        distance, index = cKDTree(x).query(q)
        return np.asarray(index, dtype=np.int64), np.asarray(distance, dtype=np.float64)
    grid = CellGrid.covering(lo, hi, cell, margin_cells=0)
    order, cell_start = counting_sort(assign_cells(x, grid), grid)
    index = np.empty(q.shape[0], dtype=np.int64)
    dist2 = np.empty(q.shape[0])
    for_chunks(_nearest, len(q), x[order], order, cell_start, grid.origin, grid.cell_size, grid.dims, q, index,
               dist2, grain=GRAIN_PARTICLES)
    return index, np.sqrt(dist2)
