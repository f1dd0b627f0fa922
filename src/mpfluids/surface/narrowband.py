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
4. *Zero* blocks: a rigorous bound of the field over the whole block, sum over kernels
   of w det(G) P(dist(c, block) / a_max) (|G r| >= |r| / a_max, P decreasing), shows it
   stays below ``hi_level`` (and above ``lo_level``); they are filled with 0.
5. Every other touched block is *band* and evaluated exactly, splatting only the
   particles whose support reaches a band block.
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

Where the particles are sparse on a large grid (splashes: fewer than :data:`MIN_WORK`
support samples per grid sample) the passes over the grid cost more than the band saves,
and :func:`splat_narrow` splats exactly everywhere.

Parallel kernels run over x-slabs (of samples or of blocks), each thread writing only its
own slab with the kernels in a fixed order: bitwise deterministic for any thread count.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .anisotropic import _jacobi3
from .colour_field import _K1, _accumulate_row, _splat, row_chord
from .grid import Grid

__all__ = ["splat_narrow", "BAND", "HIGH", "LOW", "UNTOUCHED", "ZERO", "DEFAULT_BLOCK"]

UNTOUCHED, HIGH, LOW, BAND, ZERO = 0, 1, 2, 3, 4
DEFAULT_BLOCK = 4
#: The band pays off when the full splat would evaluate at least this many kernel samples
#: per grid sample (dense fluid: about 13 for the 250k block); below it (sparse splashes on
#: large grids) the extra passes over the grid cost more than they save, and the field is
#: splatted exactly everywhere.
MIN_WORK = 4.0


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


@nb.njit(cache=True)
def _relevant(c, ext, origin, s, B, n0, n1, n2, target, out):
    """out[p] = 1 if the support box of kernel p (widened by one sample) reaches a target block."""
    for p in range(c.shape[0]):
        out[p] = 0
        i0 = max(0, int(math.ceil((c[p, 0] - ext[p, 0] - origin[0]) / s)) - 1)
        i1 = min(n0 - 1, int(math.floor((c[p, 0] + ext[p, 0] - origin[0]) / s)) + 1)
        j0 = max(0, int(math.ceil((c[p, 1] - ext[p, 1] - origin[1]) / s)) - 1)
        j1 = min(n1 - 1, int(math.floor((c[p, 1] + ext[p, 1] - origin[1]) / s)) + 1)
        k0 = max(0, int(math.ceil((c[p, 2] - ext[p, 2] - origin[2]) / s)) - 1)
        k1 = min(n2 - 1, int(math.floor((c[p, 2] + ext[p, 2] - origin[2]) / s)) + 1)
        if i0 > i1 or j0 > j1 or k0 > k1:
            continue
        found = False
        for bx in range(i0 // B, i1 // B + 1):
            for by in range(j0 // B, j1 // B + 1):
                for bz in range(k0 // B, k1 // B + 1):
                    if target[bx, by, bz]:
                        found = True
                        break
                if found:
                    break
            if found:
                break
        if found:
            out[p] = 1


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
def _upper_bounds(c, wk, ext, amax, slab_start, reach, origin, s, B, n0, n1, n2, ub_pos, ub_neg):
    """Bounds of the field over every block: sum over kernels of wk P(dist(c, block) / a_max).

    |G r| >= |r| / a_max and P decreases, so the positive (negative) weights' sum bounds the
    field from above (below) on the whole block. Parallel over x-slabs of blocks, kernels in
    a fixed order: deterministic.
    """
    nbx, nby, nbz = ub_pos.shape
    bs = B * s
    for bx in nb.prange(nbx):
        x0 = origin[0] + bx * bs
        x1 = origin[0] + min(n0 - 1, bx * B + B - 1) * s
        lo = max(0, bx - reach)
        hi = min(nbx - 1, bx + reach)
        for p in range(slab_start[lo], slab_start[hi + 1]):
            dx = max(0.0, max(x0 - c[p, 0], c[p, 0] - x1))
            if dx > ext[p, 0]:
                continue
            am = amax[p]
            j0 = max(0, int(math.floor((c[p, 1] - ext[p, 1] - origin[1]) / bs)))
            j1 = min(nby - 1, int(math.floor((c[p, 1] + ext[p, 1] - origin[1]) / bs)))
            k0 = max(0, int(math.floor((c[p, 2] - ext[p, 2] - origin[2]) / bs)))
            k1 = min(nbz - 1, int(math.floor((c[p, 2] + ext[p, 2] - origin[2]) / bs)))
            for by in range(j0, j1 + 1):
                y0 = origin[1] + by * bs
                y1 = origin[1] + min(n1 - 1, by * B + B - 1) * s
                dy = max(0.0, max(y0 - c[p, 1], c[p, 1] - y1))
                for bz in range(k0, k1 + 1):
                    z0 = origin[2] + bz * bs
                    z1 = origin[2] + min(n2 - 1, bz * B + B - 1) * s
                    dz = max(0.0, max(z0 - c[p, 2], c[p, 2] - z1))
                    q = math.sqrt(dx * dx + dy * dy + dz * dz) / am
                    if q >= 1.0:
                        continue
                    if q <= 0.5:
                        w = 6.0 * q * q * (q - 1.0) + 1.0
                    else:
                        f = 1.0 - q
                        w = 2.0 * f * f * f
                    v = wk[p] * w
                    if v > 0.0:
                        ub_pos[bx, by, bz] += v
                    else:
                        ub_neg[bx, by, bz] += v


@nb.njit(cache=True, parallel=True)
def _classify(touched, coarse, hi_thr, lo_thr, has_lo, ub_pos, ub_neg, zero_hi, zero_lo, cls):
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
                elif ub_pos[bx, by, bz] < zero_hi and ub_neg[bx, by, bz] > zero_lo:
                    cls[bx, by, bz] = 4  # ZERO: provably between the levels (below the iso value)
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
def _fill(cls, B, fills, field):
    nx, ny, nz = field.shape
    for i in nb.prange(nx):
        bx = i // B
        for j in range(ny):
            by = j // B
            for bz in range(cls.shape[2]):
                v = fills[cls[bx, by, bz]]
                for k in range(bz * B, min(nz, bz * B + B)):
                    field[i, j, k] = v


@nb.njit(cache=True, parallel=True)
def _zero_blocks(target, B, field):
    nx, ny, nz = field.shape
    for i in nb.prange(nx):
        bx = i // B
        for j in range(ny):
            by = j // B
            for bz in range(target.shape[2]):
                if target[bx, by, bz]:
                    for k in range(bz * B, min(nz, bz * B + B)):
                        field[i, j, k] = 0.0


@nb.njit(cache=True, parallel=True)
def _offset_blocks(target, B, field, offset):
    nx, ny, nz = field.shape
    for i in nb.prange(nx):
        bx = i // B
        for j in range(ny):
            by = j // B
            for bz in range(target.shape[2]):
                if target[bx, by, bz]:
                    for k in range(bz * B, min(nz, bz * B + B)):
                        field[i, j, k] -= offset


@nb.njit(cache=True, parallel=True)
def _splat_blocks(c, m, wdet, ext, slab_start, reach, origin, s, B, target, rowany, field):
    """:func:`colour_field._splat`, restricted to the samples of target blocks (same sums, same order)."""
    nx, ny, nz = field.shape
    flat = field.reshape(nx * ny * nz)
    inv_s = 1.0 / s
    for i in nb.prange(nx):
        bx = i // B
        if rowany[bx, :].sum() == 0:
            continue
        px = origin[0] + i * s
        lo = max(0, i - reach)
        hi = min(nx - 1, i + reach)
        for p in range(slab_start[lo], slab_start[hi + 1]):
            rx = px - c[p, 0]
            if abs(rx) > ext[p, 0]:
                continue
            jlo = max(0, int(math.ceil((c[p, 1] - ext[p, 1] - origin[1]) * inv_s)))
            jhi = min(ny - 1, int(math.floor((c[p, 1] + ext[p, 1] - origin[1]) * inv_s)))
            m00 = m[p, 0]
            m01 = m[p, 1]
            m02 = m[p, 2]
            m11 = m[p, 3]
            m12 = m[p, 4]
            m22 = m[p, 5]
            inv_a = 1.0 / m22
            wk = wdet[p] * _K1
            for j in range(jlo, jhi + 1):
                by = j // B
                if rowany[bx, by] == 0:
                    continue
                ry = origin[1] + j * s - c[p, 1]
                a, b, cc, klo, khi = row_chord(rx, ry, c[p, 2], m00, m01, m02, m11, m12, m22, inv_a,
                                               origin[2], inv_s, nz)
                if klo > khi:
                    continue
                z_lo = origin[2] + klo * s - c[p, 2]
                base = (i * ny + j) * nz
                # Runs of consecutive target blocks along z in one go (the same sums as
                # colour_field._splat, sample by sample).
                bz = klo // B
                bz_end = khi // B
                while bz <= bz_end:
                    if target[bx, by, bz] == 0:
                        bz += 1
                        continue
                    run = bz
                    while run + 1 <= bz_end and target[bx, by, run + 1] != 0:
                        run += 1
                    _accumulate_row(flat, base, klo, max(klo, bz * B), min(khi, run * B + B - 1), z_lo, s, a, b, cc, wk)
                    bz = run + 1


@nb.njit(cache=True, parallel=True)
def _verify(cls, B, field, hi_level, lo_level, has_lo, bad):
    """bad[b] = 1 for a high (low) block with a band sample within one sample at or below hi_level
    (at or above lo_level), or a zero block with one at or above hi_level (or, with a low
    level, at or below lo_level)."""
    nbx, nby, nbz = cls.shape
    nx, ny, nz = field.shape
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
                            if cls[a, b, d] == 3:
                                near_band = True
                if not near_band:
                    continue
                i0 = bx * B
                j0 = by * B
                k0 = bz * B
                i1 = min(nx, i0 + B) - 1
                j1 = min(ny, j0 + B) - 1
                k1 = min(nz, k0 + B) - 1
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
                            if cls[a, b, d] != 3 or fail:
                                continue
                            ka = k0 - 1 if d < bz else (k0 if d == bz else k1 + 1)
                            kb = k0 - 1 if d < bz else (k1 if d == bz else k1 + 1)
                            for i in range(ia, min(ib, nx - 1) + 1):
                                for j in range(ja, min(jb, ny - 1) + 1):
                                    for k in range(ka, min(kb, nz - 1) + 1):
                                        v = field[i, j, k]
                                        if c0 == 1 and not v > hi_level:
                                            fail = True
                                        elif c0 == 2 and not v < lo_level:
                                            fail = True
                                        elif c0 == 4 and not (v < hi_level and (not has_lo or v > lo_level)):
                                            fail = True
                if fail:
                    bad[bx, by, bz] = 1


def _slabs(c, origin0, s, n0):
    slab = np.clip(np.floor((c[:, 0] - origin0) / s), 0, n0 - 1).astype(np.int64)
    order = np.argsort(slab, kind="stable")  # stable: fixed summation order per sample
    slab_start = np.searchsorted(slab[order], np.arange(n0 + 1)).astype(np.int64)
    return order, slab_start


def splat_narrow(grid: Grid, centres, metric, det, extent, weights, *, hi_level: float, hi_thr: float,
                 hi_fill: float, lo_level: float | None = None, lo_thr: float | None = None,
                 lo_fill: float | None = None, block: int = DEFAULT_BLOCK, offset: float = 0.0, out=None,
                 min_work: float | None = None, stats: dict | None = None):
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
        Written in place (C-contiguous) instead of a new array.
    min_work : float, optional
        Splat exactly everywhere (as :func:`~mpfluids.surface.colour_field.splat`) when
        the supports hold fewer than this many samples per grid sample; default
        :data:`MIN_WORK`, 0 always uses the band.
    stats : dict, optional
        Filled with the fraction of blocks of each class and the number of demotions.

    Returns
    -------
    ndarray of float32, shape ``grid.shape``: exact in band and untouched blocks, the fill
    values elsewhere (see the module docstring).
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
    n0, n1, n2 = grid.shape
    nbs = tuple((n + B - 1) // B for n in grid.shape)
    if out is None:
        field = np.empty(grid.shape, dtype=np.float32)
    elif out.shape != grid.shape or out.dtype != np.float32 or not out.flags.c_contiguous:
        raise ValueError(f"out must be a C-contiguous float32 array of shape {grid.shape}")
    else:
        field = out
    s = float(grid.spacing)
    if c.shape[0] == 0:
        field[...] = np.float32(0.0 - offset)
        return field
    wdet = weights * det
    work = float(np.sum((4.0 * math.pi / 3.0) / (det * s**3))) / grid.n_cells  # support samples per grid sample
    if min_work is None:
        min_work = MIN_WORK
    if work < min_work:
        field[...] = 0.0
        order, slab_start = _slabs(c, grid.origin[0], s, n0)
        reach = int(math.ceil(extent[:, 0].max() / s)) + 1
        _splat(c[order], metric[order], wdet[order], extent[order], slab_start, reach, grid.origin, s, field)
        if offset != 0.0:
            field -= np.float32(offset)
        if stats is not None:
            stats.update(mode="exact", work=work, block=B, blocks=0, band=1.0, high=0.0, low=0.0, untouched=0.0,
                         zero=0.0, demoted=0, rounds=0)
        return field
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
    # 3. Rigorous bounds over every block (for the zero class), then the classes.
    amax = np.empty(c.shape[0])
    _largest_semi_axis(metric, amax)
    order, slab_start = _slabs(c, grid.origin[0], cs, nbs[0])
    reach_b = int(math.ceil(extent[:, 0].max() / cs)) + 1
    ub_pos = np.zeros(nbs)
    ub_neg = np.zeros(nbs)
    _upper_bounds(c[order], (wdet * _K1)[order], extent[order], amax[order], slab_start, reach_b, grid.origin, s, B,
                  n0, n1, n2, ub_pos, ub_neg)
    # Margin for the rounding of the float32 sums.
    zero_hi = float(hi_level) - 1e-4 * abs(float(hi_level)) - 1e-6
    zero_lo = (float(lo_level) + 1e-4 * abs(float(lo_level)) + 1e-6) if has_lo else -np.inf
    cls0 = np.empty(nbs, dtype=np.uint8)
    _classify(touched, coarse, float(hi_thr), float(lo_thr) if has_lo else 0.0, has_lo, ub_pos, ub_neg,
              zero_hi, zero_lo, cls0)
    del ub_pos, ub_neg
    cls = np.empty_like(cls0)
    _demote_mixed(cls0, cls)
    del cls0, coarse, touched
    # Filled blocks get their final value (fill - offset); band blocks start from 0.
    fills = np.array([np.float32(0.0) - np.float32(offset), np.float32(hi_fill) - np.float32(offset),
                      np.float32(lo_fill if has_lo else 0.0) - np.float32(offset), 0.0,
                      np.float32(0.0) - np.float32(offset)], dtype=np.float32)
    _fill(cls, B, fills, field)
    # 4. Exact sums in the band, then the border check (repeated on demoted blocks).
    order, slab_start = _slabs(c, grid.origin[0], s, n0)
    cs_, ms_, ws_, es_ = c[order], metric[order], wdet[order], extent[order]
    reach = int(math.ceil(extent[:, 0].max() / s)) + 1
    target = (cls == BAND).view(np.uint8)
    bad = np.empty_like(cls)
    demoted = 0
    rounds = 0
    while True:
        rel = np.empty(cs_.shape[0], dtype=np.uint8)
        _relevant(cs_, es_, grid.origin, s, B, n0, n1, n2, target, rel)
        keep = np.flatnonzero(rel)
        sl = np.searchsorted(keep, slab_start).astype(np.int64)  # slab starts of the kept particles
        rowany = (target.sum(axis=2) > 0).astype(np.uint8)
        _splat_blocks(cs_[keep], ms_[keep], ws_[keep], es_[keep], sl, reach, grid.origin, s, B, target,
                      rowany, field)
        _verify(cls, B, field, float(hi_level), float(lo_level), has_lo, bad)
        rounds += 1
        if not bad.any():
            break
        target = bad.copy()
        demoted += int(target.sum())
        cls[target.astype(bool)] = BAND
        _zero_blocks(target, B, field)
    if offset != 0.0:
        _offset_blocks((cls == BAND).view(np.uint8), B, field, np.float32(offset))
    if stats is not None:
        total = cls.size
        stats.update(mode="band", work=work, block=B, blocks=int(total), band=float(np.count_nonzero(cls == BAND)) / total,
                     high=float(np.count_nonzero(cls == HIGH)) / total, low=float(np.count_nonzero(cls == LOW)) / total,
                     untouched=float(np.count_nonzero(cls == UNTOUCHED)) / total,
                     zero=float(np.count_nonzero(cls == ZERO)) / total, demoted=demoted, rounds=rounds)
    return field
