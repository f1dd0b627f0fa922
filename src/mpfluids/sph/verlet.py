"""Verlet lists: the neighbour candidates of a step, searched with a skin and kept for several steps.

The cell search finds a particle's 33 or so fluid neighbours among about 125 candidates
(cells of h / 2, two deep), and costs about half of a step's density pass. A list of the
candidates within h + skin, built after a cell sort, holds every pair that can come
within h until some particle has moved skin / 2 from where it was at the build (two
particles closing in on each other cover at most the skin between them). Until then each
step's density pass only filters the list (about 50 candidates for a skin of 0.15 h)
and the particles keep their memory order; then the simulator sorts by cell and builds
anew.

Static boundary particles get the same treatment as CSR lists (most fluid particles
have none).

Every kernel writes only particle i, in the order of the cell search, so the lists (and
the sums over them) do not depend on the thread count. The step's kernels read an entry of
either list, and its offset from particle i, through :func:`pair_at` and
:func:`boundary_pair_at`.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ..neighbours import REACH, CellGrid, cells_near_points, neighbour_row, offset, point_cell, row_count
from ..parallel import sized_kernel

__all__ = ["CandidateLists", "NEIGHBOUR_SLOTS"]

#: Skin of the lists as a fraction of the support radius h.
SKIN = 0.15

#: Neighbour slots per particle at first (widened when a step needs more): a lattice's 27
#: neighbours within h and the compression and mixing of the scenes.
NEIGHBOUR_SLOTS = 48


@nb.njit(cache=True, inline="always")
def pair_at(xi, x, rows, i, a):
    """Entry a of particle i's row list: (j, d0, d1, d2, r2), j = rows[i, a], x_i - x_j [m] and its square [m^2].

    ``xi`` is x_i as a tuple, read once by the caller: a loop that writes an array would
    otherwise load x[i] again for every pair (numba's arrays may alias).
    """
    j = rows[i, a]
    d0, d1, d2, r2 = offset(xi[0], xi[1], xi[2], x, j)
    return j, d0, d1, d2, r2


@nb.njit(cache=True, inline="always")
def boundary_pair_at(xi, bx, bcand, a):
    """Entry a of the boundary CSR list: (b, d0, d1, d2, r2), b = bcand[a], x_i - bx_b [m] and its square [m^2]."""
    b = bcand[a]
    d0, d1, d2, r2 = offset(xi[0], xi[1], xi[2], bx, b)
    return b, d0, d1, d2, r2


#: Work units of the blocked search (rows of blocks, dealt out in turn so that both
#: threads get fluid wherever it lies); each has its own gather buffer.
CHUNKS = 64


@sized_kernel(cache=True)
def _fluid_candidates(x, cell_start, dims, radius, gathered_x, gathered_j, r2, cand, cand_count, need):
    """cand[i, :cand_count[i]] = the cell-sorted points within ``radius`` of x_i (i included), ascending.

    Blocks of 2 x 2 x 2 cells (cells of at least radius / REACH): the points of the cells
    within REACH of a block (6 x 6 x 6 for REACH 2) are gathered once into a contiguous
    buffer, and each of the block's particles filters that buffer in two tight loops
    (squared distances, which vectorise, then a branch-free compaction). The cell-by-cell search
    (:func:`_fluid_candidates_naive`, its twin in the tests) spends most of its time in
    loop overhead and mispredicted branches on rows of one or two points. The same lists:
    the buffer holds the cells in ascending order, a superset of the naive search's.

    ``cand_count[i]`` counts them all, also beyond ``cand.shape[1]`` (then the caller must
    widen ``cand`` and call again); ``need[c] > 0``: chunk c met a block whose
    neighbourhood holds ``need[c]`` points, more than the buffers' width (its particles are
    not written; widen and call again).
    """
    r2max = radius * radius
    nx = dims[0]
    ny = dims[1]
    nz = dims[2]
    bxn = (nx + 1) // 2
    byn = (ny + 1) // 2
    units = byn * ((nz + 1) // 2)
    chunks = gathered_j.shape[0]
    cap = gathered_j.shape[1]
    last = cand.shape[1] - 1
    for ch in nb.prange(chunks):
        need[ch] = 0
        gx = gathered_x[ch, 0]
        gy = gathered_x[ch, 1]
        gz = gathered_x[ch, 2]
        gj = gathered_j[ch]
        rr = r2[ch]
        for u in range(ch, units, chunks):
            cy0 = 2 * (u % byn)
            cz0 = 2 * (u // byn)
            cy1 = min(cy0 + 1, ny - 1)
            cz1 = min(cz0 + 1, nz - 1)
            for bx in range(bxn):
                cx0 = 2 * bx
                cx1 = min(cx0 + 1, nx - 1)
                occupied = False
                for cz in range(cz0, cz1 + 1):
                    for cy in range(cy0, cy1 + 1):
                        base = nx * (cy + ny * cz)
                        if cell_start[base + cx1 + 1] > cell_start[base + cx0]:
                            occupied = True
                if not occupied:
                    continue
                xlo = max(cx0 - REACH, 0)
                xhi = min(cx1 + REACH, nx - 1)
                m = 0
                for cz in range(max(cz0 - REACH, 0), min(cz1 + REACH, nz - 1) + 1):
                    for cy in range(max(cy0 - REACH, 0), min(cy1 + REACH, ny - 1) + 1):
                        base = nx * (cy + ny * cz)
                        for j in range(cell_start[base + xlo], cell_start[base + xhi + 1]):
                            if m < cap:
                                gx[m] = x[j, 0]
                                gy[m] = x[j, 1]
                                gz[m] = x[j, 2]
                                gj[m] = j
                            m += 1
                if m > cap:
                    need[ch] = max(need[ch], m)
                    continue
                for cz in range(cz0, cz1 + 1):
                    for cy in range(cy0, cy1 + 1):
                        base = nx * (cy + ny * cz)
                        for i in range(cell_start[base + cx0], cell_start[base + cx1 + 1]):
                            xi0 = x[i, 0]
                            xi1 = x[i, 1]
                            xi2 = x[i, 2]
                            for k in range(m):
                                d0 = xi0 - gx[k]
                                d1 = xi1 - gy[k]
                                d2 = xi2 - gz[k]
                                rr[k] = d0 * d0 + d1 * d1 + d2 * d2
                            count = 0
                            row = cand[i]
                            for k in range(m):
                                row[min(count, last)] = gj[k]  # overwritten unless inside: no branch
                                count += rr[k] < r2max
                            cand_count[i] = count


@nb.njit(cache=True)
def _fluid_candidates_naive(n, x, cell_start, origin, inv_cell, dims, radius, cand, cand_count):
    """:func:`_fluid_candidates` particle by particle through its 125 cells (the tests' twin)."""
    r2max = radius * radius
    stride = cand.shape[1]
    for i in range(n):
        xi0 = x[i, 0]
        xi1 = x[i, 1]
        xi2 = x[i, 2]
        cx, cy, cz = point_cell(xi0, xi1, xi2, origin, inv_cell, dims)
        count = 0
        for row in range(row_count(REACH)):
            for j in range(*neighbour_row(cell_start, dims, cx, cy, cz, row, REACH)):
                if offset(xi0, xi1, xi2, x, j)[3] < r2max:
                    if count < stride:
                        cand[i, count] = j
                    count += 1
        cand_count[i] = count


@sized_kernel(cache=True)
def _boundary_candidates(n, x, bx, bcell_start, bnear, origin, inv_cell, dims, radius, fill, start, cand, count):
    """Boundary points within ``radius`` of each x_i, as CSR: count them (``fill`` False, into
    ``count``), or write them (``fill`` True) into ``cand[start[i]:start[i + 1]]``.

    ``bnear[c]`` false: no boundary point within REACH cells of cell c (nothing to search).
    """
    r2max = radius * radius
    for i in nb.prange(n):
        xi0 = x[i, 0]
        xi1 = x[i, 1]
        xi2 = x[i, 2]
        cx, cy, cz = point_cell(xi0, xi1, xi2, origin, inv_cell, dims)
        k = start[i] if fill else 0
        if bnear[cx + dims[0] * (cy + dims[1] * cz)]:
            for row in range(row_count(REACH)):
                for b in range(*neighbour_row(bcell_start, dims, cx, cy, cz, row, REACH)):
                    if offset(xi0, xi1, xi2, bx, b)[3] < r2max:
                        if fill:
                            cand[k] = b
                        k += 1
        if not fill:
            count[i] = k


@nb.njit(cache=True)
def _shift2(n, x, x_built, out):
    """out[i] = |x_i - x_built_i|^2 [m^2] for the first n particles (serial: see forces._integrate)."""
    for i in range(n):
        out[i] = offset(x[i, 0], x[i, 1], x[i, 2], x_built, i)[3]


class CandidateLists:
    """The fluid and boundary candidates of every particle within a radius, for the steps until a rebuild.

    Parameters
    ----------
    capacity : int
        Particles the lists can hold.
    slots : int
        Initial width of the fluid list (widened when a build needs more; then it stays wide).

    Attributes
    ----------
    fluid : ndarray of int32, shape (capacity, slots)
        ``fluid[i, :fluid_count[i]]``: cell-sorted fluid indices within the radius of i
        (i included), in the order of the cell search.
    fluid_count : ndarray of int32, shape (capacity,)
    boundary_start : ndarray of int64, shape (capacity + 1,)
    boundary : ndarray of int32
        ``boundary[boundary_start[i]:boundary_start[i + 1]]``: boundary particle indices
        within the radius of i (grown when a build needs more).
    x_built : ndarray of float64, shape (capacity, 3)
        The positions [m] the lists were built for.
    """

    def __init__(self, capacity: int, slots: int):
        self.capacity = capacity
        self.fluid = np.zeros((capacity, slots), np.int32)
        self.fluid_count = np.zeros(capacity, np.int32)
        self.boundary_start = np.zeros(capacity + 1, np.int64)
        self.boundary = np.zeros(max(capacity, 1), np.int32)
        self._boundary_count = np.zeros(capacity, np.int64)
        self.x_built = np.zeros((capacity, 3), np.float64)
        self._shift2 = np.zeros(capacity, np.float64)
        self._gather_buffers(768)

    def _gather_buffers(self, width: int):
        self._gathered_x = np.zeros((CHUNKS, 3, width), np.float64)
        self._gathered_j = np.zeros((CHUNKS, width), np.int32)
        self._r2 = np.zeros((CHUNKS, width), np.float64)
        self._need = np.zeros(CHUNKS, np.int64)

    def build(self, n, x, cell_start, grid: CellGrid, bx, bcell_start, bnear, radius: float):
        """Search the candidates of the first n cell-sorted particles ``x`` within ``radius`` [m].

        ``cell_start`` sorts ``x`` and ``bcell_start`` the boundary points ``bx`` into
        ``grid`` (cells of at least radius / REACH); ``bnear`` is
        :func:`mpfluids.neighbours.cells_near_points` of the boundary with reach REACH.
        """
        if grid.cell_size * REACH < radius * (1 - 1e-12):
            raise ValueError(f"cells of {grid.cell_size:g} m are smaller than radius / {REACH} ({radius:g} m / {REACH})")
        args = (grid.origin, 1.0 / grid.cell_size, grid.dims, float(radius))
        while n:
            _fluid_candidates.for_size(n)(x, cell_start, grid.dims, float(radius), self._gathered_x, self._gathered_j, self._r2,
                              self.fluid, self.fluid_count, self._need)
            wider = int(self._need.max())
            if wider:  # rare: a compressed cluster
                self._gather_buffers(wider + wider // 4)
                continue
            most = int(self.fluid_count[:n].max())
            if most <= self.fluid.shape[1]:
                break
            self.fluid = np.zeros((self.capacity, most + 8), np.int32)  # rare: a compressed cluster
        _boundary_candidates(n, x, bx, bcell_start, bnear, *args, False, self.boundary_start, self.boundary,
                             self._boundary_count)
        np.cumsum(self._boundary_count[:n], out=self.boundary_start[1:n + 1])
        total = int(self.boundary_start[n])
        if total > self.boundary.shape[0]:
            self.boundary = np.zeros(total + total // 4, np.int32)
        _boundary_candidates(n, x, bx, bcell_start, bnear, *args, True, self.boundary_start, self.boundary,
                             self._boundary_count)
        self.x_built[:n] = x[:n]

    def max_shift(self, n, x) -> float:
        """Largest distance [m] any of the first n particles has moved since :meth:`build`."""
        if n == 0:
            return 0.0
        _shift2(n, x, self.x_built, self._shift2)
        return float(np.sqrt(self._shift2[:n].max()))


def boundary_near(bcell_start, grid: CellGrid):
    """Cells with a boundary particle within REACH cells (:func:`mpfluids.neighbours.cells_near_points`)."""
    return cells_near_points(bcell_start, grid, reach=REACH)
