"""Colour fields on the shared grid: particle volumes and the splatting kernel.

The one splatting kernel here evaluates

    phi(x) = sum_j w_j det(G_j) P(|G_j (x - c_j)|)                     (Eqs. 22, 25, 37)

for every grid sample, with P the cubic spline of unit support (``cubic_w(q, 1)``).
The symmetric colour field (Eq. 22) is the special case G_j = I/h, c_j = x_j, for which
``det(G) P(|G r|) = W(|r|, h)`` exactly; the anisotropic and signed fields pass their
own G_j, smoothed centres and signed weights. One kernel, so the methods differ only in
what they feed it.

Parallelism: :func:`splat` evaluates the field block by block
(:func:`mpfluids.surface.narrowband.splat_blocks`, on the blocks of 4^3 samples that a
support reaches; the others are exactly 0): each block is written by one thread, summing
the kernels in a fixed order (sorted by the block their centre lies in) into a float64
accumulator. Every sample therefore gets the same value whatever the number of threads
and whichever other blocks are evaluated: bitwise deterministic, race-free, no atomics.
The inner loop over a block's 16 (y, z) lanes is branch-free over unsigned offsets, so
LLVM vectorises it (no fast-math: each SIMD lane computes what the scalar loop would).
:func:`splat_sparse` returns the same field block-sparse
(:class:`~mpfluids.surface.sparse.SparseField`).

``_splat`` (x-slabs of the grid, each thread writing its own slab, z-rows cut to the
support's chord) evaluates the field on the coarse grid of block corners for the narrow
band's classification.

:func:`splat_band` is the narrow-band variant used by ``extract_surfaces``
(:mod:`mpfluids.surface.narrowband`).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..kernels import cubic_w
from ..neighbors import CellGrid, assign_cells, cell_coord, counting_sort, row_range
from ..grid import Grid

__all__ = ["number_density", "particle_volumes", "splat", "splat_sparse", "splat_band", "symmetric_colour_field", "isotropic_kernels"]


@nb.njit(cache=True, parallel=True)
def _number_density(xs, cell_start, origin, inv_cell, dims, h, out):
    h2 = h * h
    for i in nb.prange(xs.shape[0]):
        cx = cell_coord(xs[i, 0], origin[0], inv_cell, dims[0])
        cy = cell_coord(xs[i, 1], origin[1], inv_cell, dims[1])
        cz = cell_coord(xs[i, 2], origin[2], inv_cell, dims[2])
        s_ = 0.0
        for dz in range(-1, 2):
            for dy in range(-1, 2):
                s, e = row_range(cell_start, dims, cx, cy + dy, cz + dz)
                for j in range(s, e):
                    d0 = xs[i, 0] - xs[j, 0]
                    d1 = xs[i, 1] - xs[j, 1]
                    d2 = xs[i, 2] - xs[j, 2]
                    r2 = d0 * d0 + d1 * d1 + d2 * d2
                    if r2 <= h2:
                        s_ += cubic_w(math.sqrt(r2), h)
        out[i] = s_


def _check_positions(positions) -> np.ndarray:
    x = np.ascontiguousarray(positions, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"positions must have shape (n, 3), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("positions must be finite")
    return x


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
    x = _check_positions(positions)
    if not support_radius > 0:
        raise ValueError(f"support_radius must be positive [m], got {support_radius!r}")
    n = x.shape[0]
    if n == 0:
        return np.zeros(0)
    cg = CellGrid.covering(x.min(axis=0), x.max(axis=0), support_radius)
    order, cell_start = counting_sort(assign_cells(x, cg), cg)
    out_sorted = np.empty(n)
    _number_density(x[order], cell_start, cg.origin, 1.0 / cg.cell_size, cg.dims, float(support_radius), out_sorted)
    out = np.empty(n)
    out[order] = out_sorted
    return out


def particle_volumes(positions, support_radius: float) -> np.ndarray:
    """Particle volumes m_j / rho_j = 1 / delta_j of the modified density model (Eq. 9) [m^3]."""
    return 1.0 / number_density(positions, support_radius)


def isotropic_kernels(positions, support_radius: float):
    """Kernel data (centres, metric M = G^T G, det G, half extents) of W(r, h) for :func:`splat`.

    Returns
    -------
    centres : ndarray, shape (n, 3) [m]
    metric : ndarray, shape (n, 6), (M00, M01, M02, M11, M12, M22) [1/m^2]
    det : ndarray, shape (n,) [1/m^3]
    extent : ndarray, shape (n, 3), half extent of the support along x, y, z [m]
    """
    x = _check_positions(positions)
    n = x.shape[0]
    h = float(support_radius)
    metric = np.zeros((n, 6))
    metric[:, [0, 3, 5]] = 1.0 / (h * h)
    return x, metric, np.full(n, 1.0 / h**3), np.full((n, 3), h)


_K1 = 8.0 / math.pi  # cubic spline normalisation of unit support, cubic_w(q, 1) = _K1 P~(q)


@nb.njit(cache=True, inline="always")
def _accumulate_row(flat, base, klo, k0, k1, z_lo, s, a, b, cc, wk):
    """flat[base + k] += wk P~(q) for k in k0..k1, q^2 = a rz^2 + 2 b rz + cc, rz = z_lo + (k - klo) s.

    ``flat`` is the field raveled (C order), ``base`` the flat index of sample (i, j, 0).

    P~ is the cubic spline of unit support without its constant (wk carries 8/pi):
    6 q^3 - 6 q^2 + 1 for q <= 1/2, 2 (1 - q)^3 up to q = 1, 0 beyond (q clamped to 1).
    Written branch-free over unsigned offsets so that LLVM vectorises it (SIMD lanes
    compute exactly what the scalar loop would: no reassociation, no fast-math).
    """
    start = np.uint64(base + klo)
    for kk in range(np.uint64(k0 - klo), np.uint64(k1 + 1 - klo)):
        rz = z_lo + np.float64(kk) * s
        q2 = a * rz * rz + 2.0 * b * rz + cc
        q = math.sqrt(min(max(q2, 0.0), 1.0))
        f = 1.0 - q
        w1 = 6.0 * q * q * (q - 1.0) + 1.0
        w2 = 2.0 * f * f * f
        flat[start + kk] += wk * (w1 if q <= 0.5 else w2)


@nb.njit(cache=True, inline="always")
def row_chord(rx, ry, cz, m00, m01, m02, m11, m12, m22, inv_a, oz, inv_s, nz):
    """Samples klo..khi of the z-row at offset (rx, ry) inside a particle's support.

    |G r|^2 = r^T M r <= 1 is a quadratic in rz along the row, a rz^2 + 2 b rz + cc <= 1;
    only the chord inside the support is visited. Returns (a, b, cc, klo, khi), with
    klo > khi when the row misses the support.
    """
    a = m22
    b = m02 * rx + m12 * ry
    cc = m00 * rx * rx + 2.0 * m01 * rx * ry + m11 * ry * ry
    disc = b * b - a * (cc - 1.0)
    if disc <= 0.0:
        return a, b, cc, 1, 0
    sq = math.sqrt(disc)
    zlo = cz + (-b - sq) * inv_a
    zhi = cz + (-b + sq) * inv_a
    klo = max(0, int(math.ceil((zlo - oz) * inv_s)))
    khi = min(nz - 1, int(math.floor((zhi - oz) * inv_s)))
    return a, b, cc, klo, khi


@nb.njit(cache=True, parallel=True)
def _splat(c, m, wdet, ext, slab_start, reach, origin, s, field):
    nx, ny, nz = field.shape
    flat = field.reshape(nx * ny * nz)
    inv_s = 1.0 / s
    for i in nb.prange(nx):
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
                ry = origin[1] + j * s - c[p, 1]
                a, b, cc, klo, khi = row_chord(rx, ry, c[p, 2], m00, m01, m02, m11, m12, m22, inv_a,
                                               origin[2], inv_s, nz)
                if klo > khi:
                    continue
                _accumulate_row(flat, (i * ny + j) * nz, klo, klo, khi, origin[2] + klo * s - c[p, 2], s, a, b, cc, wk)


def _check_kernels(centres, metric, det, extent, weights):
    c = _check_positions(centres)
    n = c.shape[0]
    metric = np.ascontiguousarray(metric, dtype=np.float64)
    det = np.ascontiguousarray(det, dtype=np.float64)
    extent = np.ascontiguousarray(extent, dtype=np.float64)
    weights = np.ascontiguousarray(weights, dtype=np.float64)
    if metric.shape != (n, 6):
        raise ValueError(f"metric must have shape ({n}, 6), got {metric.shape}")
    if det.shape != (n,) or weights.shape != (n,):
        raise ValueError(f"det and weights must have shape ({n},), got {det.shape} and {weights.shape}")
    if extent.shape != (n, 3) or np.any(extent < 0):
        raise ValueError(f"extent must have shape ({n}, 3) and be non-negative, got {extent.shape}")
    return c, metric, det, extent, weights


def splat(grid: Grid, centres, metric, det, extent, weights, *, out=None) -> np.ndarray:
    """Evaluate phi(x) = sum_j w_j det(G_j) P(|G_j (x - c_j)|) on every grid sample (Eqs. 22, 25, 37).

    Parameters
    ----------
    grid : Grid
        Sampling grid.
    centres : array_like, shape (n, 3)
        Kernel centres c_j [m] (original or smoothed positions).
    metric : array_like, shape (n, 6)
        Upper triangle (M00, M01, M02, M11, M12, M22) of M_j = G_j^T G_j [1/m^2].
    det : array_like, shape (n,)
        det(G_j) [1/m^3], positive.
    extent : array_like, shape (n, 3)
        Half extent of each kernel's support along x, y, z [m]; the kernel is zero
        beyond it (a bounding box of the ellipsoid |G r| <= 1).
    weights : array_like, shape (n,)
        w_j [m^3], e.g. the particle volume 1/delta_j, signed by the colour in the
        binary tree.
    out : ndarray of float32, shape ``grid.shape``, optional
        Field to add into (zeroed if not given).

    Returns
    -------
    ndarray of float32, shape ``grid.shape`` [dimensionless].
    """
    c, metric, det, extent, weights = _check_kernels(centres, metric, det, extent, weights)
    if out is not None and (out.shape != grid.shape or out.dtype != np.float32 or not out.flags.c_contiguous):
        raise ValueError(f"out must be a C-contiguous float32 array of shape {grid.shape}")
    field = splat_sparse(grid, c, metric, det, extent, weights, checked=True)
    if out is None:
        return field.dense()
    out += field.dense()
    return out


def splat_sparse(grid: Grid, centres, metric, det, extent, weights, *, offset: float = 0.0, checked: bool = False):
    """:func:`splat` as a :class:`~mpfluids.surface.sparse.SparseField` (minus ``offset``): the
    blocks the supports reach stored exactly, the others constant (0 - ``offset``)."""
    from .narrowband import splat_exact_sparse

    if not checked:
        centres, metric, det, extent, weights = _check_kernels(centres, metric, det, extent, weights)
    return splat_exact_sparse(grid, centres, metric, det, extent, weights, offset=offset)


def splat_band(grid: Grid, centres, metric, det, extent, weights, **levels):
    """:func:`splat` evaluated exactly only in the blocks that can hold a level crossing.

    The other blocks hold fill values of the right sign (see
    :func:`mpfluids.surface.narrowband.splat_narrow`, which takes ``levels``, and
    ``sparse=True`` for the block-sparse result).
    """
    from .narrowband import splat_narrow

    c, metric, det, extent, weights = _check_kernels(centres, metric, det, extent, weights)
    return splat_narrow(grid, c, metric, det, extent, weights, **levels)


def symmetric_colour_field(grid: Grid, positions, volumes, support_radius: float, *, out=None) -> np.ndarray:
    """Symmetric colour field phi(x) = sum_j V_j W(|x - x_j|, h) on the grid (Eq. 22, Mueller et al. 2003).

    Parameters
    ----------
    grid : Grid
    positions : array_like, shape (n, 3)
        Positions of the particles that make up this field (one phase) [m].
    volumes : array_like, shape (n,)
        m_j / rho_j = 1 / delta_j [m^3], delta over all phases (see :func:`particle_volumes`).
    support_radius : float
        h [m].

    Returns
    -------
    ndarray of float32, shape ``grid.shape``; about 1 inside the fluid, 0 outside.
    """
    if not support_radius > 0:
        raise ValueError(f"support_radius must be positive [m], got {support_radius!r}")
    c, m, det, ext = isotropic_kernels(positions, support_radius)
    return splat(grid, c, m, det, ext, volumes, out=out)
