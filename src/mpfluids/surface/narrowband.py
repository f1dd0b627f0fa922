"""Narrow-band splatting: evaluate the kernel sum only in blocks of the grid that can hold the surface.

:func:`splat_narrow` returns the field of :func:`~mpfluids.surface.colour_field.splat`
in every sample of a *band* block (bitwise: the same particles summed in the same order
by the same arithmetic), and a fill value of the right sign elsewhere:

1. The grid is cut into cubic blocks of ``block`` samples per axis (default 4: one
   particle spacing at the default cell size d/4).
2. *Untouched* blocks (no kernel's support box, widened by one sample, reaches any of
   their samples) hold exactly 0.
3. The field is evaluated exactly on the coarse grid of block corners (spacing
   ``block`` cells). A block whose eight corners all lie at or above ``hi_thr`` is *high*
   (filled with ``hi_fill``); with ``lo_thr`` given, one whose eight corners all lie at or
   below ``lo_thr`` is *low* (filled with ``lo_fill``).
4. *Zero* blocks: among the touched blocks that are neither high nor low, a rigorous bound
   of the field over the whole block, sum over kernels of w det(G) P(dist(c, block) /
   a_max) (|G r| >= |r| / a_max, P decreasing), shows it stays below ``hi_level`` (and
   above ``lo_level``); they are filled with 0.
5. Every other touched block is *band* and evaluated exactly (stored).
6. A filled block next to a block of another filled class is demoted to band, and the
   band samples next to a filled block (within one sample, diagonals included) are
   checked: beyond ``hi_level`` for a high block, beyond ``lo_level`` for a low block,
   between the levels for a zero block. A block that fails is demoted to band and
   evaluated exactly; this repeats until nothing fails. So no marching-cubes edge that
   crosses a level has a filled end: the meshes are those of the exact field.

What step 3 assumes (steps 2, 4 and 6 are rigorous): a high (low) block holds no
enclosed crossing of its own, i.e. the field does not dip from ``hi_thr`` at all eight
corners (one particle spacing apart at the defaults) below the level inside the block.
For the colour fields here (about 1 in the bulk, smooth on the scale of h = 2d) that
takes a void of about two missing particles centred in the block; the default thresholds
leave a margin of 0.65 (1 - iso) above the iso value for the per-phase fields and 0.5 for
the signed field (levels +-0.01). ``extract_surfaces(..., narrow_band=False)`` gives the
exact fields everywhere.

Storage: the result is a :class:`~mpfluids.surface.sparse.SparseField`: the band blocks
are stored, every other block is one constant (its class's fill value), so no step
touches the grid sample by sample outside the band (steps 2 to 4 work on the coarse grid
of blocks). Time and memory follow the surface: a splash frame whose droplets are spread
over a big box costs what its surfaces cost, not what its box holds.
:func:`splat_narrow` (``sparse=False``) and
:func:`~mpfluids.surface.colour_field.splat_band` also give the dense array.

The exact sums (:func:`splat_blocks`) run per block: the kernels are sorted by the block
their centre lies in, and each band block gathers the kernels of the nearby blocks in
that fixed order and evaluates them on its samples, 16 (y, z) lanes at a time. A sample's
value is therefore the same whichever blocks are evaluated: the band samples equal those of
:func:`~mpfluids.surface.colour_field.splat` bit for bit.

Parallel kernels run over blocks (or x-slabs of the coarse grid), each thread writing only
its own blocks with the kernels in a fixed order: bitwise deterministic for any thread count.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .anisotropic import _jacobi3
from .colour_field import _K1, _splat
from ..grid import Grid
from .sparse import SparseField

__all__ = ["splat_narrow", "splat_exact_sparse", "splat_blocks", "BAND", "HIGH", "LOW", "UNTOUCHED", "ZERO", "DEFAULT_BLOCK"]

UNTOUCHED, HIGH, LOW, BAND, ZERO = 0, 1, 2, 3, 4
DEFAULT_BLOCK = 4


@nb.njit(cache=True)
def _touch(c, ext, origin, s, B, n0, n1, n2, touched):
    """Mark every block that the support box of a kernel (widened by one sample) reaches."""
    for p in range(c.shape[0]):
        i0 = max(0, int(math.ceil((c[p, 0] - ext[p, 0] - origin[0]) / s)) - 1)
        i1 = min(n0 - 1, int(math.floor((c[p, 0] + ext[p, 0] - origin[0]) / s)) + 1)
        j0 = max(0, int(math.ceil((c[p, 1] - ext[p, 1] - origin[1]) / s)) - 1)
        j1 = min(n1 - 1, int(math.floor((c[p, 1] + ext[p, 1] - origin[1]) / s)) + 1)
        k0 = max(0, int(math.ceil((c[p, 2] - ext[p, 2] - origin[2]) / s)) - 1)
        k1 = min(n2 - 1, int(math.floor((c[p, 2] + ext[p, 2] - origin[2]) / s)) + 1)
        if i0 > i1 or j0 > j1 or k0 > k1:
            continue
        for bx in range(i0 // B, i1 // B + 1):
            for by in range(j0 // B, j1 // B + 1):
                for bz in range(k0 // B, k1 // B + 1):
                    touched[bx, by, bz] = 1


@nb.njit(cache=True, parallel=True)
def _largest_semi_axis(m, out):
    """Largest semi-axis 1/sqrt(lambda_min(M)) of every support ellipsoid r^T M r <= 1."""
    for p in nb.prange(m.shape[0]):
        a = np.empty((3, 3))
        v = np.empty((3, 3))
        a[0, 0] = m[p, 0]
        a[0, 1] = m[p, 1]
        a[0, 2] = m[p, 2]
        a[1, 1] = m[p, 3]
        a[1, 2] = m[p, 4]
        a[2, 2] = m[p, 5]
        a[1, 0] = a[0, 1]
        a[2, 0] = a[0, 2]
        a[2, 1] = a[1, 2]
        _jacobi3(a, v)
        lam = min(a[0, 0], min(a[1, 1], a[2, 2]))
        # 1e-6 relative slack: Jacobi's eigenvalue is accurate to rounding, the bound must hold.
        out[p] = (1.0 + 1e-6) / math.sqrt(lam) if lam > 0.0 else np.inf


@nb.njit(cache=True, parallel=True)
def _upper_bounds_blocks(c, wk, ext, amax, cell_start, R, origin, s, B, n0, n1, n2, blocks, ub_pos, ub_neg):
    """Bounds of the field over block blocks[t]: sum over kernels of wk P(dist(c, block) / a_max).

    |G r| >= |r| / a_max and P decreases, so the positive (negative) weights' sum bounds the
    field from above (below) on the whole block (the kernels whose support box misses the
    block's samples add nothing there). The kernels sorted by block as for
    :func:`splat_blocks`, gathered from the cells within ``R``: deterministic.
    """
    nbx = (n0 + B - 1) // B
    nby = (n1 + B - 1) // B
    nbz = (n2 + B - 1) // B
    for t in nb.prange(blocks.shape[0]):
        bx = blocks[t, 0]
        by = blocks[t, 1]
        bz = blocks[t, 2]
        x0 = origin[0] + bx * B * s
        x1 = origin[0] + min(n0 - 1, bx * B + B - 1) * s
        y0 = origin[1] + by * B * s
        y1 = origin[1] + min(n1 - 1, by * B + B - 1) * s
        z0 = origin[2] + bz * B * s
        z1 = origin[2] + min(n2 - 1, bz * B + B - 1) * s
        up = 0.0
        un = 0.0
        czlo = max(0, bz - R)
        czhi = min(nbz - 1, bz + R)
        for cx in range(max(0, bx - R), min(nbx, bx + R + 1)):
            for cy in range(max(0, by - R), min(nby, by + R + 1)):
                row = (cx * nby + cy) * nbz
                for p in range(cell_start[row + czlo], cell_start[row + czhi + 1]):
                    dx = max(0.0, max(x0 - c[p, 0], c[p, 0] - x1))
                    dy = max(0.0, max(y0 - c[p, 1], c[p, 1] - y1))
                    dz = max(0.0, max(z0 - c[p, 2], c[p, 2] - z1))
                    if dx > ext[p, 0] or dy > ext[p, 1] or dz > ext[p, 2]:
                        continue
                    q = math.sqrt(dx * dx + dy * dy + dz * dz) / amax[p]
                    if q >= 1.0:
                        continue
                    if q <= 0.5:
                        w = 6.0 * q * q * (q - 1.0) + 1.0
                    else:
                        f = 1.0 - q
                        w = 2.0 * f * f * f
                    v = wk[p] * w
                    if v > 0.0:
                        up += v
                    else:
                        un += v
        ub_pos[t] = up
        ub_neg[t] = un


@nb.njit(cache=True, parallel=True)
def _classify(touched, coarse, hi_thr, lo_thr, has_lo, cls):
    """Untouched, high, low from the corners, band otherwise (the zero class is decided after)."""
    nbx, nby, nbz = cls.shape
    for bx in nb.prange(nbx):
        for by in range(nby):
            for bz in range(nbz):
                if touched[bx, by, bz] == 0:
                    cls[bx, by, bz] = 0  # UNTOUCHED
                    continue
                mn = np.inf
                mx = -np.inf
                for a in range(2):
                    for b in range(2):
                        for d in range(2):
                            v = coarse[bx + a, by + b, bz + d]
                            mn = min(mn, v)
                            mx = max(mx, v)
                if mn >= hi_thr:
                    cls[bx, by, bz] = 1  # HIGH
                elif has_lo and mx <= lo_thr:
                    cls[bx, by, bz] = 2  # LOW
                else:
                    cls[bx, by, bz] = 3  # BAND


@nb.njit(cache=True, parallel=True)
def _demote_mixed(cls, out):
    """A filled (high, low or zero) block next to a block of another filled class becomes band
    (zero and untouched blocks are alike: both hold 0)."""
    nbx, nby, nbz = cls.shape
    for bx in nb.prange(nbx):
        for by in range(nby):
            for bz in range(nbz):
                c0 = cls[bx, by, bz]
                out[bx, by, bz] = c0
                if c0 != 1 and c0 != 2 and c0 != 4:
                    continue
                bad = False
                for a in range(max(0, bx - 1), min(nbx, bx + 2)):
                    for b in range(max(0, by - 1), min(nby, by + 2)):
                        for d in range(max(0, bz - 1), min(nbz, bz + 2)):
                            c1 = cls[a, b, d]
                            if c1 != c0 and c1 != 3 and not (c0 == 4 and c1 == 0):
                                bad = True
                if bad:
                    out[bx, by, bz] = 3


@nb.njit(cache=True, parallel=True)
def _splat_blocks4(c, m, wk, ext, cell_start, R, origin, s, n0, n1, n2, blocks, data):
    """The kernel of :func:`splat_blocks` for blocks of 4^3 samples (16 lanes known at compile time)."""
    B = 4
    nbx = (n0 + B - 1) // B
    nby = (n1 + B - 1) // B
    nbz = (n2 + B - 1) // B
    inv_s = 1.0 / s
    for t in nb.prange(blocks.shape[0]):
        bx = blocks[t, 0]
        by = blocks[t, 1]
        bz = blocks[t, 2]
        i0 = bx * B
        j0 = by * B
        k0 = bz * B
        i1 = min(n0, i0 + B) - 1
        j1 = min(n1, j0 + B) - 1
        k1 = min(n2, k0 + B) - 1
        acc = np.zeros(64)
        # Per kernel, the (y, z) part of q^2 on the B x B lanes of an x-slice of the block.
        T = np.empty(16)
        U = np.empty(16)
        czlo = max(0, bz - R)
        czhi = min(nbz - 1, bz + R)
        for cx in range(max(0, bx - R), min(nbx, bx + R + 1)):
            for cy in range(max(0, by - R), min(nby, by + R + 1)):
                row = (cx * nby + cy) * nbz
                for p in range(cell_start[row + czlo], cell_start[row + czhi + 1]):
                    cpx = c[p, 0]
                    cpy = c[p, 1]
                    cpz = c[p, 2]
                    ilo = max(i0, int(math.ceil((cpx - ext[p, 0] - origin[0]) * inv_s)))
                    ihi = min(i1, int(math.floor((cpx + ext[p, 0] - origin[0]) * inv_s)))
                    if ilo > ihi:
                        continue
                    if int(math.ceil((cpy - ext[p, 1] - origin[1]) * inv_s)) > j1 or \
                            int(math.floor((cpy + ext[p, 1] - origin[1]) * inv_s)) < j0:
                        continue
                    if int(math.ceil((cpz - ext[p, 2] - origin[2]) * inv_s)) > k1 or \
                            int(math.floor((cpz + ext[p, 2] - origin[2]) * inv_s)) < k0:
                        continue
                    m00 = m[p, 0]
                    m01 = m[p, 1]
                    m02 = m[p, 2]
                    m11 = m[p, 3]
                    m12 = m[p, 4]
                    m22 = m[p, 5]
                    w = wk[p]
                    for l in range(16):
                        ry = origin[1] + (j0 + (l >> 2)) * s - cpy
                        rz = origin[2] + (k0 + (l & 3)) * s - cpz
                        T[l] = m11 * ry * ry + 2.0 * m12 * ry * rz + m22 * rz * rz
                        U[l] = 2.0 * (m01 * ry + m02 * rz)
                    for i in range(ilo, ihi + 1):
                        rx = origin[0] + i * s - cpx
                        A = m00 * rx * rx
                        base = np.uint64((i - i0) * 16)
                        # Every lane, in or out of the support (q clamped to 1 adds exactly 0):
                        # branch-free over unsigned indices, so LLVM vectorises it.
                        for l in range(np.uint64(16)):
                            q2 = A + rx * U[l] + T[l]
                            q = math.sqrt(min(max(q2, 0.0), 1.0))
                            f = 1.0 - q
                            w1 = 6.0 * q * q * (q - 1.0) + 1.0
                            w2 = 2.0 * f * f * f
                            acc[base + l] += w * (w1 if q <= 0.5 else w2)
        for a in range(64):
            data[t, a >> 4, (a >> 2) & 3, a & 3] = acc[a]


def splat_blocks(c, m, wk, ext, cell_start, R, origin, s, B, n0, n1, n2, blocks, data):
    """data[t] = the kernel sum at every sample of block blocks[t] (the whole field's sums).

    Particles come sorted by the block (cell of B samples per axis) their centre lies in,
    C order, with ``cell_start`` the start of each cell's particles: a block gathers the
    particles of the cells within ``R`` cells (``R`` at least the largest support extent
    over the cell size) and adds each one's contributions to the samples inside its
    support box, in that fixed order, into a float64 accumulator rounded once to float32.
    So a sample's value does not depend on which other blocks are evaluated, nor on the
    thread count (each block is written by one thread).

    ``wk`` is w det(G) 8/pi; q^2 = r^T M r with r = sample - centre; P~ as in
    :func:`mpfluids.surface.colour_field._accumulate_row` (q clamped to 1). For a kernel
    whose support box meets the block, every x-slice within that box is evaluated on all
    B^2 (y, z) lanes at once (vectorised; lanes outside the support add exactly 0).
    """
    if B != 4:
        raise ValueError(f"block must be 4 samples per axis (the vectorised splat's 16 lanes), got {B}")
    _splat_blocks4(c, m, wk, ext, cell_start, R, origin, s, n0, n1, n2, blocks, data)


@nb.njit(cache=True, parallel=True)
def _verify(cls, sel, index, data, B, n0, n1, n2, hi_level, lo_level, has_lo, bad):
    """bad[b] = 1 for a high (low) block with a band sample within one sample at or below hi_level
    (at or above lo_level), or a zero block with one at or above hi_level (or, with a low
    level, at or below lo_level). Only the samples of the band blocks marked in ``sel`` are
    checked (all band blocks first, then the ones demoted in the last round: the others
    have not changed). Band samples are read from the stored blocks."""
    nbx, nby, nbz = cls.shape
    for bx in nb.prange(nbx):
        for by in range(nby):
            for bz in range(nbz):
                bad[bx, by, bz] = 0
                c0 = cls[bx, by, bz]
                if c0 != 1 and c0 != 2 and c0 != 4:
                    continue
                near_band = False
                for a in range(max(0, bx - 1), min(nbx, bx + 2)):
                    for b in range(max(0, by - 1), min(nby, by + 2)):
                        for d in range(max(0, bz - 1), min(nbz, bz + 2)):
                            if sel[a, b, d] != 0:
                                near_band = True
                if not near_band:
                    continue
                i0 = bx * B
                j0 = by * B
                k0 = bz * B
                i1 = min(n0, i0 + B) - 1
                j1 = min(n1, j0 + B) - 1
                k1 = min(n2, k0 + B) - 1
                fail = False
                # The one-sample shell of the block, visited per band neighbour: the face,
                # edge or corner of the shell that lies in that neighbour.
                for a in range(max(0, bx - 1), min(nbx, bx + 2)):
                    ia = i0 - 1 if a < bx else (i0 if a == bx else i1 + 1)
                    ib = i0 - 1 if a < bx else (i1 if a == bx else i1 + 1)
                    for b in range(max(0, by - 1), min(nby, by + 2)):
                        ja = j0 - 1 if b < by else (j0 if b == by else j1 + 1)
                        jb = j0 - 1 if b < by else (j1 if b == by else j1 + 1)
                        for d in range(max(0, bz - 1), min(nbz, bz + 2)):
                            if sel[a, b, d] == 0 or fail:
                                continue
                            t = index[a, b, d]
                            ka = k0 - 1 if d < bz else (k0 if d == bz else k1 + 1)
                            kb = k0 - 1 if d < bz else (k1 if d == bz else k1 + 1)
                            for i in range(ia, min(ib, n0 - 1) + 1):
                                for j in range(ja, min(jb, n1 - 1) + 1):
                                    for k in range(ka, min(kb, n2 - 1) + 1):
                                        v = data[t, i - a * B, j - b * B, k - d * B]
                                        if c0 == 1 and not v > hi_level:
                                            fail = True
                                        elif c0 == 2 and not v < lo_level:
                                            fail = True
                                        elif c0 == 4 and not (v < hi_level and (not has_lo or v > lo_level)):
                                            fail = True
                if fail:
                    bad[bx, by, bz] = 1


def _by_block(c, origin, cs, nbs):
    """Stable order of the kernels by the block their centre lies in (C order), and each block's start."""
    cell = np.floor((c - origin) / cs).astype(np.int64)
    for a in range(3):
        np.clip(cell[:, a], 0, nbs[a] - 1, out=cell[:, a])
    key = (cell[:, 0] * nbs[1] + cell[:, 1]) * nbs[2] + cell[:, 2]
    order = np.argsort(key, kind="stable")  # stable: fixed summation order per sample
    cell_start = np.zeros(int(np.prod(nbs)) + 1, dtype=np.int64)
    np.cumsum(np.bincount(key, minlength=int(np.prod(nbs))), out=cell_start[1:])
    return order, cell_start


class _BlockSplatter:
    """The kernels sorted by block, ready to evaluate the exact field on any list of blocks."""

    def __init__(self, grid, c, metric, wdet, extent, B):
        self.grid = grid
        self.B = B
        self.nbs = tuple((n + B - 1) // B for n in grid.shape)
        cs = B * float(grid.spacing)
        order, self.cell_start = _by_block(c, grid.origin, cs, self.nbs)
        self.c = np.ascontiguousarray(c[order])
        self.m = np.ascontiguousarray(metric[order])
        self.wk = np.ascontiguousarray(wdet[order] * _K1)
        self.ext = np.ascontiguousarray(extent[order])
        # A centre in cell b + R + 1 is more than R cs - (B - 1) s >= the largest extent away from
        # block b (up to rounding at exactly the support radius, where the kernel is 0).
        self.R = int(math.ceil(float(extent.max()) / cs - 1e-9)) if c.shape[0] else 0

    def __call__(self, blocks):
        B = self.B
        data = np.empty((blocks.shape[0], B, B, B), dtype=np.float32)
        if blocks.shape[0]:
            n0, n1, n2 = self.grid.shape
            splat_blocks(self.c, self.m, self.wk, self.ext, self.cell_start, self.R, self.grid.origin,
                         float(self.grid.spacing), B, n0, n1, n2, blocks, data)
        return data


def splat_exact_sparse(grid: Grid, centres, metric, det, extent, weights, *, block: int = DEFAULT_BLOCK,
                       offset: float = 0.0) -> SparseField:
    """The exact field of :func:`~mpfluids.surface.colour_field.splat` as a :class:`SparseField`:
    every block a support reaches stored, the others (exactly 0) constant; minus ``offset``."""
    B = int(block)
    nbs = tuple((n + B - 1) // B for n in grid.shape)
    c = centres
    if c.shape[0] == 0:
        return SparseField.constant(grid, B, np.float32(0.0) - np.float32(offset))
    s = float(grid.spacing)
    touched = np.zeros(nbs, dtype=np.uint8)
    _touch(c, extent, grid.origin, s, B, *grid.shape, touched)
    blocks = np.argwhere(touched).astype(np.int64)
    data = _BlockSplatter(grid, c, metric, weights * det, extent, B)(blocks)
    index = np.full(nbs, -1, dtype=np.int32)
    index[tuple(blocks.T)] = np.arange(blocks.shape[0], dtype=np.int32)
    if offset != 0.0:
        data -= np.float32(offset)
    return SparseField(grid, B, index, np.full(nbs, np.float32(0.0) - np.float32(offset), dtype=np.float32), data)


def _slabs(c, origin0, s, n0):
    slab = np.clip(np.floor((c[:, 0] - origin0) / s), 0, n0 - 1).astype(np.int64)
    order = np.argsort(slab, kind="stable")  # stable: fixed summation order per sample
    slab_start = np.searchsorted(slab[order], np.arange(n0 + 1)).astype(np.int64)
    return order, slab_start


def splat_narrow(grid: Grid, centres, metric, det, extent, weights, *, hi_level: float, hi_thr: float,
                 hi_fill: float, lo_level: float | None = None, lo_thr: float | None = None,
                 lo_fill: float | None = None, block: int = DEFAULT_BLOCK, offset: float = 0.0, out=None,
                 sparse: bool = False, stats: dict | None = None):
    """The field of :func:`~mpfluids.surface.colour_field.splat`, exact only where a level can be crossed.

    Parameters
    ----------
    grid, centres, metric, det, extent, weights
        As for :func:`~mpfluids.surface.colour_field.splat` (already validated arrays).
    hi_level : float
        Largest level whose crossings must be exact (the iso value; +eps for the signed field).
    hi_thr, hi_fill : float
        Blocks whose corners all reach ``hi_thr`` (> ``hi_level``) are filled with ``hi_fill`` (> ``hi_level``).
    lo_level, lo_thr, lo_fill : float, optional
        The same below: blocks whose corners all stay at or below ``lo_thr`` (< ``lo_level``)
        are filled with ``lo_fill``; default no low class (per-phase fields, >= 0).
    block : int
        Block edge in samples (default 4: one particle spacing at cell size d/4).
    offset : float
        Subtracted from the result (every sample, filled or exact), e.g. the iso value.
    out : ndarray of float32, shape ``grid.shape``, optional
        Written in place (C-contiguous) instead of a new array (dense result only).
    sparse : bool
        Return the :class:`~mpfluids.surface.sparse.SparseField` (band blocks stored, the
        others constant) instead of a dense array: no pass over the whole grid.
    stats : dict, optional
        Filled with the fraction of blocks of each class and the number of demotions.

    Returns
    -------
    ndarray of float32, shape ``grid.shape`` (or SparseField): exact in band blocks, the
    fill values elsewhere (see the module docstring).
    """
    c, metric, det, extent, weights = centres, metric, det, extent, weights
    B = int(block)
    if B < 1:
        raise ValueError(f"block must be a positive number of samples, got {block!r}")
    has_lo = lo_thr is not None
    if lo_level is None:
        lo_level = hi_level
    if not hi_thr > hi_level or not hi_fill > hi_level:
        raise ValueError("hi_thr and hi_fill must lie above hi_level")
    if has_lo and (lo_fill is None or not lo_thr < lo_level or not lo_fill < lo_level):
        raise ValueError("lo_thr and lo_fill must lie below lo_level")
    if out is not None and (out.shape != grid.shape or out.dtype != np.float32 or not out.flags.c_contiguous):
        raise ValueError(f"out must be a C-contiguous float32 array of shape {grid.shape}")
    field = _band(grid, c, metric, det, extent, weights, B, float(hi_level), float(hi_thr), float(hi_fill),
                  float(lo_level), None if lo_thr is None else float(lo_thr),
                  None if lo_fill is None else float(lo_fill), has_lo, offset, stats)
    if sparse:
        return field
    return field.dense(out=out)


def _band(grid, c, metric, det, extent, weights, B, hi_level, hi_thr, hi_fill, lo_level, lo_thr, lo_fill, has_lo,
          offset, stats):
    n0, n1, n2 = grid.shape
    nbs = tuple((n + B - 1) // B for n in grid.shape)
    s = float(grid.spacing)
    if c.shape[0] == 0:
        return SparseField.constant(grid, B, np.float32(0.0) - np.float32(offset))
    wdet = weights * det
    work = float(np.sum((4.0 * math.pi / 3.0) / (det * s**3))) / grid.n_cells  # support samples per grid sample
    # 1. Blocks the supports reach.
    touched = np.zeros(nbs, dtype=np.uint8)
    _touch(c, extent, grid.origin, s, B, n0, n1, n2, touched)
    # 2. The exact field on the block corners (a coarse grid of spacing B s).
    cs = B * s
    cshape = tuple(n + 1 for n in nbs)
    coarse = np.zeros(cshape, dtype=np.float32)
    order, slab_start = _slabs(c, grid.origin[0], cs, cshape[0])
    reach_c = int(math.ceil(extent[:, 0].max() / cs)) + 1
    _splat(c[order], metric[order], wdet[order], extent[order], slab_start, reach_c, grid.origin, cs, coarse)
    # 3. The classes from the corners; then, for the blocks left as band, rigorous bounds
    #    over the block (for the zero class).
    splatter = _BlockSplatter(grid, c, metric, wdet, extent, B)
    # Margin for the rounding of the float32 sums.
    zero_hi = float(hi_level) - 1e-4 * abs(float(hi_level)) - 1e-6
    zero_lo = (float(lo_level) + 1e-4 * abs(float(lo_level)) + 1e-6) if has_lo else -np.inf
    cls0 = np.empty(nbs, dtype=np.uint8)
    _classify(touched, coarse, float(hi_thr), float(lo_thr) if has_lo else 0.0, has_lo, cls0)
    cand = np.argwhere(cls0 == BAND).astype(np.int64)
    if cand.shape[0]:
        amax = np.empty(c.shape[0])
        _largest_semi_axis(splatter.m, amax)
        ub_pos = np.empty(cand.shape[0])
        ub_neg = np.empty(cand.shape[0])
        _upper_bounds_blocks(splatter.c, splatter.wk, splatter.ext, amax, splatter.cell_start, splatter.R,
                             grid.origin, s, B, n0, n1, n2, cand, ub_pos, ub_neg)
        zero = (ub_pos < zero_hi) & (ub_neg > zero_lo)  # provably between the levels (below the iso value)
        cls0[tuple(cand[zero].T)] = ZERO
        del ub_pos, ub_neg
    cls = np.empty_like(cls0)
    _demote_mixed(cls0, cls)
    del cls0, coarse, touched
    # 4. Exact sums in the band blocks (stored), then the border check (repeated on demoted blocks).
    index = np.full(nbs, -1, dtype=np.int32)
    blocks = np.argwhere(cls == BAND).astype(np.int64)
    index[tuple(blocks.T)] = np.arange(blocks.shape[0], dtype=np.int32)
    chunks = [splatter(blocks)]
    n_stored = blocks.shape[0]
    bad = np.empty_like(cls)
    demoted = 0
    rounds = 0
    sel = (cls == BAND).view(np.uint8)
    while True:
        data = chunks[0] if len(chunks) == 1 else np.concatenate(chunks)
        chunks = [data]
        _verify(cls, sel, index, data, B, n0, n1, n2, float(hi_level), float(lo_level), has_lo, bad)
        rounds += 1
        if not bad.any():
            break
        new = np.argwhere(bad).astype(np.int64)
        demoted += int(new.shape[0])
        cls[tuple(new.T)] = BAND
        index[tuple(new.T)] = np.arange(n_stored, n_stored + new.shape[0], dtype=np.int32)
        n_stored += new.shape[0]
        chunks.append(splatter(new))
        sel = bad.copy()
    # Filled blocks get their final value (fill - offset); band blocks hold the sums minus offset.
    fills = np.array([np.float32(0.0) - np.float32(offset), np.float32(hi_fill) - np.float32(offset),
                      np.float32(lo_fill if has_lo else 0.0) - np.float32(offset), 0.0,
                      np.float32(0.0) - np.float32(offset)], dtype=np.float32)
    if offset != 0.0:
        data -= np.float32(offset)
    field = SparseField(grid, B, index, fills[cls], data)
    if stats is not None:
        total = cls.size
        stats.update(mode="band", work=work, block=B, blocks=int(total), band=float(np.count_nonzero(cls == BAND)) / total,
                     high=float(np.count_nonzero(cls == HIGH)) / total, low=float(np.count_nonzero(cls == LOW)) / total,
                     untouched=float(np.count_nonzero(cls == UNTOUCHED)) / total,
                     zero=float(np.count_nonzero(cls == ZERO)) / total, demoted=demoted, rounds=rounds)
    return field
