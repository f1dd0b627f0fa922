"""Volume-preserving, feature-preserving smoothing of a partition's union mesh.

All phases' interface triangles form one mesh with shared vertices; moving each vertex
once keeps every interface shared.

- **Features.** Each vertex carries the set of labels it touches (two on an interface or
  the free surface, three on a triple line, four at a quadruple point) and averages only
  over its neighbours whose label set contains its own: an interface vertex stays on its
  interface, a triple-line vertex moves along the line, a quadruple point stays.
- **Smoothing.** Plain (umbrella) Laplacian steps x <- x + w (mean of neighbours - x).
  Lattice terraces and the particle-scale bumps have wavelengths of 2 to 4 d, 8 to 16
  cells at the default cell size; Taubin's lambda/mu filter leaves those untouched, the
  Laplacian removes them in a few tens of steps, and shrinks the surface, which step 3
  undoes.
- **Volume.** Every region (a phase, or each connected piece of a phase's mesh:
  :func:`phase_pieces`) gets its target volume: each interface between regions a and b,
  air included, moves along its normal by delta_ab = p_a - p_b (p_air = 0), the p_k
  solving the regions' volume equations (a sparse graph Laplacian grounded at the air, one
  equation per region), repeated until the volumes agree to 1e-4 (the linearisation; a
  tiny mesh that the Laplacian collapsed needs several rounds). Moving an interface gives
  one region what it takes from the other; per piece, no volume moves between a droplet
  and the pool it is not part of.
- **Validity.** With ``constraints`` (:class:`~mpfluids.surface.methods.partition.multilabel.GridConstraints`,
  what ``partition`` passes) every Laplacian step and every volume round ends with each
  vertex put back on its grid edge, between the two samples it separates: the mesh keeps
  separating the contoured labels, so no step folds a sheet or a droplet through itself.
  Without them, a sheet thinner than the volume step's inward move turned inside out
  (thousands of self-intersecting faces on a splashing frame).

Every step reads the old positions and writes new ones, in parallel over vertices, the
sums over triangles run in a fixed order: deterministic.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ....parallel import GRAIN_ELEMENTS, for_chunks
from .morphology import _root  # the one union-find root search (path halving)
from .multilabel import ranks_apply, sorted_ranks

__all__ = ["label_masks", "smooth_partition", "mesh_topology", "region_volumes", "phase_pieces",
           "junction_vertices"]


@nb.njit(cache=True, nogil=True)
def _masks(faces, pairs, out):
    for t in range(faces.shape[0]):
        m = (np.int64(1) << pairs[t, 0]) | (np.int64(1) << pairs[t, 1])
        for r in range(3):
            out[faces[t, r]] |= m


def label_masks(faces, pairs, n_vertices: int) -> np.ndarray:
    """Bit mask of the labels every vertex touches (bit l for label l), int64, shape (n_vertices,).

    Parameters
    ----------
    faces : ndarray int64, shape (T, 3)
    pairs : ndarray int64, shape (T, 2)
        The two labels each triangle separates (< 63).
    n_vertices : int
    """
    if pairs.size and pairs.max() >= 63:
        raise ValueError(f"at most 62 phases plus air, got label {int(pairs.max())}")
    out = np.zeros(int(n_vertices), dtype=np.int64)
    _masks(np.ascontiguousarray(faces, dtype=np.int64), np.ascontiguousarray(pairs, dtype=np.int64), out)
    return out


@nb.njit(cache=True, inline="always")
def _ring_mean(x, start, nbr, v):
    """Mean position of vertex v's ring of neighbours (v itself when it has none)."""
    a = start[v]
    b = start[v + 1]
    if b == a:
        return x[v, 0], x[v, 1], x[v, 2]
    mx = 0.0
    my = 0.0
    mz = 0.0
    for q in range(a, b):
        u = nbr[q]
        mx += x[u, 0]
        my += x[u, 1]
        mz += x[u, 2]
    inv = 1.0 / (b - a)
    return mx * inv, my * inv, mz * inv


@nb.njit(cache=True, nogil=True)
def _laplace(beg, end, x, start, nbr, w, out):
    for v in range(beg, end):  # of x.shape[0], in chunks (for_chunks)
        mx, my, mz = _ring_mean(x, start, nbr, v)
        out[v, 0] = x[v, 0] + w * (mx - x[v, 0])
        out[v, 1] = x[v, 1] + w * (my - x[v, 1])
        out[v, 2] = x[v, 2] + w * (mz - x[v, 2])


@nb.njit(cache=True, nogil=True)
def _subset_steps(x, start, nbr, w, subset, steps, buf):
    """``steps`` umbrella steps of the vertices ``subset`` alone (the others held), x moved in
    place; each step reads the old positions (buf: shape (subset.shape[0], 3)). Serial: the
    junctions are a small share of the vertices, and one call spares a thread dispatch per step."""
    for _ in range(steps):
        for i in range(subset.shape[0]):
            v = subset[i]
            mx, my, mz = _ring_mean(x, start, nbr, v)
            buf[i, 0] = x[v, 0] + w * (mx - x[v, 0])
            buf[i, 1] = x[v, 1] + w * (my - x[v, 1])
            buf[i, 2] = x[v, 2] + w * (mz - x[v, 2])
        for i in range(subset.shape[0]):
            v = subset[i]
            x[v, 0] = buf[i, 0]
            x[v, 1] = buf[i, 1]
            x[v, 2] = buf[i, 2]


def junction_vertices(faces, pairs, n_vertices: int) -> np.ndarray:
    """The vertices touching three labels or more (triple lines, quadruple points), int64 ascending."""
    return _junctions(label_masks(faces, pairs, n_vertices), pairs)


def _junctions(masks, pairs):
    count = np.zeros(masks.shape[0], dtype=np.int64)
    for b in range(int(pairs.max()) + 1 if pairs.size else 0):
        count += (masks >> b) & 1
    return np.flatnonzero(count >= 3)


@nb.njit(cache=True, nogil=True)
def _normal_laplace(beg, end, x, start, nbr, w, vn, out):
    """The umbrella step's component along each vertex's normal (vn, any length): the part that
    smooths; the tangential part only slides a constrained vertex along its edge."""
    for v in range(beg, end):  # of x.shape[0], in chunks (for_chunks)
        mx, my, mz = _ring_mean(x, start, nbr, v)
        nn = vn[v, 0] * vn[v, 0] + vn[v, 1] * vn[v, 1] + vn[v, 2] * vn[v, 2]
        s = 0.0
        if nn > 0.0:
            s = w * ((mx - x[v, 0]) * vn[v, 0] + (my - x[v, 1]) * vn[v, 1] + (mz - x[v, 2]) * vn[v, 2]) / nn
        out[v, 0] = x[v, 0] + s * vn[v, 0]
        out[v, 1] = x[v, 1] + s * vn[v, 1]
        out[v, 2] = x[v, 2] + s * vn[v, 2]


@nb.njit(cache=True, nogil=True)
def _incidence(faces, n, start, tris):
    """Triangles around every vertex (CSR: tris[start[v]:start[v + 1]], in triangle order)."""
    cnt = np.zeros(n + 1, dtype=np.int64)
    for t in range(faces.shape[0]):
        for r in range(3):
            cnt[faces[t, r] + 1] += 1
    for v in range(n):
        start[v + 1] = start[v] + cnt[v + 1]
    fillp = start[:-1].copy()
    for t in range(faces.shape[0]):
        for r in range(3):
            v = faces[t, r]
            tris[fillp[v]] = t
            fillp[v] += 1


@nb.njit(cache=True, nogil=True)
def _ring(beg, end, faces, masks, vstart, tris, buf, ncount):
    """The distinct neighbours u of every vertex v with masks[u] containing masks[v], in the
    order first met along v's triangles: buf[2 vstart[v]:][:ncount[v]] (room for two per
    triangle; one pass, :func:`_compact` packs them)."""
    for v in range(beg, end):  # of vstart.shape[0] - 1, in chunks (for_chunks)
        a = 2 * vstart[v]
        k = 0
        mv = masks[v]
        for q in range(vstart[v], vstart[v + 1]):
            t = tris[q]
            for r in range(3):
                u = faces[t, r]
                if u == v or (masks[u] & mv) != mv:
                    continue
                dup = False
                for z in range(a, a + k):
                    if buf[z] == u:
                        dup = True
                        break
                if not dup:
                    buf[a + k] = u
                    k += 1
        ncount[v] = k


@nb.njit(cache=True, nogil=True)
def _compact(beg, end, buf, vstart, nstart, nbr):
    for v in range(beg, end):  # of vstart.shape[0] - 1, in chunks (for_chunks)
        a = 2 * vstart[v]
        for z in range(nstart[v + 1] - nstart[v]):
            nbr[nstart[v] + z] = buf[a + z]


@nb.njit(cache=True, nogil=True)
def _tri_measures(beg, end, x, faces, ref, vol, area2, nrm):
    """Per triangle: signed volume of the tetrahedron (ref, corners), twice its area, and its
    unnormalised normal (cross product, length = twice the area)."""
    for t in range(beg, end):  # of faces.shape[0], in chunks (for_chunks)
        i, j, k = faces[t, 0], faces[t, 1], faces[t, 2]
        ax, ay, az = x[i, 0] - ref[0], x[i, 1] - ref[1], x[i, 2] - ref[2]
        bx, by, bz = x[j, 0] - ref[0], x[j, 1] - ref[1], x[j, 2] - ref[2]
        cx, cy, cz = x[k, 0] - ref[0], x[k, 1] - ref[1], x[k, 2] - ref[2]
        vol[t] = (ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx)) / 6.0
        ux, uy, uz = bx - ax, by - ay, bz - az
        wx, wy, wz = cx - ax, cy - ay, cz - az
        nx = uy * wz - uz * wy
        ny = uz * wx - ux * wz
        nz = ux * wy - uy * wx
        nrm[t, 0] = nx
        nrm[t, 1] = ny
        nrm[t, 2] = nz
        area2[t] = np.sqrt(nx * nx + ny * ny + nz * nz)


@nb.njit(cache=True, nogil=True)
def _offsets(beg, end, vstart, tris, nrm, area2, dl, divide, out):
    """out[v] = sum over v's triangles of dl_t * (2 area) * unit normal, divided by the sum of
    their 2 areas where ``divide`` (0 where that is 0).

    Each vertex sums its own triangles (``_incidence``: in triangle order, as a serial scatter
    over the triangles adds them), in parallel over vertices: deterministic sums."""
    for v in range(beg, end):  # of vstart.shape[0] - 1, in chunks (for_chunks)
        ax = 0.0
        ay = 0.0
        az = 0.0
        w = 0.0
        for q in range(vstart[v], vstart[v + 1]):
            t = tris[q]
            ax += dl[t] * nrm[t, 0]
            ay += dl[t] * nrm[t, 1]
            az += dl[t] * nrm[t, 2]
            w += area2[t]
        if divide:
            # (w is 0 only at a vertex whose triangles are all degenerate: it stays.)
            if w > 0.0:
                ax /= w
                ay /= w
                az /= w
            else:
                ax = 0.0
                ay = 0.0
                az = 0.0
        out[v, 0] = ax
        out[v, 1] = ay
        out[v, 2] = az


@nb.njit(cache=True)
def _row_mean(x):
    """x.mean(axis=0) of a C-contiguous (m, 3) array, summed as numpy sums it (row after row)."""
    s0 = x[0, 0]
    s1 = x[0, 1]
    s2 = x[0, 2]
    for i in range(1, x.shape[0]):
        s0 += x[i, 0]
        s1 += x[i, 1]
        s2 += x[i, 2]
    n = x.shape[0]
    return np.array([s0 / n, s1 / n, s2 / n])


def _measures(x, faces, out=None):
    """Per triangle (vol, area2, nrm) of :func:`_tri_measures`, written into ``out`` when given
    (arrays of a previous call: reusing them spares the page faults of fresh ones every round);
    the volumes from the mean of all of x, whichever triangles ``faces`` holds."""
    T = faces.shape[0]
    vol, area2, nrm = (np.empty(T), np.empty(T), np.empty((T, 3))) if out is None else out
    if T:
        ref = _row_mean(x) if x.flags.c_contiguous and x.dtype == np.float64 else x.mean(axis=0)
        for_chunks(_tri_measures, T, x, faces, ref, vol, area2, nrm, grain=GRAIN_ELEMENTS)
    return vol, area2, nrm


def _incidences(faces, n):
    """The CSR of the triangles around every vertex (:func:`_incidence`)."""
    vstart = np.zeros(n + 1, dtype=np.int64)
    # (int32 where the triangle ids fit: the ring and offset passes read half the memory.)
    tris = np.empty(3 * faces.shape[0], dtype=np.int32 if faces.shape[0] < 2**31 else np.int64)
    _incidence(faces, n, vstart, tris)
    return vstart, tris


def _orientation(pairs):
    """+1 for a triangle whose normal points from its lower label to its higher, else -1."""
    return np.where(pairs[:, 0] < pairs[:, 1], 1.0, -1.0)


def _oriented_normals(x, faces, sign, incidence, measures=None, vn=None):
    _, area2, nrm = _measures(x, faces, measures)
    vn = np.empty((x.shape[0], 3)) if vn is None else vn
    for_chunks(_offsets, x.shape[0], *incidence, nrm, area2, sign, False, vn, grain=GRAIN_ELEMENTS)
    return vn


def oriented_vertex_normals(vertices, faces, pairs) -> np.ndarray:
    """Area-weighted vertex normals of a union mesh, each triangle oriented from its lower label
    to its higher (every triangle at an edge point separates the same two labels, so their
    normals add up) [m^2, not normalised]; float64, shape (m, 3)."""
    x = np.ascontiguousarray(vertices, dtype=np.float64)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    return _oriented_normals(x, faces, _orientation(pairs), _incidences(faces, x.shape[0]))


def region_volumes(vertices, faces, regions, n_regions: int, *, only=None) -> np.ndarray:
    """Enclosed volume of every region [m^3] of a union mesh whose triangles separate two regions.

    Parameters
    ----------
    vertices : ndarray float64, shape (m, 3) [m]
    faces : ndarray int64, shape (T, 3)
    regions : ndarray int64, shape (T, 2)
        The regions each triangle separates, its normal pointing out of regions[:, 0]; a value
        ``>= n_regions`` is the outside (air), which has no volume.
    n_regions : int
    only : ndarray bool, shape (n_regions,), optional
        The regions wanted: only their triangles are measured (the same bits for them), the
        others' volumes are 0.

    Returns
    -------
    ndarray float64, shape (n_regions,)
    """
    x = np.ascontiguousarray(vertices, dtype=np.float64)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    regions = np.ascontiguousarray(regions, dtype=np.int64)
    if only is None:
        vol_t, _, _ = _measures(x, faces)
        return _region_sums(vol_t, regions, n_regions)
    wanted = np.append(np.asarray(only, dtype=bool), False)  # (the air: no volume)
    if wanted.shape[0] != n_regions + 1:
        raise ValueError(f"only must have one flag per region, shape ({n_regions},), got {np.shape(only)}")
    if faces.shape[0] == 0:
        return np.zeros(n_regions)
    # (The reference point stays the mean of all vertices and the sums keep triangle order, so
    # each wanted region's volume has the bits of the whole call's.)
    ref = _row_mean(x)
    vol = _wanted_sums(x, faces, regions, n_regions, wanted, ref)
    return np.where(wanted[:n_regions], vol, 0.0)


@nb.njit(cache=True)
def _wanted_sums(x, faces, regions, n_regions, wanted, ref):
    """:func:`_region_sums` of the :func:`_tri_measures` volumes of the triangles with a
    ``wanted`` region on a side (wanted[n_regions], the air, False), in one pass: no masks,
    gathers or measures of the whole mesh (a few slivers are wanted, every round)."""
    s0 = np.zeros(n_regions + 1)
    s1 = np.zeros(n_regions + 1)
    for t in range(faces.shape[0]):
        r0 = min(regions[t, 0], n_regions)
        r1 = min(regions[t, 1], n_regions)
        if not (wanted[r0] or wanted[r1]):
            continue
        i, j, k = faces[t, 0], faces[t, 1], faces[t, 2]
        # (_tri_measures' expression, term for term: the same bits.)
        ax, ay, az = x[i, 0] - ref[0], x[i, 1] - ref[1], x[i, 2] - ref[2]
        bx, by, bz = x[j, 0] - ref[0], x[j, 1] - ref[1], x[j, 2] - ref[2]
        cx, cy, cz = x[k, 0] - ref[0], x[k, 1] - ref[1], x[k, 2] - ref[2]
        vol = (ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx)) / 6.0
        s0[r0] += vol
        s1[r1] += vol
    return s0[:n_regions] - s1[:n_regions]


@nb.njit(cache=True)
def _side_sums(w, regions, n_regions):
    """np.bincount(regions[:, c], weights=w, minlength=n_regions + 1)[:n_regions] for c = 0, 1
    (one pass, each sum in triangle order as bincount adds; every region >= n_regions, the air,
    in one bin dropped)."""
    s0 = np.zeros(n_regions + 1)
    s1 = np.zeros(n_regions + 1)
    for t in range(w.shape[0]):
        s0[min(regions[t, 0], n_regions)] += w[t]
        s1[min(regions[t, 1], n_regions)] += w[t]
    return s0[:n_regions], s1[:n_regions]


def _region_sums(vol_t, regions, n_regions):
    s0, s1 = _side_sums(vol_t, np.ascontiguousarray(regions, dtype=np.int64), n_regions)
    return s0 - s1


def _neighbours(n, faces, masks, incidence=None):
    vstart, tris = _incidences(faces, n) if incidence is None else incidence
    ncount = np.zeros(n, dtype=np.int64)
    nstart = np.zeros(n + 1, dtype=np.int64)
    # (int32 where the ids fit: half the fresh memory to fault in)
    buf = np.empty(2 * tris.shape[0], dtype=np.int32 if n < 2**31 else np.int64)
    for_chunks(_ring, n, faces, masks, vstart, tris, buf, ncount, grain=GRAIN_ELEMENTS)
    np.cumsum(ncount, out=nstart[1:])
    # (The ids as buf holds them: the Laplacian steps read less memory than with int64.)
    nbr = np.empty(int(nstart[-1]), dtype=buf.dtype)
    for_chunks(_compact, n, buf, vstart, nstart, nbr, grain=GRAIN_ELEMENTS)
    return nstart, nbr


#: Regions bordering another region (not only the air) solved together as one dense system
#: up to this many (a millisecond to a tenth of a second); more go to scipy's sparse solver.
DENSE_SOLVE_MAX = 1000


def _region_pairs(ra, rb, n_regions: int):
    """The pairs of regions (not the air) that triangles separate: (pair of every triangle, -1
    where one side is the air; first and second region of each pair); one sort per restoration."""
    both = (ra < n_regions) & (rb < n_regions)
    key = ra[both] * (n_regions + 1) + rb[both]
    if (n_regions + 1) ** 2 <= max(1 << 16, 4 * key.size):
        # Few regions: np.unique's sorted keys and inverse from a count over all keys (no sort).
        pairs = np.flatnonzero(np.bincount(key, minlength=(n_regions + 1) ** 2))
        rank = np.zeros((n_regions + 1) ** 2, dtype=np.int64)
        rank[pairs] = np.arange(pairs.size)
        pair_of = rank[key]
    elif ranks_apply(key):
        # (np.unique's sorted keys and inverse from a bit map of the keys: no sort.)
        first, pair_of = sorted_ranks(key)
        pairs = key[first]
    else:
        pairs, pair_of = np.unique(key, return_inverse=True)
    tri_pair = np.full(ra.shape[0], -1, dtype=np.int64)
    tri_pair[both] = pair_of
    return tri_pair, pairs // (n_regions + 1), pairs % (n_regions + 1)


@nb.njit(cache=True)
def _area_sums(a, scale, regions, tri_pair, n_regions, n_pairs):
    """With a_t = scale * a[t]: np.bincount of a_t over each side's region (as :func:`_side_sums`)
    and over the triangles' pairs of regions (tri_pair >= 0), all in one pass in triangle order
    (the order bincount adds in)."""
    s0 = np.zeros(n_regions + 1)
    s1 = np.zeros(n_regions + 1)
    w = np.zeros(n_pairs)
    for t in range(a.shape[0]):
        at = scale * a[t]
        s0[min(regions[t, 0], n_regions)] += at
        s1[min(regions[t, 1], n_regions)] += at
        if tri_pair[t] >= 0:
            w[tri_pair[t]] += at
    return s0[:n_regions], s1[:n_regions], w


def _volume_pressures(a, ra, rb, n_regions: int, rhs, pairs=None, regions=None, scale=1.0):
    """p solving sum over neighbours l of a_kl (p_k - p_l) = rhs_k, with p_air = 0.

    A graph Laplacian grounded at the air. Most regions (droplets) border only the air:
    their rows are p_k = rhs_k / diag_k. The regions bordering each other (layered pools,
    a drop inside a pool) form one small dense system, solved directly; scipy's sparse
    solver (whose import alone costs 0.3-0.5 s) only beyond ``DENSE_SOLVE_MAX`` of them.
    ``pairs`` is :func:`_region_pairs` of ``ra, rb`` (computed when not given; the volume
    rounds compute it once): the areas are summed per pair of regions (in triangle order)
    before the system is built. ``regions``: ``ra, rb`` as the columns of one array; the
    areas are ``scale * a``.
    """
    tri_pair, i, j = _region_pairs(ra, rb, n_regions) if pairs is None else pairs
    regions = np.stack([ra, rb], axis=1) if regions is None else regions
    s0, s1, w = _area_sums(np.ascontiguousarray(a, dtype=np.float64), float(scale),
                           np.ascontiguousarray(regions, dtype=np.int64), tri_pair, n_regions, i.size)
    diag = s0 + s1
    # (A tiny diagonal term keeps a region of zero area, or a group without air, solvable.)
    diag = diag + 1e-12 * max(float(diag.max()), 1e-300)
    p = rhs / diag
    if i.size == 0:
        return p
    nodes, local = np.unique(np.concatenate([i, j]), return_inverse=True)
    m = nodes.size
    if m > DENSE_SOLVE_MAX:
        from scipy import sparse
        from scipy.sparse.linalg import spsolve

        off = sparse.coo_matrix((-w, (i, j)), shape=(n_regions, n_regions))
        return np.atleast_1d(spsolve((off + off.T + sparse.diags(diag)).tocsc(), rhs))
    li, lj = local[:i.size], local[i.size:]
    off = np.bincount(li * m + lj, weights=w, minlength=m * m).reshape(m, m)
    M = -(off + off.T)
    M[np.arange(m), np.arange(m)] += diag[nodes]
    p[nodes] = np.linalg.solve(M, rhs[nodes])
    return p


@nb.njit(cache=True, nogil=True)
def _interface_steps(beg, end, p, regions, n_regions, max_step, dl):
    """dl_t = p of the region on side 0 - p on side 1 (the air's p last), capped at +-max_step."""
    for t in range(beg, end):  # of regions.shape[0], in chunks (for_chunks)
        d = p[min(regions[t, 0], n_regions)] - p[min(regions[t, 1], n_regions)]
        # (np.clip: NaN stays NaN.)
        if d < -max_step:
            d = -max_step
        elif d > max_step:
            d = max_step
        dl[t] = d


@nb.njit(cache=True)
def _patch_triangles(faces, regions, n_regions, active, vstart, tris, n_vertices):
    """The patch of a union mesh that volume rounds on the ``active`` regions move: its moving
    vertices (those of the triangles with an active region on a side) and every triangle
    around them, both as masks; the patch's boundary vertices stay (no active triangle holds them)."""
    moving = np.zeros(n_vertices, dtype=np.bool_)
    for t in range(faces.shape[0]):
        if active[min(regions[t, 0], n_regions)] or active[min(regions[t, 1], n_regions)]:
            for r in range(3):
                moving[faces[t, r]] = True
    ring = np.zeros(faces.shape[0], dtype=np.bool_)
    for v in range(n_vertices):
        if moving[v]:
            for q in range(vstart[v], vstart[v + 1]):
                ring[tris[q]] = True
    return moving, ring


@nb.njit(cache=True)
def _patch_mesh(faces, regions, moving, ring):
    """The ``ring`` triangles as a mesh of their own: its vertices (ascending ids of the whole
    mesh), its faces and regions (in triangle order), and which of its vertices move."""
    n = moving.shape[0]
    used = np.zeros(n, dtype=np.bool_)
    n_tri = 0
    for t in range(faces.shape[0]):
        if ring[t]:
            n_tri += 1
            for r in range(3):
                used[faces[t, r]] = True
    local = np.empty(n, dtype=np.int64)
    n_used = 0
    n_moving = 0
    for v in range(n):
        local[v] = n_used
        if used[v]:
            n_used += 1
            if moving[v]:
                n_moving += 1
    vertices = np.empty(n_used, dtype=np.int64)
    moving_local = np.empty(n_moving, dtype=np.int64)
    m = 0
    for v in range(n):
        if used[v]:
            if moving[v]:
                moving_local[m] = local[v]
                m += 1
            vertices[local[v]] = v
    pf = np.empty((n_tri, 3), dtype=np.int64)
    pr = np.empty((n_tri, 2), dtype=np.int64)
    q = 0
    for t in range(faces.shape[0]):
        if ring[t]:
            for r in range(3):
                pf[q, r] = local[faces[t, r]]
            pr[q, 0] = regions[t, 0]
            pr[q, 1] = regions[t, 1]
            q += 1
    return vertices, pf, pr, moving_local


class _Patch:
    """The triangles around the vertices of the active regions, as a mesh of their own, and the
    regions' volumes as they change: the enclosed volume at the patch's making plus the change of
    the patch's signed volumes (its boundary does not move, so that change does not depend on the
    reference point, which stays fixed)."""

    def __init__(self, x, faces, regions, n_regions, active, incidence, vol, masks):
        moving, ring = masks  # (:func:`_patch_masks`)
        # (The patch's triangles in triangle order: every vertex sums its triangles as the full mesh does.)
        self.vertices, self.faces, self.regions, self.moving = _patch_mesh(faces, regions, moving, ring)
        self.incidence = _incidences(self.faces, self.vertices.shape[0])
        self.active = active.copy()
        self.n_regions = n_regions
        n_tri = self.faces.shape[0]
        self.measures = (np.empty(n_tri), np.empty(n_tri), np.empty((n_tri, 3)))
        self.dl = np.empty(n_tri)
        self.pairs = _region_pairs(self.regions[:, 0], self.regions[:, 1], n_regions)
        xl = x[self.vertices]
        self.ref = _row_mean(xl)  # (xl.mean(axis=0), bit for bit: a gather is C-contiguous)
        self.vol0 = vol.copy()
        self.sub0 = self._sums(xl)
        self.x = xl

    def _sums(self, xl):
        vol_t, area2, nrm = self.measures
        for_chunks(_tri_measures, vol_t.shape[0], xl, self.faces, self.ref, vol_t, area2, nrm, grain=GRAIN_ELEMENTS)
        return _region_sums(vol_t, self.regions, self.n_regions)

    def volumes(self, x):
        """Every region's enclosed volume at positions ``x`` [m^3] (the patch's measures kept for :meth:`step`)."""
        self.x = x[self.vertices]
        return self.vol0 + (self._sums(self.x) - self.sub0)

    def step(self, x, active, rhs, max_step):
        """One volume round on the active regions (a subset of the patch's), ``x`` moved in place."""
        _, area2, nrm = self.measures
        p = _grounded_pressures(area2, self.regions, self.n_regions, active, rhs, self.pairs)
        for_chunks(_interface_steps, len(self.dl), p, self.regions, self.n_regions, float(max_step), self.dl,
                   grain=GRAIN_ELEMENTS)
        disp = np.empty_like(self.x)
        for_chunks(_offsets, len(disp), *self.incidence, nrm, area2, self.dl, True, disp, grain=GRAIN_ELEMENTS)
        x[self.vertices[self.moving]] += disp[self.moving]


def _patch_masks(faces, regions, n_regions, active, incidence, n_vertices):
    """The masks of :func:`_patch_triangles` (moving vertices, triangles of the patch) of the
    ``active`` regions (bool, shape (n_regions,))."""
    return _patch_triangles(faces, regions, n_regions, np.append(active, False), *incidence, n_vertices)


@nb.njit(cache=True, nogil=True)
def _ground(beg, end, regions, n_regions, act, tri_pair, pair_rank, g, g_pair):
    """g = regions with every region not ``act`` made air (n_regions), g_pair = each triangle's
    pair among the pairs left (``pair_rank`` of its pair, -1 where it has none)."""
    for t in range(beg, end):  # of regions.shape[0], in chunks (for_chunks)
        for c in range(2):
            r = regions[t, c]
            g[t, c] = r if act[min(r, n_regions)] else n_regions
        q = tri_pair[t]
        g_pair[t] = pair_rank[q] if q >= 0 else -1


def _grounded(regions, n_regions: int, active, pairs):
    """``regions`` with every inactive region made air, and its :func:`_region_pairs`, taken from
    ``pairs``, those of all regions (the pairs of two active regions, in the same ascending order)."""
    tri_pair, i, j = pairs
    kept = active[i] & active[j]
    pair_rank = np.where(kept, np.cumsum(kept) - 1, -1)
    g = np.empty_like(regions)
    g_pair = np.empty(regions.shape[0], dtype=np.int64)
    for_chunks(_ground, regions.shape[0], regions, n_regions, np.append(active, False), tri_pair, pair_rank, g, g_pair,
               grain=GRAIN_ELEMENTS)
    return g, (g_pair, i[kept], j[kept])


def _grounded_pressures(area2, regions, n_regions, active, rhs, pairs):
    """:func:`_volume_pressures` of the active regions (``None``: all), every other region held
    (p = 0, grounded as the air is), with the air's p appended. ``pairs``: :func:`_region_pairs`
    of all regions."""
    if active is None:
        p = _volume_pressures(area2, regions[:, 0], regions[:, 1], n_regions, rhs, pairs, regions, 0.5)
    else:
        g, g_pairs = _grounded(regions, n_regions, active, pairs)
        p = _volume_pressures(area2, g[:, 0], g[:, 1], n_regions, np.where(active, rhs, 0.0), g_pairs, g, 0.5)
    return np.append(p, 0.0)


#: With free vertices, volume rounds after the first move only the triangles around the regions still
#: off their volume (:class:`_Patch`) once those are at most this fraction of all triangles.
PATCH_FRACTION = 0.25


def _restore(x, faces, regions, n_regions, target, rounds, max_step, constraints, incidence=None, tol=1e-4,
             measures=None, volume_floor=0.0):
    """Move every interface along its normal until each region encloses its target volume to
    within ``tol`` of it or ``volume_floor`` [m^3], whichever is larger (as far as
    ``constraints`` let it). With free vertices the first round moves every region, each later
    one only the regions still off their volume, the others held (a sliver that takes several
    rounds does not move, or measure, the rest of the mesh). ``incidence``: :func:`_incidences` of the faces; ``measures``:
    arrays for :func:`_measures` to reuse."""
    regions = np.ascontiguousarray(regions, dtype=np.int64)
    ra, rb = regions[:, 0], regions[:, 1]
    pairs = _region_pairs(ra, rb, n_regions) if rounds else None
    # (Triangles with each region on side 0 and on side 1: the larger sum over the regions off
    # their volume is a lower bound on their patch's triangles.)
    side_counts = [np.bincount(np.minimum(regions[:, c], n_regions), minlength=n_regions + 1)[:n_regions]
                   for c in range(2)] if rounds else None
    if rounds and incidence is None:
        incidence = _incidences(faces, x.shape[0])
    dl = np.empty(faces.shape[0])
    disp = np.empty_like(x)
    patch = None
    for r in range(rounds):
        if patch is None:
            vol_t, area2, nrm = measures = _measures(x, faces, measures)
            vol = _region_sums(vol_t, regions, n_regions)
        else:
            vol = patch.volumes(x)
        off = np.abs(target - vol) > np.maximum(tol * np.abs(target), volume_floor)
        if not off.any():
            break
        if patch is not None and (off & ~patch.active).any():
            # (A held region pushed off by an active neighbour: measure the whole mesh again.)
            vol_t, area2, nrm = measures = _measures(x, faces, measures)
            vol = _region_sums(vol_t, regions, n_regions)
            off = np.abs(target - vol) > np.maximum(tol * np.abs(target), volume_floor)
            patch = None
        if r and patch is None and constraints is None:
            # (Where the patch would hold most of the mesh, it is not made: on a splashing frame
            # the regions off their volume after a round border nine tenths of the triangles.)
            most = PATCH_FRACTION * faces.shape[0]
            if max(int(side_counts[0][off].sum()), int(side_counts[1][off].sum())) <= most:
                masks = _patch_masks(faces, regions, n_regions, off, incidence, x.shape[0])
                if np.count_nonzero(masks[1]) <= most:
                    patch = _Patch(x, faces, regions, n_regions, off, incidence, vol, masks)
        if patch is not None:
            patch.step(x, off, target - vol, max_step)
            continue
        # Volume equations: sum over neighbours l of area_kl (p_k - p_l) = target_k - vol_k.
        # (Kept to the grid, a region whose edges stop it stays off: there every region moves
        # each round, as its neighbours' moves let it.)
        p = _grounded_pressures(area2, regions, n_regions, off if r and constraints is None else None, target - vol,
                                pairs)
        # Capped: the linear model overshoots on a mesh the Laplacian collapsed (a lone particle).
        for_chunks(_interface_steps, len(dl), p, regions, n_regions, float(max_step), dl, grain=GRAIN_ELEMENTS)
        for_chunks(_offsets, len(disp), *incidence, nrm, area2, dl, True, disp, grain=GRAIN_ELEMENTS)
        if constraints is None:
            x += disp
        else:
            constraints.move(x, disp)
    return x


@nb.njit(cache=True, nogil=True)
def _phase_shells(beg, end, faces, pairs, vertex_piece, regions, n_shells):
    """Phases [beg, end) of :func:`phase_pieces` (each in its own rows of ``vertex_piece`` and
    its own entries of ``regions``, so that phases run in parallel), every phase's shells
    numbered from 0: union-find over the vertices of its triangles (always linking to the
    lower root: root[v] ends as the lowest vertex of v's shell, whatever the order of the
    links), every used vertex's shell numbered by its root as np.unique's inverse of the roots
    would (a running count of the roots, no sort), then its triangles' sides."""
    n = vertex_piece.shape[1]
    for k in range(beg, end):  # of the phases, in chunks (for_chunks)
        n_shells[k] = 0
        root = np.arange(n)
        used = np.zeros(n, dtype=np.bool_)
        found = False
        for t in range(faces.shape[0]):
            if pairs[t, 0] != k and pairs[t, 1] != k:
                continue
            found = True
            for r in range(1, 3):
                a = _root(root, faces[t, 0])
                b = _root(root, faces[t, r])
                if a < b:
                    root[b] = a
                elif b < a:
                    root[a] = b
            for r in range(3):
                used[faces[t, r]] = True
        if not found:
            continue
        rank = np.empty(n, dtype=np.int64)
        count = 0
        for v in range(n):
            a = v
            while root[a] != a:
                a = root[a]
            root[v] = a
            if used[v] and a == v:
                count += 1
            rank[v] = count - 1
        for v in range(n):
            if used[v]:
                vertex_piece[k, v] = rank[root[v]]
        for t in range(faces.shape[0]):
            for c in range(2):
                if pairs[t, c] == k:
                    regions[t, c] = vertex_piece[k, faces[t, 0]]
        n_shells[k] = count


@nb.njit(cache=True, nogil=True)
def _number_pieces(beg, end, vertex_piece, regions, pairs, offset, n_pieces):
    """Rows [beg, end) of ``vertex_piece`` and of ``regions``: each phase's shell numbers moved
    past the shells of the phases before it (``offset`` by phase), the air's sides made ``n_pieces``."""
    n_phases = vertex_piece.shape[0]
    for i in range(beg, end):  # of max(vertices, triangles), in chunks (for_chunks)
        if i < vertex_piece.shape[1]:
            for k in range(1, n_phases):
                if vertex_piece[k, i] >= 0:
                    vertex_piece[k, i] += offset[k]
        if i < regions.shape[0]:
            for c in range(2):
                if pairs[i, c] >= n_phases:
                    regions[i, c] = n_pieces
                elif pairs[i, c] > 0:
                    regions[i, c] += offset[pairs[i, c]]


def phase_pieces(faces, pairs, n_vertices: int, n_phases: int):
    """The connected shells of every phase's mesh (a pool's surface, each droplet's) as regions of the union mesh.

    A shell is a piece of fluid unless the piece has inner shells too (a pool around a drop
    of another phase: ``partition.volume_pieces`` merges those).

    Parameters
    ----------
    faces : ndarray int64, shape (T, 3)
    pairs : ndarray int64, shape (T, 2)
        Labels each triangle separates (air = ``n_phases``).
    n_vertices, n_phases : int

    Returns
    -------
    regions : ndarray int64, shape (T, 2)
        The piece on each side of every triangle (as ``pairs``; air = ``n_pieces``).
    piece_phase : ndarray int64, shape (n_pieces,)
        The phase of every piece; pieces are numbered by phase, then by their lowest vertex.
    vertex_piece : ndarray int64, shape (n_phases, n_vertices)
        The piece of phase k each vertex bounds, -1 where it bounds none (triangles of one
        phase that share a vertex are one piece).
    """
    faces = np.asarray(faces, dtype=np.int64)
    pairs = np.asarray(pairs, dtype=np.int64)
    n = int(n_vertices)
    regions = np.empty_like(pairs)
    vertex_piece = np.full((n_phases, n), -1, dtype=np.int64)
    # The root of every shell is its lowest vertex: pieces numbered by phase, then in that order.
    n_shells = np.zeros(n_phases, dtype=np.int64)
    for_chunks(_phase_shells, n_phases, faces, pairs, vertex_piece, regions, n_shells)
    offset = np.concatenate(([0], np.cumsum(n_shells)[:-1])).astype(np.int64)
    piece_phase = np.repeat(np.arange(n_phases, dtype=np.int64), n_shells)
    n_pieces = int(n_shells.sum())
    for_chunks(_number_pieces, max(n, faces.shape[0]), vertex_piece, regions, pairs, offset, n_pieces,
               grain=GRAIN_ELEMENTS)
    return regions, piece_phase, vertex_piece


def mesh_topology(faces, pairs, n_vertices: int):
    """What :func:`smooth_partition` needs of a union mesh's connectivity: the triangles around
    every vertex (CSR ``(start, tris)``), every vertex's ring of neighbours whose label set
    contains its own (CSR ``(start, nbr)``) and the junction vertices (:func:`junction_vertices`),
    as ``(incidence, neighbours, junctions)``."""
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    pairs = np.ascontiguousarray(pairs, dtype=np.int64)
    incidence = _incidences(faces, int(n_vertices))
    masks = label_masks(faces, pairs, int(n_vertices))
    return incidence, _neighbours(int(n_vertices), faces, masks, incidence), _junctions(masks, pairs)


def smooth_partition(vertices, faces, pairs, n_phases: int, *, iterations: int, weight: float,
                     volume_rounds: int = 8, max_step: float = np.inf, regions=None, target=None,
                     constraints=None, surface=None, volume_floor: float = 0.0, topology=None,
                     junction_steps: int = 0):
    """Smoothed vertex positions of a union mesh, each phase (or each piece) keeping its volume.

    Parameters
    ----------
    vertices : ndarray float64, shape (m, 3) [m]
    faces : ndarray int64, shape (T, 3)
    pairs : ndarray int64, shape (T, 2)
        Labels each triangle separates, its normal pointing from pairs[:, 0] to pairs[:, 1]
        (air = ``n_phases``).
    n_phases : int
    iterations : int >= 0
        Laplacian steps.
    weight : float in (0, 1]
        Step size w.
    volume_rounds : int >= 0
        Most rounds of the volume restoration (0: none); it stops once every region is within
        1e-4 of its volume or ``volume_floor`` (one to three rounds on the lattice cases).
    volume_floor : float
        Volume error [m^3] below which a region counts as restored whatever its size (default
        0; ``partition``: 1e-3 particle volumes, so that a sliver of a few hundredths of a
        particle that its edges keep from its volume does not hold every other region's
        rounds).
    max_step : float
        Largest move of an interface per round [m] (default unbounded; ``partition`` uses a
        quarter of the cell size).
    regions : ndarray int64, shape (T, 2), optional
        The regions whose volumes are restored, on each side of every triangle (as ``pairs``,
        a value >= the number of regions is air; :func:`phase_pieces`); default the phases.
    target : ndarray float64, shape (n_regions,), optional
        Volume every region gets back [m^3] (required with ``regions``); default what each
        phase enclosed before smoothing.
    constraints : GridConstraints, optional
        Keep every vertex where it separates the same samples
        (:func:`~mpfluids.surface.methods.partition.multilabel.grid_constraints` of the contour); default none.
    surface : ndarray float64, shape (m, 3) [m], optional
        With ``constraints``: the same mesh smoothed with free vertices; every edge point
        starts where its edge meets that surface's tangent plane
        (:meth:`~mpfluids.surface.methods.partition.multilabel.GridConstraints.onto_surface`),
        the Laplacian steps and the volume rounds follow.
    topology : tuple, optional
        :func:`mesh_topology` of ``faces`` and ``pairs`` (computed when not given; ``partition``
        smooths each contour twice when it is its last).
    junction_steps : int >= 0
        Without ``constraints``: after every Laplacian step, this many more of the junction
        vertices alone (:func:`junction_vertices`; each moves along its own line, as in every
        step), the sheets held (default 0). A triple line is a one-dimensional chain, which
        the sheets' steps straighten over a few cells only; its kinks at the particle scale
        are creases of every sheet meeting there.

    Returns
    -------
    ndarray float64, shape (m, 3): the new positions (``vertices`` is not changed).
    """
    iterations = int(iterations)
    if iterations < 0:
        raise ValueError(f"iterations must be >= 0, got {iterations}")
    if not 0.0 < weight <= 1.0:
        raise ValueError(f"weight must lie in (0, 1], got {weight!r}")
    if int(junction_steps) < 0:
        raise ValueError(f"junction_steps must be >= 0, got {junction_steps}")
    x = np.array(vertices, dtype=np.float64, copy=True)
    if iterations == 0 or faces.shape[0] == 0:
        return x
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    pairs = np.ascontiguousarray(pairs, dtype=np.int64)
    if regions is None:
        regions, n_regions = pairs, n_phases
    else:
        regions = np.ascontiguousarray(regions, dtype=np.int64)
        if regions.shape != pairs.shape:
            raise ValueError(f"regions must have the shape of pairs {pairs.shape}, got {regions.shape}")
        if target is None:
            raise ValueError("regions need their target volumes (one per region)")
        n_regions = np.asarray(target).shape[0]
    if target is None:
        target = region_volumes(x, faces, regions, n_regions)
    target = np.asarray(target, dtype=np.float64)
    if target.shape != (n_regions,) or regions.min() < 0:
        raise ValueError(f"target must have one volume per region, shape ({n_regions},), got {target.shape}, "
                         f"and regions must be >= 0")
    incidence, (start, nbr), junctions = mesh_topology(faces, pairs, x.shape[0]) if topology is None else topology
    y = np.empty_like(x)
    sign = _orientation(pairs) if constraints is not None else None
    # One set of per-triangle arrays (and of vertex normals) for every step and round.
    measures = (np.empty(faces.shape[0]), np.empty(faces.shape[0]), np.empty((faces.shape[0], 3)))
    vn = np.empty_like(x) if constraints is not None else None
    if surface is not None:
        if constraints is None:
            raise ValueError("a surface to fit needs the grid constraints")
        constraints.onto_surface(x, surface, _oriented_normals(surface, faces, sign, incidence, measures, vn))
    line_steps = int(junction_steps) if junctions.size and constraints is None else 0
    line = np.empty((junctions.size if line_steps else 0, 3))
    for _ in range(iterations):
        if constraints is None:
            for_chunks(_laplace, len(x), x, start, nbr, float(weight), y, grain=GRAIN_ELEMENTS)
            x, y = y, x
            if line_steps:
                _subset_steps(x, start, nbr, float(weight), junctions, line_steps, line)
        else:
            # Only the normal part of the step: the tangential part would slide a vertex along
            # its edge and move the surface with it.
            for_chunks(_normal_laplace, len(x), x, start, nbr, float(weight),
                       _oriented_normals(x, faces, sign, incidence, measures, vn), y, grain=GRAIN_ELEMENTS)
            constraints.move(x, np.subtract(y, x, out=y))
    x = _restore(x, faces, regions, n_regions, target, int(volume_rounds), float(max_step), constraints, incidence,
                 measures=measures, volume_floor=float(volume_floor))
    if constraints is not None:
        constraints.settle(x)
    return x
