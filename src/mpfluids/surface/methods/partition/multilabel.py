"""Multi-label marching tetrahedra: one closed mesh per label, interfaces shared exactly.

Every grid sample carries a label (a phase, or air = ``n_phases``). Each grid cell is cut
into the six Kuhn tetrahedra around its main diagonal (the same cut in every cell, so the
cube faces are split alike from both sides). Inside a tetrahedron the labels of its four
corners partition it, with no ambiguous case:

- on every edge whose end labels differ, one crossing point (computed once per grid edge,
  by a rule the caller gives through the crossing values, symmetric in the two labels);
- on every triangle with three different corner labels, one *face point* (the mean of
  its three edge points): a triple line passes through it;
- in a tetrahedron with four different labels, one *tet point* (the mean of its four face
  points): a quadruple point.

The interface between two labels inside a tetrahedron is the polygon of those points
(:data:`PATTERN_TRIANGLES`, built once from the 15 label patterns). Every point has a
global key (its grid edge, grid triangle or tetrahedron), so the meshes of both sides of
an interface use the same vertices, and a triple line is one polyline of all three
meshes. Each label's mesh is closed (every edge of it lies on two of its triangles, once
in each direction) and its triangles face out of the label.

The kernels run in parallel over blocks of cells; each block writes its triangles at an
offset from a prefix sum, so the result is the same for any number of threads.
"""

from __future__ import annotations

import functools
import itertools

import numba as nb
import numpy as np

from dataclasses import dataclass

from ....parallel import GRAIN_ELEMENTS, for_chunks
from .morphology import dilate_box

__all__ = ["PATTERN_TRIANGLES", "KUHN_CONNECTIVITY", "multilabel_triangles", "multilabel_contour", "Contour", "stack_fields", "weld", "edge_samples",
           "edge_geometry",
           "GridConstraints", "grid_constraints"]

_EDGES = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))
_FACE_TYPES = [(a, b) for a in range(1, 8) for b in range(1, 8) if a & b == 0 and (a | b) <= 7]  # 12
_CODE_FACE = 7
_CODE_TET = _CODE_FACE + len(_FACE_TYPES)  # 19; keys are sample * 32 + code
KEY_STRIDE = 32


def _corner_xyz(c):
    return np.array([c & 1, (c >> 1) & 1, (c >> 2) & 1], dtype=np.float64)


def _kuhn_tables():
    """Corners (cube corner ids, bit 0 = x) of the six positively oriented Kuhn tetrahedra,
    and for each local edge / face the key code and the cube corner the key is based on."""
    corners = []
    for perm in itertools.permutations(range(3)):
        c = [0]
        for ax in perm:
            c.append(c[-1] | (1 << ax))
        p = [_corner_xyz(v) for v in c]
        if np.linalg.det(np.stack([p[1] - p[0], p[2] - p[0], p[3] - p[0]])) < 0:
            c[1], c[2] = c[2], c[1]
        corners.append(c)
    corners = np.array(corners, dtype=np.int64)
    edge_lo = np.empty((6, 6), dtype=np.int64)
    edge_hi = np.empty((6, 6), dtype=np.int64)
    edge_code = np.empty((6, 6), dtype=np.int64)
    face_code = np.empty((6, 4), dtype=np.int64)
    face_base = np.empty((6, 4), dtype=np.int64)
    face_edges = np.empty((6, 4, 3), dtype=np.int64)
    for t in range(6):
        for e, (i, j) in enumerate(_EDGES):
            a, b = corners[t, i], corners[t, j]
            lo, hi = (a, b) if (a & b) == a else (b, a)  # the corners of a tetrahedron form a chain
            edge_lo[t, e], edge_hi[t, e], edge_code[t, e] = lo, hi, (hi ^ lo) - 1
        for m in range(4):
            vs = sorted((corners[t, v] for v in range(4) if v != m), key=lambda c: bin(c).count("1"))
            face_base[t, m] = vs[0]
            face_code[t, m] = _CODE_FACE + _FACE_TYPES.index((vs[1] ^ vs[0], vs[2] ^ vs[1]))
            es = [e for e, (i, j) in enumerate(_EDGES) if m not in (i, j)]
            # A fixed order (by key) so both tetrahedra of a face sum its edge points alike.
            face_edges[t, m] = sorted(es, key=lambda e: (edge_lo[t, e], edge_code[t, e]))
    return corners, edge_lo, edge_hi, edge_code, face_code, face_base, face_edges


@functools.cache
def _pattern_tables():
    """Triangles of every label pattern of a positively oriented tetrahedron.

    Pattern = classes (c1, c2, c3) of corners 1..3 (corner 0 in class 0, classes numbered
    by first appearance), index c1 * 16 + c2 * 4 + c3. A triangle: three point codes
    (0..5 edge points, 6 + m the face point of the face opposite corner m, 10 the tet
    point) and two corners (va, vb): it separates label(va) from label(vb), its normal
    pointing from va's side to vb's side.
    """
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=np.float64)
    edge_pt = [0.5 * (V[i] + V[j]) for i, j in _EDGES]
    face_pt = [np.mean([V[v] for v in range(4) if v != m], axis=0) for m in range(4)]
    ref = edge_pt + face_pt + [V.mean(axis=0)]
    ntri = np.zeros(64, dtype=np.int64)
    tri = np.zeros((64, 12, 3), dtype=np.int64)
    side = np.zeros((64, 12, 2), dtype=np.int64)
    for c1, c2, c3 in itertools.product(range(4), repeat=3):
        c = (0, c1, c2, c3)
        if any(c[i] > max(c[:i]) + 1 for i in range(1, 4)):
            continue
        p = c1 * 16 + c2 * 4 + c3
        n_cls = max(c) + 1
        out = []
        for A, B in itertools.combinations(range(n_cls), 2):
            pts = [e for e, (i, j) in enumerate(_EDGES) if {c[i], c[j]} == {A, B}]
            for m in range(4):
                cls = {c[v] for v in range(4) if v != m}
                if len(cls) == 3 and A in cls and B in cls:
                    pts.append(6 + m)
            if n_cls == 4:
                pts.append(10)
            va, vb = c.index(A), c.index(B)
            # Reference normal: from class A's corners to class B's.
            nrm = (V[[v for v in range(4) if c[v] == B]].mean(axis=0)
                   - V[[v for v in range(4) if c[v] == A]].mean(axis=0))
            P = np.array([ref[q] for q in pts])
            ctr = P.mean(axis=0)
            u = np.cross(nrm, [1.0, 0.3, 0.1])
            u /= np.linalg.norm(u)
            w = np.cross(nrm / np.linalg.norm(nrm), u)
            ang = np.arctan2((P - ctr) @ w, (P - ctr) @ u)
            pts = [pts[k] for k in np.argsort(ang, kind="stable")]
            for k in range(1, len(pts) - 1):
                t3 = [pts[0], pts[k], pts[k + 1]]
                a, b, d = (ref[q] for q in t3)
                if np.dot(np.cross(b - a, d - a), nrm) < 0:
                    t3 = [t3[0], t3[2], t3[1]]
                out.append((t3, (va, vb)))
        ntri[p] = len(out)
        for k, (t3, s) in enumerate(out):
            tri[p, k] = t3
            side[p, k] = s
    return ntri, tri, side


(_TET_CORNER, _EDGE_LO, _EDGE_HI, _EDGE_CODE, _FACE_CODE, _FACE_BASE, _FACE_EDGES) = _kuhn_tables()


def __getattr__(name: str):
    # PATTERN_TRIANGLES: (n_triangles, triangles, sides) of the 64 pattern slots (see
    # :func:`_pattern_tables`), built on first use: importing the module (as every extraction
    # method does, through partition) then costs no table building.
    if name == "PATTERN_TRIANGLES":
        return _pattern_tables()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@nb.njit(cache=True, inline="always")
def _pattern(l0, l1, l2, l3):
    c1 = 0 if l1 == l0 else 1
    n = 1 + c1
    if l2 == l0:
        c2 = 0
    elif l2 == l1:
        c2 = c1
    else:
        c2 = n
        n += 1
    if l3 == l0:
        c3 = 0
    elif l3 == l1:
        c3 = c1
    elif l3 == l2:
        c3 = c2
    else:
        c3 = n
    return c1 * 16 + c2 * 4 + c3


@nb.njit(cache=True)
def _gather(index, fill, data, B, n0, n1, n2, i0, j0, k0, iso, air, vals, F, lab):
    """Values of every phase, their sum F and the label of the (B+1)^3 samples from (i0, j0, k0).

    Label: air where F < iso (or beyond the grid), else the phase of largest value (the
    lowest index on ties).
    """
    n_ph = index.shape[0]
    nbx, nby, nbz = index.shape[1], index.shape[2], index.shape[3]
    # (i0, j0, k0) is a block's first sample: sample i0 + a lies in block i0 // B + (a == B), at
    # a or 0 in it (no division per sample).
    bx0, by0, bz0 = i0 // B, j0 // B, k0 // B
    for a in range(B + 1):
        i = i0 + a
        bx = bx0 + (1 if a == B else 0)
        ia = a if a < B else 0
        for b in range(B + 1):
            j = j0 + b
            by = by0 + (1 if b == B else 0)
            jb = b if b < B else 0
            for c in range(B + 1):
                k = k0 + c
                if i >= n0 or j >= n1 or k >= n2:
                    for q in range(n_ph):
                        vals[q, a, b, c] = 0.0
                    F[a, b, c] = 0.0
                    lab[a, b, c] = air
                    continue
                bz = bz0 + (1 if c == B else 0)
                kc = c if c < B else 0
                s = 0.0
                best = -1.0
                arg = 0
                for q in range(n_ph):
                    if bx >= nbx or by >= nby or bz >= nbz:
                        v = 0.0
                    else:
                        t = index[q, bx, by, bz]
                        v = fill[q, bx, by, bz] if t < 0 else data[t, ia, jb, kc]
                    vals[q, a, b, c] = v
                    s += v
                    if v > best:
                        best = v
                        arg = q
                F[a, b, c] = s
                lab[a, b, c] = air if s < iso else arg


@nb.njit(cache=True, nogil=True)
def _block_labels(beg, end, index, fill, data, B, n0, n1, n2, iso, out):
    """out[b] = the one label of every grid sample of block b (flat over the grid of blocks, C
    order), labelled as :func:`_gather` labels them, or -1 where they differ."""
    n_ph = index.shape[0]
    nby, nbz = index.shape[2], index.shape[3]
    for b in range(beg, end):  # of the blocks, in chunks (for_chunks)
        bx = b // (nby * nbz)
        by = (b // nbz) % nby
        bz = b % nbz
        lab0 = -2
        for a in range(min(B, n0 - bx * B)):
            for bb in range(min(B, n1 - by * B)):
                for c in range(min(B, n2 - bz * B)):
                    s = 0.0
                    best = -1.0
                    arg = 0
                    for q in range(n_ph):
                        t = index[q, bx, by, bz]
                        v = fill[q, bx, by, bz] if t < 0 else data[t, a, bb, c]
                        s += v
                        if v > best:
                            best = v
                            arg = q
                    lab = n_ph if s < iso else arg
                    if lab0 == -2:
                        lab0 = lab
                    elif lab != lab0:
                        lab0 = -1
                        break
                if lab0 == -1:
                    break
            if lab0 == -1:
                break
        out[b] = lab0


@nb.njit(cache=True)
def _crossing(vals, F, lab, iso, air, ia, ja, ka, ib, jb, kb):
    """Fraction along the edge from sample a to sample b of its one crossing point:
    the zero of phi_la - phi_lb between two phases, of F - iso between a phase and air."""
    la = lab[ia, ja, ka]
    lb = lab[ib, jb, kb]
    if la == air or lb == air:
        fa = F[ia, ja, ka] - iso
        fb = F[ib, jb, kb] - iso
    else:
        fa = np.float64(vals[la, ia, ja, ka]) - np.float64(vals[lb, ia, ja, ka])
        fb = np.float64(vals[la, ib, jb, kb]) - np.float64(vals[lb, ib, jb, kb])
    if fa == fb:
        return 0.5
    t = fa / (fa - fb)
    return min(1.0, max(0.0, t))


@nb.njit(cache=True, nogil=True)
def _mt(lo_t, hi_t, todo, index, fill, data, B, n0, n1, n2, vis, iso, origin, s, tet_corner, edge_lo, edge_hi,
        edge_code, face_code, face_base, face_edges, pat_ntri, pat_tri, pat_side, block_label, count_only, tri_off,
        counts, keys, coords, pairs):
    """Triangles of the blocks vis[todo[u]], u in [lo_t, hi_t): their number (counts[t], with
    ``count_only``), else written at tri_off[t] (block t of vis, whatever blocks are left out).
    ``block_label``: :func:`_block_labels` (flat over the grid of blocks)."""
    n_ph = index.shape[0]
    air = n_ph
    nbx, nby, nbz = index.shape[1], index.shape[2], index.shape[3]
    # Each cut grid edge's point, computed once per block for the tetrahedra around it (the same
    # arithmetic every time): by the edge's lower sample in the block and its code (0..6);
    # ``stamp`` holds u + 1 where the block u has computed it.
    W = B + 1
    e_pt = np.empty((W * W * W * 7, 3))
    stamp = np.zeros(W * W * W * 7, dtype=np.int64)
    for u in range(lo_t, hi_t):  # of todo.shape[0], in chunks (for_chunks)
        t = todo[u]
        if not count_only and tri_off[t + 1] == tri_off[t]:
            continue
        if count_only:
            # A block's cells read the samples of it and of its 7 upper neighbours (those beyond
            # the grid of blocks lie beyond the grid, where no cell reads): when they all carry
            # one label, no cell has a triangle (two thirds of the visited blocks at 256k).
            one = block_label[(vis[t, 0] * nby + vis[t, 1]) * nbz + vis[t, 2]]
            for o in range(1, 8):
                ox = vis[t, 0] + (o & 1)
                oy = vis[t, 1] + ((o >> 1) & 1)
                oz = vis[t, 2] + ((o >> 2) & 1)
                if one < 0:
                    break
                if ox < nbx and oy < nby and oz < nbz and block_label[(ox * nby + oy) * nbz + oz] != one:
                    one = -1
            if one >= 0:
                counts[t] = 0
                continue
        vals = np.empty((n_ph, B + 1, B + 1, B + 1), dtype=np.float32)
        F = np.empty((B + 1, B + 1, B + 1), dtype=np.float64)
        lab = np.empty((B + 1, B + 1, B + 1), dtype=np.int64)
        i0 = vis[t, 0] * B
        j0 = vis[t, 1] * B
        k0 = vis[t, 2] * B
        _gather(index, fill, data, B, n0, n1, n2, i0, j0, k0, iso, air, vals, F, lab)
        cl = np.empty(8, dtype=np.int64)
        ep = np.empty((6, 3))
        fp = np.empty((4, 3))
        tp = np.empty(3)
        pts = np.empty((11, 3))
        pkey = np.empty(11, dtype=np.int64)
        n = 0 if count_only else tri_off[t]
        for a in range(B):
            if i0 + a > n0 - 2:
                break
            for b in range(B):
                if j0 + b > n1 - 2:
                    break
                for c in range(B):
                    if k0 + c > n2 - 2:
                        break
                    same = True
                    for q in range(8):
                        cl[q] = lab[a + (q & 1), b + ((q >> 1) & 1), c + ((q >> 2) & 1)]
                        if cl[q] != cl[0]:
                            same = False
                    if same:
                        continue
                    for tt in range(6):
                        c0 = tet_corner[tt, 0]
                        c1 = tet_corner[tt, 1]
                        c2 = tet_corner[tt, 2]
                        c3 = tet_corner[tt, 3]
                        p = _pattern(cl[c0], cl[c1], cl[c2], cl[c3])
                        nt = pat_ntri[p]
                        if nt == 0:
                            continue
                        if count_only:
                            n += nt
                            continue
                        # The points of this tetrahedron: edge points, face points, tet point.
                        for e in range(6):
                            lo = edge_lo[tt, e]
                            hi = edge_hi[tt, e]
                            ia, ja, ka = a + (lo & 1), b + ((lo >> 1) & 1), c + ((lo >> 2) & 1)
                            ib, jb, kb = a + (hi & 1), b + ((hi >> 1) & 1), c + ((hi >> 2) & 1)
                            if lab[ia, ja, ka] == lab[ib, jb, kb]:
                                continue
                            slot = ((ia * W + ja) * W + ka) * 7 + edge_code[tt, e]
                            if stamp[slot] != u + 1:
                                f = _crossing(vals, F, lab, iso, air, ia, ja, ka, ib, jb, kb)
                                e_pt[slot, 0] = origin[0] + (i0 + ia + f * (ib - ia)) * s
                                e_pt[slot, 1] = origin[1] + (j0 + ja + f * (jb - ja)) * s
                                e_pt[slot, 2] = origin[2] + (k0 + ka + f * (kb - ka)) * s
                                stamp[slot] = u + 1
                            ep[e, 0] = e_pt[slot, 0]
                            ep[e, 1] = e_pt[slot, 1]
                            ep[e, 2] = e_pt[slot, 2]
                            pkey[e] = (((np.int64(i0 + ia) * n1 + (j0 + ja)) * n2 + (k0 + ka)) * KEY_STRIDE
                                       + edge_code[tt, e])
                        nf = 0
                        for m in range(4):
                            e0 = face_edges[tt, m, 0]
                            e1 = face_edges[tt, m, 1]
                            e2 = face_edges[tt, m, 2]
                            # A face point only where the face has three labels (all three edges cross).
                            la_ = cl[tet_corner[tt, 1 if m == 0 else 0]]
                            lb_ = cl[tet_corner[tt, 2 if m <= 1 else 1]]
                            lc_ = cl[tet_corner[tt, 2 if m == 3 else 3]]
                            if la_ == lb_ or la_ == lc_ or lb_ == lc_:
                                continue
                            for x in range(3):
                                fp[m, x] = (ep[e0, x] + ep[e1, x] + ep[e2, x]) / 3.0
                            fb = face_base[tt, m]
                            pkey[6 + m] = ((np.int64(i0 + a + (fb & 1)) * n1 + (j0 + b + ((fb >> 1) & 1))) * n2
                                           + (k0 + c + ((fb >> 2) & 1))) * KEY_STRIDE + face_code[tt, m]
                            nf += 1
                        if nf == 4:
                            for x in range(3):
                                tp[x] = 0.25 * (fp[0, x] + fp[1, x] + fp[2, x] + fp[3, x])
                            pkey[10] = (((np.int64(i0 + a) * n1 + (j0 + b)) * n2 + (k0 + c)) * KEY_STRIDE
                                        + _CODE_TET + tt)
                        for q in range(nt):
                            for r in range(3):
                                code = pat_tri[p, q, r]
                                keys[n, r] = pkey[code]
                                for x in range(3):
                                    if code < 6:
                                        coords[n, r, x] = ep[code, x]
                                    elif code < 10:
                                        coords[n, r, x] = fp[code - 6, x]
                                    else:
                                        coords[n, r, x] = tp[x]
                            pairs[n, 0] = cl[tet_corner[tt, pat_side[p, q, 0]]]
                            pairs[n, 1] = cl[tet_corner[tt, pat_side[p, q, 1]]]
                            n += 1
        if count_only:
            counts[t] = n


def stack_fields(fields):
    """The per-phase SparseFields (one grid, one block size) as one set of arrays for the kernels.

    Returns
    -------
    index : ndarray int64, shape (n_phases, nbx, nby, nbz)
        Row of ``data`` of every phase's block, or -1 for a constant block.
    fill : ndarray float32, shape (n_phases, nbx, nby, nbz)
    data : ndarray float32, shape (n_stored_total, B, B, B)
    """
    B = fields[0].block
    for f in fields:
        if f.block != B or tuple(f.grid.shape) != tuple(fields[0].grid.shape):
            raise ValueError("the phase fields must share one grid and one block size")
    index = np.stack([f.index for f in fields]).astype(np.int64)
    offs = np.cumsum([0] + [f.n_stored for f in fields])
    for q in range(len(fields)):
        index[q][index[q] >= 0] += offs[q]
    fill = np.stack([f.fill for f in fields])
    data = np.concatenate([f.data for f in fields]) if offs[-1] else np.zeros((1, B, B, B), dtype=np.float32)
    return index, fill, data


@nb.njit(cache=True, nogil=True)
def _copy_blocks(beg, end, keep, old_off, new_off, old_keys, old_coords, old_pairs, keys, coords, pairs):
    """The triangles of blocks keep[u], u in [beg, end), from a previous contour's arrays (at
    old_off[t]) to the new ones (at new_off[t])."""
    for u in range(beg, end):  # of keep.shape[0], in chunks (for_chunks)
        t = keep[u]
        a = old_off[t]
        b = new_off[t]
        for q in range(old_off[t + 1] - a):
            for r in range(3):
                keys[b + q, r] = old_keys[a + q, r]
                for x in range(3):
                    coords[b + q, r, x] = old_coords[a + q, r, x]
            pairs[b + q, 0] = old_pairs[a + q, 0]
            pairs[b + q, 1] = old_pairs[a + q, 1]


@dataclass
class Contour:
    """A multi-label contour and the blocks it came from (:func:`multilabel_contour`).

    Attributes
    ----------
    keys : ndarray int64, shape (T, 3); coords : ndarray float64, shape (T, 3, 3) [m];
    pairs : ndarray int64, shape (T, 2)
        As :func:`multilabel_triangles` returns them.
    vis : ndarray int64, shape (n_blocks, 3)
        The blocks visited, in the order their triangles follow each other.
    tri_off : ndarray int64, shape (n_blocks + 1,)
        Block t's triangles are rows tri_off[t]:tri_off[t + 1].
    iso : float
    """

    keys: np.ndarray
    coords: np.ndarray
    pairs: np.ndarray
    vis: np.ndarray
    tri_off: np.ndarray
    iso: float


def _touched_blocks(samples, shape, B, vis):
    """Indices (into vis, ascending) of the blocks whose (B + 1)^3 samples hold one of ``samples``:
    a sample at the start of a block along an axis is also the last sample of the block before."""
    nbs = tuple((int(n) + B - 1) // B for n in shape)
    mark = np.zeros(nbs, dtype=bool)
    if samples.size:
        ijk = np.stack(np.unravel_index(np.asarray(samples, dtype=np.int64), tuple(int(n) for n in shape)), axis=1)
        blk = ijk // B
        # Per axis the block of the sample and, where it starts its block, the block before.
        for corner in range(8):
            q = blk.copy()
            for ax in range(3):
                if (corner >> ax) & 1:
                    q[:, ax] -= (ijk[:, ax] % B == 0).astype(np.int64)
            ok = (q >= 0).all(axis=1)
            mark[tuple(q[ok].T)] = True
    return np.flatnonzero(mark[tuple(vis.T)])


def multilabel_contour(fields, *, iso: float, previous: Contour | None = None, changed=None) -> Contour:
    """:func:`multilabel_triangles` with the blocks they came from; optionally an update of a previous contour.

    Parameters
    ----------
    fields, iso
        As for :func:`multilabel_triangles`.
    previous : Contour, optional
        The contour of fields that differ from ``fields`` only at the samples ``changed``
        (same grid, block size and stored blocks: what
        :func:`~mpfluids.surface.methods.partition.relabel.relabelled` makes). Only the blocks
        holding a changed sample are contoured again; the others' triangles are copied (a
        block's triangles depend only on its samples). The result is the same, bit for bit,
        as contouring ``fields`` from scratch: the relabel rounds change 0.2-2% of the
        surface's samples, which lie in 20-90% of its blocks.
    changed : ndarray int64, optional
        Flat (C-order) indices of the samples whose value changed in any phase.

    Returns
    -------
    Contour
    """
    if len(fields) == 0:
        raise ValueError("at least one phase field is needed")
    grid = fields[0].grid
    B = fields[0].block
    n0, n1, n2 = grid.shape
    index, fill, data = stack_fields(fields)
    stored = (index >= 0).any(axis=0)
    # A cell block uses the samples of blocks c and c + 1 per axis; visit every block next to
    # a stored one (both sides: a label combines several phases' band decisions).
    vis_mask = dilate_box(stored)
    vis = np.argwhere(vis_mask).astype(np.int64)
    nvis = vis.shape[0]
    reuse = (previous is not None and changed is not None and previous.iso == float(iso)
             and np.array_equal(previous.vis, vis))
    todo = _touched_blocks(np.asarray(changed), grid.shape, B, vis) if reuse else np.arange(nvis, dtype=np.int64)
    tri_off = np.zeros(nvis + 1, dtype=np.int64)
    counts = np.diff(previous.tri_off) if reuse else np.zeros(nvis, dtype=np.int64)
    dummy_k = np.zeros((0, 3), dtype=np.int64)
    dummy_c = np.zeros((0, 3, 3))
    dummy_p = np.zeros((0, 2), dtype=np.int64)
    block_label = np.empty(stored.size, dtype=np.int64)
    for_chunks(_block_labels, stored.size, index, fill, data, B, n0, n1, n2, float(iso), block_label, grain=64)
    args = (index, fill, data, B, n0, n1, n2, vis, float(iso), grid.origin, float(grid.spacing), _TET_CORNER,
            _EDGE_LO, _EDGE_HI, _EDGE_CODE, _FACE_CODE, _FACE_BASE, _FACE_EDGES, *_pattern_tables(), block_label)
    for_chunks(_mt, len(todo), todo, *args, True, tri_off, counts, dummy_k, dummy_c, dummy_p)
    np.cumsum(counts, out=tri_off[1:])
    T = int(tri_off[-1])
    keys = np.empty((T, 3), dtype=np.int64)
    coords = np.empty((T, 3, 3))
    pairs = np.empty((T, 2), dtype=np.int64)
    if T:
        for_chunks(_mt, len(todo), todo, *args, False, tri_off, counts, keys, coords, pairs)
        if reuse:
            keep = np.ones(nvis, dtype=bool)
            keep[todo] = False
            keep = np.flatnonzero(keep)
            for_chunks(_copy_blocks, len(keep), keep, previous.tri_off, tri_off, previous.keys, previous.coords,
                       previous.pairs, keys, coords, pairs)
    return Contour(keys, coords, pairs, vis, tri_off, float(iso))


def multilabel_triangles(fields, *, iso: float):
    """Interface triangles of the partition of the grid by the largest of per-phase fields.

    Parameters
    ----------
    fields : list of SparseField, one per phase, on one grid with one block size
        Per-phase colour fields phi_k (>= 0, about 1 inside phase k) [dimensionless].
    iso : float
        Level of the all-phase field F = sum_k phi_k where the fluid ends (air below it).

    Returns
    -------
    keys : ndarray int64, shape (T, 3)
        Global key of each triangle corner (equal keys = the same point).
    coords : ndarray float64, shape (T, 3, 3)
        Corner positions [m].
    pairs : ndarray int64, shape (T, 2)
        Labels (a, b) each triangle separates (air = n_phases), its normal pointing from a to b.
    """
    c = multilabel_contour(fields, iso=iso)
    return c.keys, c.coords, c.pairs


@nb.njit(cache=True, inline="always")
def _key_hash(key):
    return np.uint64(key) * np.uint64(0x9E3779B97F4A7C15)


@nb.njit(cache=True, inline="always")
def _key_part(h, n_parts):
    return np.int64((h >> np.uint64(20)) % np.uint64(n_parts))


@nb.njit(cache=True, nogil=True)
def _first_ids(beg, end, flat, n_parts, table_bits, slots, prov, first, counts):
    """Open-addressing hash tables of the keys, one per part of the keys (by their hash), each
    filled by one thread scanning all keys in flat order: prov[i] = the id of flat[i]'s key in
    its part, ids numbered by first occurrence, first[part, id] = that occurrence (the first
    index of the key); counts[part] = its number of keys, -1 when its table filled up
    (slots[part, h] = key, id; id -1: empty).

    (Linear time instead of np.unique's sort of every corner; the same result for any number
    of parts.)"""
    mask = (np.uint64(1) << np.uint64(table_bits)) - np.uint64(1)
    shift = np.uint64(64 - table_bits)
    limit = first.shape[1]
    for p in range(beg, end):  # of n_parts, in chunks (for_chunks)
        n = 0
        for i in range(flat.shape[0]):
            key = flat[i]
            hk = _key_hash(key)
            if _key_part(hk, n_parts) != p:
                continue
            h = hk >> shift
            while True:
                s = slots[p, h, 1]
                if s < 0:
                    if n < limit:
                        slots[p, h, 0] = key
                        slots[p, h, 1] = n
                        first[p, n] = i
                        prov[i] = n
                    n += 1
                    break
                if slots[p, h, 0] == key:
                    prov[i] = s
                    break
                h = (h + np.uint64(1)) & mask
            if n > limit:
                break
        counts[p] = n if n <= limit else -1


@nb.njit(cache=True, nogil=True)
def _weld_inverse(beg, end, flat, n_parts, offs, prov, rank, inv):
    for i in range(beg, end):  # of prov.shape[0], in chunks (for_chunks)
        inv[i] = rank[offs[_key_part(_key_hash(flat[i]), n_parts)] + prov[i]]


@nb.njit(cache=True, nogil=True)
def _weld_vertices(beg, end, first, coords, vertices):
    for v in range(beg, end):  # of first.shape[0], in chunks (for_chunks)
        for c in range(3):
            vertices[v, c] = coords[first[v], c]


#: log2 of the keys per run of :func:`sorted_ranks`'s bit map: 2^8 = the 32 codes of 8 consecutive
#: samples (runs of 2^11 left the map 16 times sparser and its look-ups 3-4 times slower at 256k particles).
_CHUNK_BITS = 8


@nb.njit(cache=True, inline="always")
def _popcount(w):
    """Set bits of a uint64 (SWAR; LLVM emits the popcnt instruction)."""
    w = w - ((w >> np.uint64(1)) & np.uint64(0x5555555555555555))
    w = (w & np.uint64(0x3333333333333333)) + ((w >> np.uint64(2)) & np.uint64(0x3333333333333333))
    w = (w + (w >> np.uint64(4))) & np.uint64(0x0F0F0F0F0F0F0F0F)
    return np.int64((w * np.uint64(0x0101010101010101)) >> np.uint64(56))


@nb.njit(cache=True)
def _mark_chunks(flat, used):
    """used[run] = 1 for the run of every key (serial: a few ms, and no two threads write one byte)."""
    for i in range(flat.shape[0]):
        used[flat[i] >> _CHUNK_BITS] = 1


@nb.njit(cache=True)
def _set_bits(flat, chunk_id, bitmap):
    """Bit (key mod 2^_CHUNK_BITS) of run chunk_id[key >> _CHUNK_BITS]'s words, for every key (serial:
    threads would share words)."""
    for i in range(flat.shape[0]):
        key = flat[i]
        bit = chunk_id[key >> _CHUNK_BITS] * (1 << _CHUNK_BITS) + (key & ((1 << _CHUNK_BITS) - 1))
        bitmap[bit >> 6] |= np.uint64(1) << np.uint64(bit & 63)


@nb.njit(cache=True, inline="always")
def _key_rank(key, chunk_id, bitmap, wstart):
    bit = chunk_id[key >> _CHUNK_BITS] * (1 << _CHUNK_BITS) + (key & ((1 << _CHUNK_BITS) - 1))
    w = bit >> 6
    below = (np.uint64(1) << np.uint64(bit & 63)) - np.uint64(1)
    return wstart[w] + _popcount(bitmap[w] & below)


@nb.njit(cache=True, nogil=True)
def _key_ranks(beg, end, flat, chunk_id, bitmap, wstart, inv):
    for i in range(beg, end):  # of flat.shape[0], in chunks (for_chunks)
        inv[i] = _key_rank(flat[i], chunk_id, bitmap, wstart)


@nb.njit(cache=True)
def _word_starts(bitmap, wstart):
    """wstart[w] = set bits in the words before w; returns the total."""
    n = 0
    for w in range(bitmap.shape[0]):
        wstart[w] = n
        n += _popcount(bitmap[w])
    return n


@nb.njit(cache=True)
def first_indices(inv, m):
    """The first index i of every value of inv (values in [0, m)); -1 for a value that does not occur."""
    first = np.full(m, -1, dtype=np.int64)
    for i in range(inv.shape[0]):
        if first[inv[i]] < 0:
            first[inv[i]] = i
    return first


def sorted_ranks(flat):
    """np.unique(flat, return_index=True, return_inverse=True) without its sort, for int64 values
    >= 0 spanning at most a few times their count (a grid's samples, or keys: samples times 32).

    A bit map of the distinct values, kept only for the runs of 2^_CHUNK_BITS values that hold
    one (a mark per run, in value order), whose prefix counts of set bits are every value's rank
    among the distinct ones, in ascending order: no hash table and no sort.

    Returns
    -------
    first : ndarray int64, shape (m,)
        Index of the first occurrence of every distinct value, in ascending order of the values.
    inv : ndarray int64, shape (n,)
        The rank of every value (flat = flat[first][inv]).
    """
    n = flat.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    used = np.zeros((int(flat.max()) >> _CHUNK_BITS) + 1, dtype=np.uint8)
    _mark_chunks(flat, used)
    chunk_id = np.cumsum(used, dtype=np.int64) - 1
    n_chunks = int(chunk_id[-1]) + 1
    bitmap = np.zeros(n_chunks << (_CHUNK_BITS - 6), dtype=np.uint64)
    _set_bits(flat, chunk_id, bitmap)
    wstart = np.empty(bitmap.shape[0], dtype=np.int64)
    m = _word_starts(bitmap, wstart)
    inv = np.empty(n, dtype=np.int64)
    for_chunks(_key_ranks, n, flat, chunk_id, bitmap, wstart, inv, grain=GRAIN_ELEMENTS)
    return first_indices(inv, m), inv


def ranks_apply(flat) -> bool:
    """Whether :func:`sorted_ranks` takes ``flat`` (int64, >= 0, its range at most 4 times its count in runs)."""
    return flat.size > 0 and int(flat.min()) >= 0 and int(flat.max()) >> _CHUNK_BITS <= 4 * flat.size


def _chunked_unique(flat, coords):
    """:func:`_unique_keys` by :func:`sorted_ranks` (a contour's keys)."""
    first, inv = sorted_ranks(flat)
    vertices = np.empty((first.shape[0], 3))
    for_chunks(_weld_vertices, first.shape[0], first, coords, vertices, grain=GRAIN_ELEMENTS)
    return flat[first], vertices, inv


def _unique_keys(flat, coords):
    """np.unique(flat, return_index=True, return_inverse=True) and the vertices at the first
    occurrences: hash tables in flat order (one per thread), then a sort of the distinct keys only."""
    n = flat.shape[0]
    n_parts = max(1, min(nb.get_num_threads(), 64))
    # A closed mesh has about n / 6 distinct keys: tables of n / 3 to 2 n / 3 slots in all, filled
    # to at most 3/4 (larger ones when one fills up: any number of keys).
    bits = max(4, int(np.ceil(np.log2(max(n // (3 * n_parts), 1)))))
    prov = np.empty(n, dtype=np.int64)
    counts = np.zeros(n_parts, dtype=np.int64)
    while True:
        slots = np.empty((n_parts, 1 << bits, 2), dtype=np.int64)
        slots[:, :, 1] = -1
        first = np.empty((n_parts, min(n, (3 << bits) // 4)), dtype=np.int64)
        for_chunks(_first_ids, n_parts, flat, n_parts, bits, slots, prov, first, counts)
        if (counts >= 0).all():
            break
        bits += 2
    del slots
    offs = np.zeros(n_parts + 1, dtype=np.int64)
    np.cumsum(counts, out=offs[1:])
    first = np.concatenate([first[p, :counts[p]] for p in range(n_parts)])
    m = first.shape[0]
    uniq = flat[first]
    order = np.argsort(uniq)  # distinct keys: any sort gives the same order
    rank = np.empty(m, dtype=np.int64)
    rank[order] = np.arange(m, dtype=np.int64)
    first = first[order]
    inv = np.empty(n, dtype=np.int64)
    vertices = np.empty((m, 3))
    for_chunks(_weld_inverse, n, flat, n_parts, offs, prov, rank, inv, grain=GRAIN_ELEMENTS)
    for_chunks(_weld_vertices, m, first, coords, vertices, grain=GRAIN_ELEMENTS)
    return uniq[order], vertices, inv


def weld(keys, coords, *, return_keys: bool = False):
    """Vertices (one per distinct key, at its first occurrence) and faces indexing them.

    Returns
    -------
    vertices : ndarray float64, shape (m, 3) [m]; faces : ndarray int64, shape (T, 3);
    and with ``return_keys`` the key of every vertex, int64 shape (m,) (ascending).
    """
    flat = np.ascontiguousarray(keys, dtype=np.int64).reshape(-1)
    if flat.size == 0:
        empty = (np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64))
        return empty + (np.zeros(0, dtype=np.int64),) if return_keys else empty
    coords = np.ascontiguousarray(coords, dtype=np.float64).reshape(-1, 3)
    if ranks_apply(flat):
        # A contour's keys (a grid's samples times 32): the bit map is a few bytes per key.
        uniq, vertices, inv = _chunked_unique(flat, coords)
    else:
        uniq, vertices, inv = _unique_keys(flat, coords)
    out = vertices, inv.reshape(-1, 3)
    return out + (uniq,) if return_keys else out


def edge_samples(vertex_keys, shape):
    """The two grid samples of every edge point (-1 for face and tet points).

    Parameters
    ----------
    vertex_keys : ndarray int64, shape (m,)
        Keys from :func:`weld`.
    shape : tuple of 3 int
        The grid's samples per axis.

    Returns
    -------
    lo, hi : ndarray int64, shape (m,): flat sample indices (C order) of the edge's ends.
    """
    keys = np.ascontiguousarray(vertex_keys, dtype=np.int64)
    lo = np.empty(keys.shape[0], dtype=np.int64)
    hi = np.empty(keys.shape[0], dtype=np.int64)
    for_chunks(_edge_samples, len(keys), keys, int(shape[1]), int(shape[2]), lo, hi, grain=GRAIN_ELEMENTS)
    return lo, hi


@nb.njit(cache=True, nogil=True)
def _edge_samples(beg, end, keys, n1, n2, lo, hi):
    for v in range(beg, end):  # of keys.shape[0], in chunks (for_chunks)
        code = keys[v] % KEY_STRIDE
        if code < _CODE_FACE:
            bits = code + 1
            lo[v] = keys[v] // KEY_STRIDE
            hi[v] = lo[v] + (bits & 1) * (n1 * n2) + ((bits >> 1) & 1) * n2 + ((bits >> 2) & 1)
        else:
            lo[v] = -1
            hi[v] = -1


@nb.njit(cache=True, nogil=True)
def _edge_vectors(beg, end, lo, hi, n1, n2, origin, s, start, edge):
    """start = origin + (i, j, k) of lo * s, edge = (ijk of hi - ijk of lo) * s, in numpy's order
    of operations (sample 0 for face and tet points, lo = -1)."""
    for v in range(beg, end):  # of lo.shape[0], in chunks (for_chunks)
        a = lo[v] if lo[v] >= 0 else 0
        b = hi[v] if lo[v] >= 0 else 0
        ia = (a // (n1 * n2), (a // n2) % n1, a % n2)
        ib = (b // (n1 * n2), (b // n2) % n1, b % n2)
        for c in range(3):
            start[v, c] = origin[c] + ia[c] * s
            edge[v, c] = (ib[c] - ia[c]) * s


def edge_geometry(vertex_keys, grid):
    """Every edge point's two samples and its edge in space.

    Parameters
    ----------
    vertex_keys : ndarray int64, shape (m,)
        Keys from :func:`weld`.
    grid : mpfluids.grid.Grid
        The grid that was contoured.

    Returns
    -------
    lo, hi : ndarray int64, shape (m,)
        :func:`edge_samples` (-1 for face and tet points).
    start, edge : ndarray float64, shape (m, 3) [m]
        The lower sample's position and the vector to the upper one (sample 0 and a zero
        vector for face and tet points).
    """
    lo, hi = edge_samples(vertex_keys, grid.shape)
    start = np.empty((lo.shape[0], 3))
    edge = np.empty((lo.shape[0], 3))
    for_chunks(_edge_vectors, len(lo), lo, hi, int(grid.shape[1]), int(grid.shape[2]), np.asarray(grid.origin,
               dtype=np.float64),
                  float(grid.spacing), start, edge, grain=GRAIN_ELEMENTS)
    return lo, hi, start, edge


#: Edge parameters a constrained vertex keeps clear of either end sample (fraction of the edge):
#: no two vertices near one sample coincide, so no triangle degenerates.
EDGE_MARGIN = 0.02


#: Largest change of an edge parameter in one move: an edge nearly tangent to the surface
#: would need a long slide for a small move along the normal.
EDGE_STEP = 0.5


@nb.njit(cache=True, inline="always")
def _dot(a, b, v):
    """Row v of a dotted with row v of b (both (m, 3))."""
    return a[v, 0] * b[v, 0] + a[v, 1] * b[v, 1] + a[v, 2] * b[v, 2]


@nb.njit(cache=True, inline="always")
def _parameter(x, start, edge, v):
    """Edge parameter of point v (0 at its edge's start, 1 at its end)."""
    return ((x[v, 0] - start[v, 0]) * edge[v, 0] + (x[v, 1] - start[v, 1]) * edge[v, 1]
            + (x[v, 2] - start[v, 2]) * edge[v, 2]) / _dot(edge, edge, v)


@nb.njit(cache=True, nogil=True)
def _along_edges(beg, end, x, disp, start, edge, lo_t, hi_t, on_edge):
    """Move each edge point along its edge so that it goes disp[v] along disp[v]'s direction
    (as far as the edge's slope and ends allow)."""
    for v in range(beg, end):  # of x.shape[0], in chunks (for_chunks)
        if not on_edge[v]:
            continue
        de = _dot(disp, edge, v)
        dd = _dot(disp, disp, v)
        t = _parameter(x, start, edge, v)
        if de != 0.0:
            t += min(EDGE_STEP, max(-EDGE_STEP, dd / de))
        t = min(hi_t, max(lo_t, t))
        for c in range(3):
            x[v, c] = start[v, c] + t * edge[v, c]


@nb.njit(cache=True, nogil=True)
def _onto_planes(beg, end, x, target, normal, start, edge, lo_t, hi_t, on_edge, min_cos):
    """Move each edge point to where its edge meets the plane through target[v] normal to
    normal[v]; an edge within acos(min_cos) of parallel to the plane keeps its point."""
    for v in range(beg, end):  # of x.shape[0], in chunks (for_chunks)
        if not on_edge[v]:
            continue
        en = _dot(edge, normal, v)
        if en * en <= min_cos * min_cos * _dot(edge, edge, v) * _dot(normal, normal, v):
            continue
        t = ((target[v, 0] - start[v, 0]) * normal[v, 0] + (target[v, 1] - start[v, 1]) * normal[v, 1]
             + (target[v, 2] - start[v, 2]) * normal[v, 2]) / en
        t = min(hi_t, max(lo_t, t))
        for c in range(3):
            x[v, c] = start[v, c] + t * edge[v, c]


#: Edge-parameter distance from a margin within which :meth:`GridConstraints.settle` puts a point on it.
SETTLE = 1e-3


@nb.njit(cache=True, nogil=True)
def _settle(beg, end, x, start, edge, lo_t, hi_t, on_edge, tol):
    for v in range(beg, end):  # of x.shape[0], in chunks (for_chunks)
        if not on_edge[v]:
            continue
        t = _parameter(x, start, edge, v)
        if t < lo_t + tol:
            t = lo_t
        elif t > hi_t - tol:
            t = hi_t
        else:
            continue
        for c in range(3):
            x[v, c] = start[v, c] + t * edge[v, c]


#: An edge meeting a surface at less than this angle's complement (cos 78 deg = 0.2) is too
#: close to tangent for :meth:`GridConstraints.onto_surface` to place its point on it.
ONTO_MIN_COS = 0.2


@dataclass
class GridConstraints:
    """Where each vertex of a multi-label contour may go without changing what it separates.

    An edge point stays on its grid edge, strictly between the two samples whose labels it
    separates; a face point is the mean of its face's three edge points, a tet point the
    mean of its four face points (as the contouring placed them). Every triangle then stays
    inside its tetrahedron and every sample keeps its side: the mesh still separates
    exactly the samples' labels, so smoothing can neither fold a thin sheet through itself
    nor push a surface past a sample (which is what made the unconstrained smoothing's
    meshes self-intersect). Triple lines move too: their face points follow the edge points
    (holding those at the contour left a staircase one cell high where an interface meets
    the free surface; no frame measured folds with them free).

    Attributes
    ----------
    start, edge : ndarray float64, shape (m, 3) [m]
        An edge point's lower sample and the edge vector to the upper one (unused rows for
        face and tet points).
    on_edge : ndarray bool, shape (m,)
    face_points : ndarray int64, shape (f,); face_edges : ndarray int64, shape (f, 3)
    tet_points : ndarray int64, shape (q,); tet_faces : ndarray int64, shape (q, 4)
    """

    start: np.ndarray
    edge: np.ndarray
    on_edge: np.ndarray
    face_points: np.ndarray
    face_edges: np.ndarray
    tet_points: np.ndarray
    tet_faces: np.ndarray

    def move(self, x, disp) -> None:
        """Move the vertices of ``x`` (in place) by ``disp`` (float64, shape (m, 3) [m], along the
        surface normal) as far as allowed: each edge point slides along its edge until it has
        gone |disp| in disp's direction (an edge at angle a to the normal slides |disp| / cos a),
        so that a uniform offset of a surface stays uniform where the edges are oblique."""
        for_chunks(_along_edges, len(x), x, disp, self.start, self.edge, EDGE_MARGIN, 1.0 - EDGE_MARGIN,
                   self.on_edge, grain=GRAIN_ELEMENTS)
        self._dependants(x)

    def onto_surface(self, x, surface, normals) -> None:
        """Move every edge point of ``x`` (in place) to where its edge meets the tangent plane of
        another surface with the same vertices (``surface``, float64 (m, 3) [m], and its vertex
        normals), as far as its edge allows: the grid-kept mesh nearest to that surface."""
        for_chunks(_onto_planes, len(x), x, np.ascontiguousarray(surface, dtype=np.float64),
                     np.ascontiguousarray(normals, dtype=np.float64), self.start, self.edge, EDGE_MARGIN,
                     1.0 - EDGE_MARGIN, self.on_edge, ONTO_MIN_COS, grain=GRAIN_ELEMENTS)
        self._dependants(x)

    def settle(self, x) -> None:
        """Put every edge point within ``SETTLE`` (of its edge) of a margin exactly on it (in place).

        The last volume rounds nudge points held at a margin by rounding-size steps; faces of
        such points in one grid plane are then a hair off coplanar, where mesh checkers'
        intersection tests (MeshLab's too) decide on rounding. Settled, they are coplanar."""
        for_chunks(_settle, len(x), x, self.start, self.edge, EDGE_MARGIN, 1.0 - EDGE_MARGIN, self.on_edge, SETTLE,
                   grain=GRAIN_ELEMENTS)
        self._dependants(x)

    def _dependants(self, x):
        x[self.face_points] = x[self.face_edges].mean(axis=1)
        x[self.tet_points] = x[self.tet_faces].mean(axis=1)


def grid_constraints(vertices, vertex_keys, grid) -> GridConstraints:
    """The :class:`GridConstraints` of a welded multi-label contour.

    Parameters
    ----------
    vertices : ndarray float64, shape (m, 3) [m]
        The contour's vertices from :func:`weld`.
    vertex_keys : ndarray int64, shape (m,)
        Their keys (ascending).
    grid : mpfluids.grid.Grid
        The grid that was contoured.
    """
    keys = np.asarray(vertex_keys, dtype=np.int64)
    code = keys % KEY_STRIDE
    base = keys // KEY_STRIDE
    n1, n2 = int(grid.shape[1]), int(grid.shape[2])

    def step(bits):
        bits = np.asarray(bits, dtype=np.int64)
        return (bits & 1) * (n1 * n2) + ((bits >> 1) & 1) * n2 + ((bits >> 2) & 1)

    def lookup(wanted):
        at = np.searchsorted(keys, wanted)
        if wanted.size and not np.array_equal(keys[np.minimum(at, keys.size - 1)], wanted):
            raise ValueError("vertex_keys are not those of one welded contour (a face or tet point lacks its edges)")
        return at

    lo, _, start, edge = edge_geometry(keys, grid)
    on_edge = lo >= 0
    # A face of type (s1, s2) has the corners base, base + s1, base + s1 + s2 (bit masks).
    face = np.flatnonzero((code >= _CODE_FACE) & (code < _CODE_TET))
    types = np.array(_FACE_TYPES, dtype=np.int64)[code[face] - _CODE_FACE]
    s1, s2, fb = types[:, 0], types[:, 1], base[face]
    face_edges = lookup(np.stack([fb * KEY_STRIDE + (s1 - 1), (fb + step(s1)) * KEY_STRIDE + (s2 - 1),
                                  fb * KEY_STRIDE + ((s1 | s2) - 1)], axis=1))
    tet = np.flatnonzero(code >= _CODE_TET)
    tt = code[tet] - _CODE_TET
    tet_faces = lookup((base[tet, None] + step(_FACE_BASE[tt])) * KEY_STRIDE + _FACE_CODE[tt])
    face_edges = face_edges.reshape(-1, 3)
    return GridConstraints(start, edge, on_edge, face, face_edges, tet, tet_faces.reshape(-1, 4))


#: Samples joined by an edge of the Kuhn tetrahedra (offsets c and -c, c in {0, 1}^3):
#: the connectivity of a label's region as the contouring sees it.
KUHN_CONNECTIVITY = np.zeros((3, 3, 3), dtype=bool)
for _c in range(8):
    _o = np.array([_c & 1, (_c >> 1) & 1, (_c >> 2) & 1])
    KUHN_CONNECTIVITY[tuple(1 + _o)] = KUHN_CONNECTIVITY[tuple(1 - _o)] = True
del _c, _o
