"""Marching-cubes case tables, generated here by tracing the iso-contour on the cube's faces.

Corners are numbered ``c = dx + 2 dy + 4 dz`` (``dx, dy, dz`` in {0, 1}); a corner is
*inside* when its value is > 0, and bit ``c`` of the case index is set for every inside
corner. Edge ``e = 4 a + n`` runs along axis ``a`` from the ``n``-th corner (ascending)
whose bit ``a`` is 0 to that corner plus the unit step along ``a``.

For every one of the 256 cases the table is built without any hand-written list:

1. On each of the six faces, walked counter-clockwise as seen from outside the cube, an
   edge going from an outside to an inside corner is an *entry*, one going from inside
   to outside an *exit*. Every entry is joined to the next exit along the walk: the
   segment cuts off one run of inside corners. On an ambiguous face (inside corners on
   one diagonal only) this separates the two inside corners. The rule depends only on
   the signs of the face's four corners, so the two cells that share a face draw the
   same segments there (in opposite directions, as each walks the face from its own
   outside): the surface is closed across cells and consistently oriented.
2. Each crossing edge starts one segment (on one of its two faces) and ends one (on the
   other), so the segments link up into closed loops; each loop is triangulated as a fan
   from the first of its edges whose diagonals join edges that share no cube face (a
   diagonal within one face could be drawn again, in the same direction, by the cell on the
   other side: the fan's interior edges must belong to this cell alone).

Walking a loop keeps the inside corners on the right as seen from outside the cube, so
the fan's triangles ``(e0, e1, e2)`` have ``cross(v1 - v0, v2 - v0)`` pointing from
inside to outside (checked by the tests on analytic shapes).
"""

from __future__ import annotations

import numpy as np

__all__ = ["EDGE_CORNERS", "EDGE_AXIS", "EDGE_ORIGIN", "TRI_COUNT", "TRI_EDGES", "MAX_TRIS", "build_tables"]


def _corner(d):
    return d[0] + 2 * d[1] + 4 * d[2]


def _edges():
    corners, axis = [], []
    for a in range(3):
        lows = [c for c in range(8) if not (c >> a) & 1]
        for c0 in lows:
            corners.append((c0, c0 | (1 << a)))
            axis.append(a)
    return np.array(corners, dtype=np.int64), np.array(axis, dtype=np.int64)


def _faces():
    """The 6 faces as 4 corners in counter-clockwise order seen from outside the cube."""
    faces = []
    for a in range(3):
        u, v = (a + 1) % 3, (a + 2) % 3  # e_u x e_v = e_a
        for side in (0, 1):
            ring = [(0, 0), (1, 0), (1, 1), (0, 1)]
            if side == 0:  # outward normal -e_a: the ring seen from -e_a runs the other way
                ring = ring[::-1]
            cs = []
            for (pu, pv) in ring:
                d = [0, 0, 0]
                d[a], d[u], d[v] = side, pu, pv
                cs.append(_corner(d))
            faces.append(cs)
    return faces


def build_tables():
    """(tri_count[256], tri_edges[256, MAX_TRIS, 3]) of the face-tracing rule above."""
    edge_corners, _ = _edges()
    edge_of = {}
    for e, (c0, c1) in enumerate(edge_corners):
        edge_of[(int(c0), int(c1))] = e
        edge_of[(int(c1), int(c0))] = e
    faces = _faces()
    # The faces each edge lies on: a diagonal of a loop between two edges of one face could
    # be drawn again by the cell on the other side of that face, so the fan avoids them.
    edge_faces = [frozenset(f for f, ring in enumerate(faces) if int(c0) in ring and int(c1) in ring)
                  for (c0, c1) in edge_corners]
    tris_all = []
    for case in range(256):
        inside = [(case >> c) & 1 for c in range(8)]
        nxt = {}
        for ring in faces:
            walk = [(ring[i], ring[(i + 1) % 4]) for i in range(4)]
            kinds = []
            for (p, q) in walk:
                if not inside[p] and inside[q]:
                    kinds.append("in")
                elif inside[p] and not inside[q]:
                    kinds.append("out")
                else:
                    kinds.append(None)
            for i in range(4):
                if kinds[i] != "in":
                    continue
                for step in range(1, 4):
                    jj = (i + step) % 4
                    if kinds[jj] == "out":
                        a = edge_of[walk[i]]
                        b = edge_of[walk[jj]]
                        assert a not in nxt
                        nxt[a] = b
                        break
        tris = []
        seen = set()
        for start in sorted(nxt):
            if start in seen:
                continue
            loop = [start]
            seen.add(start)
            e = nxt[start]
            while e != start:
                loop.append(e)
                seen.add(e)
                e = nxt[e]
            assert len(loop) >= 3
            m = len(loop)
            for r in range(m):  # the first fan apex whose diagonals join edges on no common face
                fan = loop[r:] + loop[:r]
                if all(not (edge_faces[fan[0]] & edge_faces[fan[i]]) for i in range(2, m - 1)):
                    break
            else:  # pragma: no cover - does not happen for the face rule above (tested)
                raise AssertionError(f"case {case}: no fan apex for loop {loop}")
            for i in range(1, m - 1):
                tris.append((fan[0], fan[i], fan[i + 1]))
        tris_all.append(tris)
    max_tris = max(len(t) for t in tris_all)
    count = np.array([len(t) for t in tris_all], dtype=np.int64)
    table = np.full((256, max_tris, 3), -1, dtype=np.int64)
    for case, tris in enumerate(tris_all):
        for i, t in enumerate(tris):
            table[case, i] = t
    return count, table


EDGE_CORNERS, EDGE_AXIS = _edges()
#: Corner offset (dx, dy, dz) of each edge's first corner: the cell that owns the edge.
EDGE_ORIGIN = np.array([[(c >> 0) & 1, (c >> 1) & 1, (c >> 2) & 1] for c in EDGE_CORNERS[:, 0]], dtype=np.int64)
TRI_COUNT, TRI_EDGES = build_tables()
MAX_TRIS = int(TRI_EDGES.shape[1])
