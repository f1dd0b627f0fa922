"""Smoothness of a reconstructed surface: against the truth where it is known, at the particle scale where not.

- **Normal error** (known geometry): RMS angle [deg] between the area-weighted vertex
  normals of a mesh and the true surface normal at the vertices, weighted by the vertex
  areas (a third of the adjacent triangles' areas); :func:`truth_errors`.
- **Distance error** (known geometry): RMS signed distance of the vertices from the true
  surface [m], same weights; :func:`truth_errors`.
- **Normal noise** (scenes): RMS angle [deg] between each vertex normal and the
  area-weighted mean vertex normal of its own sheet of surface within one ``radius`` (the
  support radius h) of the vertex (the vertices the mesh's edges reach without leaving
  that ball), weighted by the vertex areas (:func:`normal_noise`). A plane and a sphere of
  radius R >> h give 0 (resp. about h / (2 R) rad), and so does a sheet or a layer thinner
  than 2h (a mean over the whole ball would take its other side in and give it 90 deg);
  bumps at the particle scale (a few d, below h) make neighbouring normals disagree with
  their mean. Unlike the angle between the normals at the two ends of an edge, it does not
  depend on the mesh resolution: a finer mesh of the same surface has the same mean normal
  over a ball of radius h. Given the container, only the vertices more than
  ``WALL_BAND`` h inside its walls count (:func:`phase_normal_noises`): the sheet against a
  wall and its edge where it meets the free surface or an interface (90 degrees in a box at
  rest) are the container's shape, not the surface's roughness.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ..neighbours import REACH, CellGrid, assign_cells, counting_sort
from ..parallel import for_chunks
from ..surface import Mesh
from ..surface.attributes import mesh_vertex_normals

__all__ = ["vertex_normals", "truth_errors", "normal_noise", "normal_noises", "phase_normal_noises", "combined_rms",
           "piece_volumes", "droplet_shapes",
           "BULK_PIECE_VOLUME", "WALL_BAND"]

#: Smallest piece counted by the bulk normal noise [d^3]: a droplet kept at its particles'
#: volume is smaller, so rounder-and-noisier by this metric, than an inflated one.
BULK_PIECE_VOLUME = 50.0
#: Vertices within this many support radii h of a container wall are left out of the normal
#: noise when the container is given. A resting pool's edge along the walls is a 90-degree
#: crease; within h of it every vertex's local mean mixes the two faces, so the metric would
#: rank the methods by how sharply they follow the particles into that corner (the default
#: profile's dam break at rest, partition: 1.6 deg away from the walls against 39.5 within
#: 1.5 h of them; symmetric 4.7 and 23.0).
WALL_BAND = 1.5


def vertex_normals(mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    """Area-weighted unit vertex normals (m, 3) and vertex areas (m,) [m^2] of an outward mesh
    (:func:`mpfluids.surface.attributes.mesh_vertex_normals`)."""
    return mesh_vertex_normals(mesh.vertices, mesh.faces, with_areas=True)


def truth_errors(mesh: Mesh, truth, *, select=None) -> dict:
    """Normal and distance error of a mesh against a known surface.

    Parameters
    ----------
    mesh : mpfluids.surface.Mesh
        Vertices (m, 3) [m], faces (f, 3).
    truth : callable
        ``truth(points (k, 3) [m]) -> (signed_distance (k,) [m], unit_normal (k, 3))`` of
        the true surface at (the projection of) each point.
    select : callable or bool array, optional
        Vertices to count: a bool array (m,) or ``select(points (m, 3)) -> bool (m,)``
        (e.g. only those near the true surface, away from walls); default all with an area.

    Returns
    -------
    dict
        ``normal_rms_deg`` [deg], ``distance_rms`` [m], ``area`` [m^2] of the vertices
        counted; NaN without any.
    """
    vn, va = vertex_normals(mesh)
    v = np.asarray(mesh.vertices, dtype=np.float64)
    ok = va > 0
    if select is not None:
        sel = np.asarray(select(v) if callable(select) else select, dtype=bool)
        if sel.shape != ok.shape:
            raise ValueError(f"select must give one bool per vertex ({ok.shape[0]}), got shape {sel.shape}")
        ok &= sel
    if not np.any(ok):
        return dict(normal_rms_deg=float("nan"), distance_rms=float("nan"), area=0.0)
    dist, nrm = truth(v[ok])
    dist = np.asarray(dist, dtype=np.float64)
    nrm = np.asarray(nrm, dtype=np.float64)
    if dist.shape != (ok.sum(),) or nrm.shape != (ok.sum(), 3):
        raise ValueError(f"truth must return distances ({ok.sum()},) and normals ({ok.sum()}, 3), "
                         f"got {dist.shape} and {nrm.shape}")
    w = va[ok]
    ang = np.arccos(np.clip(np.einsum("ij,ij->i", vn[ok], nrm), -1.0, 1.0))
    return dict(normal_rms_deg=float(np.degrees(np.sqrt(np.average(ang ** 2, weights=w)))),
                distance_rms=float(np.sqrt(np.average(dist ** 2, weights=w))), area=float(w.sum()))


@nb.njit(cache=True, nogil=True)
def _sheet_mean_angles(beg, end, x, n, w, at, start, nbr, radius, n_chunks, out):
    """out[s] = angle between n[at[s]] and the w-weighted mean normal of the vertices within
    ``radius`` of it that the mesh's edges reach without leaving that ball."""
    r2 = radius * radius
    m = x.shape[0]
    for c in range(beg, end):  # of n_chunks, in chunks (for_chunks)
        mark = np.full(m, -1, dtype=np.int64)
        stack = np.empty(m, dtype=np.int64)
        for s in range(c, at.shape[0], n_chunks):
            i = at[s]
            mark[i] = s
            stack[0] = i
            top = 1
            m0 = 0.0
            m1 = 0.0
            m2 = 0.0
            while top > 0:
                top -= 1
                v = stack[top]
                m0 += w[v] * n[v, 0]
                m1 += w[v] * n[v, 1]
                m2 += w[v] * n[v, 2]
                for e in range(start[v], start[v + 1]):
                    u = nbr[e]
                    if mark[u] == s:
                        continue
                    dx = x[u, 0] - x[i, 0]
                    dy = x[u, 1] - x[i, 1]
                    dz = x[u, 2] - x[i, 2]
                    if dx * dx + dy * dy + dz * dz <= r2:
                        mark[u] = s
                        stack[top] = u
                        top += 1
            mn = np.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
            if mn > 0:
                cs = (n[i, 0] * m0 + n[i, 1] * m1 + n[i, 2] * m2) / mn
                out[s] = np.arccos(min(1.0, max(-1.0, cs)))
            else:
                out[s] = np.pi / 2


def _edge_lists(faces, m: int):
    """Every vertex's neighbours along the faces' edges (CSR: start (m + 1,), nbr)."""
    f = np.asarray(faces, dtype=np.int64)
    a = np.concatenate([f[:, 0], f[:, 1], f[:, 2], f[:, 1], f[:, 2], f[:, 0]])
    b = np.concatenate([f[:, 1], f[:, 2], f[:, 0], f[:, 0], f[:, 1], f[:, 2]])
    order = np.argsort(a, kind="stable")
    start = np.zeros(m + 1, dtype=np.int64)
    np.cumsum(np.bincount(a, minlength=m), out=start[1:])
    return start, np.ascontiguousarray(b[order])


def normal_noise(mesh: Mesh, *, radius: float, select=None, samples: int | None = None) -> tuple[float, float]:
    """RMS angle between the vertex normals and their local area-weighted mean over the same sheet.

    The local mean of vertex i is over the vertices within ``radius`` of it that the mesh's
    edges reach from i without leaving that ball: its own sheet of surface. (The other side
    of a sheet or layer thinner than 2 ``radius``, or a droplet beside it, lies in the ball
    too; counting those would measure how thin the fluid is, not how rough its surface.)

    Parameters
    ----------
    mesh : mpfluids.surface.Mesh
        Vertices (m, 3) [m], faces (f, 3).
    radius : float
        Averaging radius [m], positive: the support radius h for the particle scale.
    select : callable or bool array, optional
        Vertices whose angles are averaged (as in :func:`truth_errors`); the local means
        use every vertex. Default all.
    samples : int, optional
        Estimate the RMS from at most this many of the counted vertices, evenly spread
        (every k-th in cell order; the local means still use every vertex): the RMS of
        a large mesh to within about 1/sqrt(samples) of itself, at a fixed cost.
        Default (None): every counted vertex.

    Returns
    -------
    rms : float
        [deg], area-weighted over the vertices counted; NaN for a mesh without triangles.
    area : float
        The area of the vertices counted [m^2] (the weight of this mesh in :func:`combined_rms`).
    """
    return normal_noises(mesh, radius=radius, selects=[select], samples=samples)[0]


def normal_noises(mesh: Mesh, *, radius: float, selects, samples: int | None = None) -> list:
    """:func:`normal_noise` for several selections of one mesh, each vertex's angle computed once.

    Parameters
    ----------
    mesh, radius, samples
        As for :func:`normal_noise`.
    selects : sequence of (callable, bool array or None)
        One :func:`normal_noise` ``select`` per result (None: every vertex).

    Returns
    -------
    list of (rms [deg], area [m^2]), one per selection: each exactly what
    :func:`normal_noise` returns for it.
    """
    if not radius > 0:
        raise ValueError(f"radius must be positive [m], got {radius!r}")
    if mesh.n_triangles == 0:
        return [(float("nan"), 0.0) for _ in selects]
    if samples is not None and not (isinstance(samples, (int, np.integer)) and samples >= 1):
        raise ValueError(f"samples must be a positive integer or None, got {samples!r}")
    vn, va = vertex_normals(mesh)
    x = np.ascontiguousarray(mesh.vertices, dtype=np.float64)
    # Cell order only spreads the samples evenly over the mesh.
    grid = CellGrid.covering(x.min(axis=0), x.max(axis=0), float(radius) / REACH, margin_cells=REACH)
    order, _ = counting_sort(assign_cells(x, grid), grid)
    xs, ns, ws = x[order], np.ascontiguousarray(vn[order]), va[order]
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    counted = []
    for select in selects:
        ok = ws > 0
        if select is not None:
            sel = np.asarray(select(x) if callable(select) else select, dtype=bool)
            if sel.shape != (x.shape[0],):
                raise ValueError(f"select must give one bool per vertex ({x.shape[0]}), got shape {sel.shape}")
            ok &= sel[order]
        at = np.flatnonzero(ok)
        area = float(ws[at].sum())
        if samples is not None and at.size > samples:
            at = at[:: -(-at.size // int(samples))]
        counted.append((at, area))
    every = np.unique(np.concatenate([at for at, _ in counted])).astype(np.int64)
    ang = np.empty(every.size)
    if every.size:
        start, nbr = _edge_lists(rank[np.asarray(mesh.faces, dtype=np.int64)], x.shape[0])
        n_chunks = max(1, min(every.size, 4 * nb.get_num_threads()))
        for_chunks(_sheet_mean_angles, n_chunks, xs, ns, ws, every, start, nbr, float(radius), n_chunks, ang)
    out = []
    for at, area in counted:
        if at.size == 0:
            out.append((float("nan"), 0.0))
            continue
        a = ang[np.searchsorted(every, at)]
        out.append((float(np.degrees(np.sqrt(np.average(a ** 2, weights=ws[at])))), area))
    return out


def piece_volumes(mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    """The piece (connected component) of every vertex of a closed, outward mesh, int64 (m,),
    and the volume each piece encloses [m^3], float64 (n_pieces,)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    v = np.asarray(mesh.vertices, dtype=np.float64)
    f = np.asarray(mesh.faces, dtype=np.int64)
    m = v.shape[0]
    if f.shape[0] == 0:
        return np.arange(m, dtype=np.int64), np.zeros(m)
    g = coo_matrix((np.ones(2 * f.shape[0]), (np.r_[f[:, 0], f[:, 1]], np.r_[f[:, 1], f[:, 2]])), shape=(m, m))
    n, piece = connected_components(g, directed=False)
    c = v.mean(axis=0)
    a, b, d = v[f[:, 0]] - c, v[f[:, 1]] - c, v[f[:, 2]] - c
    tet = np.einsum("ij,ij->i", a, np.cross(b, d)) / 6.0
    return piece.astype(np.int64), np.bincount(piece[f[:, 0]], weights=tet, minlength=n)


def droplet_shapes(mesh: Mesh, *, particle_diameter: float) -> dict:
    """The droplets of a closed, outward mesh: pieces enclosing less than BULK_PIECE_VOLUME d^3.

    Parameters
    ----------
    mesh : Mesh
    particle_diameter : float
        d [m].

    Returns
    -------
    dict
        ``area`` (all faces) and ``droplet_area`` [m^2]; ``sphericity``: 36 pi V^2 / A^3 of
        every droplet (1 for a sphere, less for any other shape), float64 (n_droplets,).
    """
    f = np.asarray(mesh.faces, dtype=np.int64)
    if f.shape[0] == 0:
        return dict(area=0.0, droplet_area=0.0, sphericity=np.zeros(0))
    v = np.asarray(mesh.vertices, dtype=np.float64)
    piece, vol = piece_volumes(mesh)
    a = 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
    area = np.bincount(piece[f[:, 0]], weights=a, minlength=vol.shape[0])
    drop = (vol > 0) & (vol < BULK_PIECE_VOLUME * float(particle_diameter) ** 3) & (area > 0)
    return dict(area=float(a.sum()), droplet_area=float(area[drop].sum()),
                sphericity=36.0 * np.pi * vol[drop] ** 2 / area[drop] ** 3)


def phase_normal_noises(meshes, *, particle_diameter: float, support_radius: float, samples: int | None = None,
                        container=None):
    """Normal noise of every phase mesh, over the whole mesh and over its bulk (the pieces enclosing
    at least ``BULK_PIECE_VOLUME`` d^3): what the report tabulates.

    Parameters
    ----------
    meshes : sequence of mpfluids.surface.Mesh
        One closed mesh per phase [m].
    particle_diameter, support_radius : float
        d and h [m]; h is the radius of the local mean.
    samples : int, optional
        As for :func:`normal_noise`.
    container : object with ``contains(points, tol=)``, optional
        The scene's container (:mod:`mpfluids.containers`): only the vertices more than
        ``WALL_BAND`` h inside its walls are counted (the local means still use every vertex).
        Default: every vertex.

    Returns
    -------
    whole, bulk : list of (rms [deg], weight [m^2]), one per mesh (see :func:`combined_rms`).
    """
    d = float(particle_diameter)
    whole, bulk = [], []
    for m in meshes:
        piece, vol = piece_volumes(m)
        away = (np.ones(m.vertices.shape[0], dtype=bool) if container is None
                else container.contains(m.vertices, tol=-WALL_BAND * float(support_radius)))
        w, b = normal_noises(m, radius=support_radius, samples=samples,
                             selects=[away, away & (vol[piece] >= BULK_PIECE_VOLUME * d ** 3)])
        whole.append(w)
        bulk.append(b)
    return whole, bulk


def combined_rms(per_mesh) -> float:
    """RMS over several meshes of per-mesh RMS values, weighted by their weights (e.g. areas).

    Parameters
    ----------
    per_mesh : iterable of (rms, weight)
        E.g. :func:`normal_noise` of each phase mesh.

    Returns
    -------
    float
        Same unit as the rms values; NaN when no mesh has a positive weight.
    """
    ok = [(r, w) for r, w in per_mesh if w > 0 and np.isfinite(r)]
    if not ok:
        return float("nan")
    return float(np.sqrt(sum(r * r * w for r, w in ok) / sum(w for _, w in ok)))
