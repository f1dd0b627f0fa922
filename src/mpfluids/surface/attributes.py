"""Per-vertex data of extracted meshes: normals from the implicit field, particle attributes by SPH.

- :func:`field_normals`: the outward unit normal at each vertex, ``-grad f / |grad f|`` of
  the phase's positive-inside implicit function f. The gradient is taken by central
  differences at the grid samples and interpolated trilinearly to the vertex (smooth
  across cells, unlike the piecewise gradient of the trilinear interpolant, which jumps
  at the cell faces where marching-cubes vertices lie). Where the gradient vanishes the
  area-weighted normal of the adjacent triangles is used.
- :func:`interpolate_attribute`: Shepard-normalised SPH interpolation of a particle
  quantity onto points, ``A(x) = sum_j V_j A_j W(x - x_j) / sum_j V_j W(x - x_j)`` with the
  cubic spline of support radius h (as splashsurf interpolates attributes onto its
  meshes); it reproduces a constant field exactly.

Arrays in, arrays out; the numba kernels run in parallel over vertices.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..grid import Grid, bounding_box
from ..kernels import cubic_w
from ..neighbours import CellGrid, assign_cells, cell_coord, counting_sort, row_range
from ..parallel import GRAIN_PARTICLES, for_chunks
from .colour_field import particle_volumes
from .sparse import SparseField

__all__ = ["field_normals", "result_normals", "mesh_vertex_normals", "interpolate_attribute"]


@nb.njit(cache=True, inline="always")
def _sample(index, fill, data, B, n0, n1, n2, i, j, k):
    # clamped to the grid: one-sided differences at its border
    i = min(max(i, 0), n0 - 1)
    j = min(max(j, 0), n1 - 1)
    k = min(max(k, 0), n2 - 1)
    t = index[i // B, j // B, k // B]
    if t < 0:
        return fill[i // B, j // B, k // B]
    return data[t, i % B, j % B, k % B]


@nb.njit(cache=True, nogil=True)
def _gradients(beg, end, index, fill, data, B, n0, n1, n2, origin, s, verts, out):
    inv = 1.0 / s
    for v in range(beg, end):  # of verts.shape[0], in chunks (for_chunks)
        u0 = (verts[v, 0] - origin[0]) * inv
        u1 = (verts[v, 1] - origin[1]) * inv
        u2 = (verts[v, 2] - origin[2]) * inv
        i0 = min(max(int(math.floor(u0)), 0), n0 - 2) if n0 > 1 else 0
        j0 = min(max(int(math.floor(u1)), 0), n1 - 2) if n1 > 1 else 0
        k0 = min(max(int(math.floor(u2)), 0), n2 - 2) if n2 > 1 else 0
        f0 = min(max(u0 - i0, 0.0), 1.0)
        f1 = min(max(u1 - j0, 0.0), 1.0)
        f2 = min(max(u2 - k0, 0.0), 1.0)
        g0 = 0.0
        g1 = 0.0
        g2 = 0.0
        for a in range(2):
            wa = f0 if a == 1 else 1.0 - f0
            for b in range(2):
                wb = f1 if b == 1 else 1.0 - f1
                for c in range(2):
                    w = wa * wb * (f2 if c == 1 else 1.0 - f2)
                    i = i0 + a
                    j = j0 + b
                    k = k0 + c
                    g0 += w * 0.5 * (_sample(index, fill, data, B, n0, n1, n2, i + 1, j, k)
                                     - _sample(index, fill, data, B, n0, n1, n2, i - 1, j, k))
                    g1 += w * 0.5 * (_sample(index, fill, data, B, n0, n1, n2, i, j + 1, k)
                                     - _sample(index, fill, data, B, n0, n1, n2, i, j - 1, k))
                    g2 += w * 0.5 * (_sample(index, fill, data, B, n0, n1, n2, i, j, k + 1)
                                     - _sample(index, fill, data, B, n0, n1, n2, i, j, k - 1))
        out[v, 0] = g0 * inv
        out[v, 1] = g1 * inv
        out[v, 2] = g2 * inv


def mesh_vertex_normals(vertices, faces, *, with_areas: bool = False):
    """Area-weighted average of the adjacent triangles' normals, normalised.

    The one computation of vertex normals (``--normals``' fallback, Taubin's volume
    correction, the normal-noise metric).

    Parameters
    ----------
    vertices : array_like, shape (m, 3) [m]
    faces : array_like of int, shape (f, 3), counter-clockwise seen from outside
    with_areas : bool
        Also return each vertex's area: a third of its triangles' [m^2].

    Returns
    -------
    ndarray, shape (m, 3), float64; zero for a vertex in no triangle (and the areas, shape
    (m,), with ``with_areas``).
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
        raise ValueError(f"vertices must be (m, 3) and faces (f, 3), got {v.shape} and {f.shape}")
    m = v.shape[0]
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])  # length = twice the area
    corners = f.ravel()  # each face's three corners receive its normal
    out = np.stack([np.bincount(corners, weights=np.repeat(fn[:, c], 3), minlength=m) for c in range(3)], axis=1)
    norm = np.linalg.norm(out, axis=1, keepdims=True)
    out = np.divide(out, norm, out=np.zeros_like(out), where=norm > 0)
    if not with_areas:
        return out
    area = np.bincount(corners, weights=np.repeat(np.linalg.norm(fn, axis=1) / 6.0, 3), minlength=m)
    return out, area


def field_normals(field, vertices, *, grid: Grid | None = None, faces=None) -> np.ndarray:
    """Outward unit normals at mesh vertices from the phase's implicit function.

    Parameters
    ----------
    field : SparseField or ndarray of shape ``grid.shape``
        The phase's implicit function, positive inside, zero on the surface
        (:attr:`SurfaceResult.fields <mpfluids.surface.extract.SurfaceResult>` entries).
    vertices : array_like, shape (m, 3)
        Points on (or near) the surface [m].
    grid : Grid, optional
        Required with a dense ``field``.
    faces : array_like of int, shape (f, 3), optional
        The mesh's triangles: where the field's gradient vanishes their area-weighted
        normal is used instead (else the normal there is zero).

    Returns
    -------
    ndarray, shape (m, 3), float32; unit vectors pointing out of the phase.
    """
    if not isinstance(field, SparseField):
        if grid is None:
            raise ValueError("a dense field needs its grid")
        arr = np.asarray(field)
        if arr.shape != tuple(grid.shape):
            raise ValueError(f"field must have the grid's shape {grid.shape}, got {arr.shape}")
        field = SparseField.from_dense(arr, grid)
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != 3:
        raise ValueError(f"vertices must have shape (m, 3), got {v.shape}")
    g = np.empty_like(v)
    n0, n1, n2 = field.grid.shape
    for_chunks(_gradients, len(v), field.index, field.fill, field.data, field.block, n0, n1, n2, field.grid.origin,
               float(field.grid.spacing), v, g, grain=GRAIN_PARTICLES)
    norm = np.linalg.norm(g, axis=1, keepdims=True)
    ok = norm[:, 0] > 0
    out = np.zeros_like(g)
    out[ok] = -g[ok] / norm[ok]
    if faces is not None and not ok.all():
        out[~ok] = mesh_vertex_normals(v, faces)[~ok]
    return out.astype(np.float32)


def result_normals(result, k: int, vertices, *, faces=None) -> np.ndarray:
    """:func:`field_normals` of phase ``k`` of an extraction, on one grid or in groups.

    Parameters
    ----------
    result : SurfaceResult
        With ``parts`` (groups extracted apart), each vertex takes the gradient of the part
        whose grid holds it (the parts' grids are disjoint boxes).
    k : int
        The phase.
    vertices : array_like, shape (m, 3) [m]
    faces : array_like of int, shape (f, 3), optional
        As for :func:`field_normals`: the mesh's normal where the gradient vanishes.

    Returns
    -------
    ndarray, shape (m, 3), float32; outward unit vectors.
    """
    if not result.parts:
        return field_normals(result.fields[k], vertices, faces=faces)
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    out = np.zeros(v.shape, dtype=np.float32)
    for part in result.parts:
        held = np.all((v >= part.grid.origin) & (v <= part.grid.upper), axis=1)
        if held.any():
            out[held] = field_normals(part.fields[k], v[held])
    if faces is not None:
        flat = ~out.any(axis=1)
        if flat.any():
            out[flat] = mesh_vertex_normals(v, faces)[flat]
    return out


@nb.njit(cache=True, nogil=True)
def _interpolate(beg, end, pts, xs, ws, vals, cell_start, origin, inv_cell, dims, h, out, weight):
    h2 = h * h
    k = vals.shape[1]
    for v in range(beg, end):  # of pts.shape[0], in chunks (for_chunks)
        cx = cell_coord(pts[v, 0], origin[0], inv_cell, dims[0])
        cy = cell_coord(pts[v, 1], origin[1], inv_cell, dims[1])
        cz = cell_coord(pts[v, 2], origin[2], inv_cell, dims[2])
        den = 0.0
        for c in range(k):
            out[v, c] = 0.0
        for dz in range(-1, 2):
            for dy in range(-1, 2):
                s, e = row_range(cell_start, dims, cx, cy + dy, cz + dz)
                for j in range(s, e):
                    d0 = pts[v, 0] - xs[j, 0]
                    d1 = pts[v, 1] - xs[j, 1]
                    d2 = pts[v, 2] - xs[j, 2]
                    r2 = d0 * d0 + d1 * d1 + d2 * d2
                    if r2 < h2:
                        w = ws[j] * cubic_w(math.sqrt(r2), h)
                        den += w
                        for c in range(k):
                            out[v, c] += w * vals[j, c]
        weight[v] = den
        if den > 0.0:
            for c in range(k):
                out[v, c] /= den


def _interpolate_radius(pts, x, vol, vals, h):
    # Points far outside the particles' box clamp to border cells and find no neighbour: fine.
    (xlo, xhi), (plo, phi) = bounding_box(x), bounding_box(pts)
    cg = CellGrid.covering(np.minimum(xlo, plo), np.maximum(xhi, phi), h)
    order, cell_start = counting_sort(assign_cells(x, cg), cg)
    out = np.empty((pts.shape[0], vals.shape[1]))
    weight = np.empty(pts.shape[0])
    for_chunks(_interpolate, len(pts), pts, x[order], vol[order], vals[order], cell_start, cg.origin,
               1.0 / cg.cell_size, cg.dims, float(h), out, weight, grain=GRAIN_PARTICLES)
    return out, weight


def interpolate_attribute(points, positions, values, *, support_radius: float, volumes=None) -> np.ndarray:
    """Shepard-normalised SPH interpolation of particle values at points.

    ``A(x) = sum_j V_j A_j W(|x - x_j|, h) / sum_j V_j W(|x - x_j|, h)`` with the cubic
    spline :func:`mpfluids.kernels.cubic_w`. A point with no particle within h takes the
    interpolation with support 2h (points on a surface of stretched anisotropic kernels
    can lie slightly beyond h); one with none within 2h gets 0.

    Parameters
    ----------
    points : array_like, shape (m, 3)
        Where to interpolate (mesh vertices) [m].
    positions : array_like, shape (n, 3)
        Particle positions [m], n >= 1.
    values : array_like, shape (n,) or (n, k)
        Particle values (velocity [m/s], density [kg/m^3], ...).
    support_radius : float
        Kernel support radius h [m], positive.
    volumes : array_like, shape (n,), optional
        Particle volumes V_j [m^3]; default ``1 / sum_k W(x_j - x_k)`` of ``positions``
        (:func:`~mpfluids.surface.colour_field.particle_volumes`).

    Returns
    -------
    ndarray, shape (m,) or (m, k) like ``values``, float64.
    """
    pts = np.ascontiguousarray(points, dtype=np.float64)
    x = np.ascontiguousarray(positions, dtype=np.float64)
    a = np.asarray(values, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (m, 3), got {pts.shape}")
    if x.ndim != 2 or x.shape[1] != 3 or x.shape[0] == 0:
        raise ValueError(f"positions must have shape (n, 3) with n >= 1, got {x.shape}")
    if a.shape[:1] != (x.shape[0],) or a.ndim not in (1, 2):
        raise ValueError(f"values must have shape ({x.shape[0]},) or ({x.shape[0]}, k), got {a.shape}")
    if not support_radius > 0:
        raise ValueError(f"support_radius must be positive [m], got {support_radius!r}")
    vol = particle_volumes(x, support_radius) if volumes is None else np.asarray(volumes, dtype=np.float64)
    if vol.shape != (x.shape[0],) or not np.all(vol > 0):
        raise ValueError(f"volumes must be positive with shape ({x.shape[0]},), got {vol.shape}")
    vals = np.ascontiguousarray(a.reshape(x.shape[0], -1))
    if pts.shape[0] == 0:
        return np.zeros((0,) + a.shape[1:])
    out, weight = _interpolate_radius(pts, x, np.ascontiguousarray(vol), vals, support_radius)
    lost = weight <= 0
    if lost.any():
        wide, _ = _interpolate_radius(np.ascontiguousarray(pts[lost]), x, np.ascontiguousarray(vol), vals,
                                      2.0 * support_radius)
        out[lost] = wide
    return out if a.ndim == 2 else out[:, 0]
