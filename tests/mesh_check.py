"""An independent mesh checker for the tests: MeshLab's own tests through pymeshlab (the test extra).

MeshLab's self-intersection test is not exact: on pairs of coplanar faces a few percent of a
face apart (a grid-kept mesh running along a plane of the tetrahedra has many), its answer
changed with what the process had run before. So every face it flags is confirmed with exact
rational arithmetic (:func:`faces_cross`) against the faces near it, and only confirmed ones
count.
"""

from fractions import Fraction

import numpy as np
import pymeshlab

#: Most faces flagged by MeshLab that are confirmed one by one (beyond: MeshLab's count stands;
#: a folded mesh has thousands, and then the count is not in doubt).
CONFIRM_MAX = 500


def _orient(a, b, c, d):
    """Sign of det[b - a, c - a, d - a] (exact: Fractions)."""
    b0, b1, b2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    c0, c1, c2 = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    d0, d1, d2 = d[0] - a[0], d[1] - a[1], d[2] - a[2]
    v = b0 * (c1 * d2 - c2 * d1) - b1 * (c0 * d2 - c2 * d0) + b2 * (c0 * d1 - c1 * d0)
    return (v > 0) - (v < 0)


def _orient2(a, b, c):
    v = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    return (v > 0) - (v < 0)


def _segments_meet2(p, q, u, v):
    o1, o2, o3, o4 = _orient2(p, q, u), _orient2(p, q, v), _orient2(u, v, p), _orient2(u, v, q)
    if o1 * o2 < 0 and o3 * o4 < 0:
        return True
    def on(a, b, c):  # c on segment ab, given collinear
        return min(a[0], b[0]) <= c[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= c[1] <= max(a[1], b[1])
    return ((o1 == 0 and on(p, q, u)) or (o2 == 0 and on(p, q, v)) or (o3 == 0 and on(u, v, p))
            or (o4 == 0 and on(u, v, q)))


def _inside2(t, p):
    s = [_orient2(t[i], t[(i + 1) % 3], p) for i in range(3)]
    return all(x >= 0 for x in s) or all(x <= 0 for x in s)


def _coplanar_meet(a, b, normal):
    drop = int(np.argmax(np.abs(normal)))
    keep = [i for i in range(3) if i != drop]
    a2 = [(p[keep[0]], p[keep[1]]) for p in a]
    b2 = [(p[keep[0]], p[keep[1]]) for p in b]
    if any(_segments_meet2(a2[i], a2[(i + 1) % 3], b2[j], b2[(j + 1) % 3]) for i in range(3) for j in range(3)):
        return True
    return _inside2(a2, b2[0]) or _inside2(b2, a2[0])


def _segment_meets_triangle(p, q, t):
    s1, s2 = _orient(t[0], t[1], t[2], p), _orient(t[0], t[1], t[2], q)
    if s1 * s2 > 0 or (s1 == 0 and s2 == 0):
        return False  # (coplanar pairs are decided in 2-D by the caller)
    o = [_orient(p, q, t[i], t[(i + 1) % 3]) for i in range(3)]
    return all(x >= 0 for x in o) or all(x <= 0 for x in o)


def faces_cross(a, b) -> bool:
    """Whether two triangles (3 x 3 float arrays) that share no vertex have a point in common,
    decided exactly (touching counts)."""
    A = [[Fraction(float(c)) for c in p] for p in a]
    B = [[Fraction(float(c)) for c in p] for p in b]
    sb = [_orient(A[0], A[1], A[2], p) for p in B]
    sa = [_orient(B[0], B[1], B[2], p) for p in A]
    if all(x > 0 for x in sb) or all(x < 0 for x in sb) or all(x > 0 for x in sa) or all(x < 0 for x in sa):
        return False
    if all(x == 0 for x in sb):
        return _coplanar_meet(A, B, np.cross(np.subtract(a[1], a[0]), np.subtract(a[2], a[0])))
    return (any(_segment_meets_triangle(A[i], A[(i + 1) % 3], B) for i in range(3))
            or any(_segment_meets_triangle(B[i], B[(i + 1) % 3], A) for i in range(3)))


def _fold_cross(a, b, ia, ib) -> bool:
    """Triangles sharing one vertex (a[ia] = b[ib]): whether they meet anywhere else, exactly
    (the edge of each opposite the shared vertex against the other triangle)."""
    A = [[Fraction(float(c)) for c in p] for p in a]
    B = [[Fraction(float(c)) for c in p] for p in b]
    ea = [A[(ia + 1) % 3], A[(ia + 2) % 3]]
    eb = [B[(ib + 1) % 3], B[(ib + 2) % 3]]
    if _orient(A[0], A[1], A[2], eb[0]) == 0 and _orient(A[0], A[1], A[2], eb[1]) == 0:
        normal = np.cross(np.subtract(a[1], a[0]), np.subtract(a[2], a[0]))
        drop = int(np.argmax(np.abs(normal)))
        keep = [i for i in range(3) if i != drop]
        to2 = lambda p: (p[keep[0]], p[keep[1]])
        a2, b2 = [to2(p) for p in A], [to2(p) for p in B]
        # Coplanar: they overlap iff an opposite edge meets the other triangle (not only at the vertex).
        return (any(_segments_meet2(to2(ea[0]), to2(ea[1]), b2[j], b2[(j + 1) % 3]) for j in range(3))
                or any(_segments_meet2(to2(eb[0]), to2(eb[1]), a2[j], a2[(j + 1) % 3]) for j in range(3))
                or _inside2(b2, to2(ea[0])) or _inside2(a2, to2(eb[0])))
    return _segment_meets_triangle(ea[0], ea[1], B) or _segment_meets_triangle(eb[0], eb[1], A)


def confirmed_crossings(vertices, faces, flagged) -> int:
    """How many of the faces ``flagged`` exactly meet another face: anywhere if they share no
    vertex, beyond the shared vertex if they share one (faces sharing an edge are neighbours)."""
    v, f = np.asarray(vertices, dtype=np.float64), np.asarray(faces)
    lo, hi = v[f].min(axis=1), v[f].max(axis=1)
    count = 0
    for t in flagged:
        near = np.flatnonzero(np.all((lo <= hi[t]) & (hi >= lo[t]), axis=1))
        shared = np.isin(f[near], f[t]).sum(axis=1)
        hit = any(faces_cross(v[f[t]], v[f[u]]) for u in near[shared == 0])
        for u in near[shared == 1]:
            if hit:
                break
            ia = int(np.flatnonzero(np.isin(f[t], f[u]))[0])
            ib = int(np.flatnonzero(f[u] == f[t][ia])[0])
            hit = _fold_cross(v[f[t]], v[f[u]], ia, ib)
        count += bool(hit)
    return count


def mesh_defects(mesh) -> dict:
    """MeshLab's counts for a mesh (``mpfluids.surface.Mesh``), as a dict of int: the faces,
    the self-intersecting ones, non-manifold edges and vertices, open (boundary) edges and
    degenerate (zero-area) faces."""
    if mesh.n_triangles == 0:
        return dict(self_intersecting_faces=0, non_manifold_edges=0, non_manifold_vertices=0, open_edges=0,
                    degenerate_faces=0, faces=0)
    v = np.asarray(mesh.vertices, dtype=np.float64)
    f = np.asarray(mesh.faces)
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=v, face_matrix=f.astype(np.int32)))
    topo = ms.get_topological_measures()
    ms.compute_selection_by_self_intersections_per_face()
    flagged = np.flatnonzero(ms.current_mesh().face_selection_array())
    si = confirmed_crossings(v, f, flagged) if flagged.size <= CONFIRM_MAX else int(flagged.size)
    area2 = np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
    return dict(self_intersecting_faces=si, non_manifold_edges=int(topo["non_two_manifold_edges"]),
                non_manifold_vertices=int(topo["non_two_manifold_vertices"]), open_edges=int(topo["boundary_edges"]),
                degenerate_faces=int(np.count_nonzero(area2 == 0)), faces=int(f.shape[0]))


def is_valid(defects: dict) -> bool:
    return all(defects[k] == 0 for k in ("self_intersecting_faces", "non_manifold_edges", "non_manifold_vertices",
                                         "open_edges", "degenerate_faces"))
