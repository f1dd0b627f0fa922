"""Junction steps of partition's smoothing (``smooth_partition(junction_steps=...)``), against a
slow, obviously correct twin on a hand-built union mesh: a free surface z = 0 over two phases
(x < 0: phase 0, x > 0: phase 1) and their interface x = 0 below it, meeting along a triple
line bowed out of the interface's plane."""

import numpy as np

from mpfluids.surface.methods.partition.smoothing import junction_vertices, smooth_partition

AIR = 2
NY = 7


def _t_mesh():
    verts, index = [], {}

    def vid(p):
        if p not in index:
            index[p] = len(verts)
            verts.append(p)
        return index[p]

    faces, pairs = [], []

    def quads(points, pair):
        for (a, b), (c, d) in points:
            for tri in ((a, b, d), (a, d, c)):
                faces.append([vid(p) for p in tri])
                pairs.append(pair)

    for x0, pair in ((-2, (0, AIR)), (-1, (0, AIR)), (0, (1, AIR)), (1, (1, AIR))):
        quads([(((x0, y, 0), (x0 + 1, y, 0)), ((x0, y + 1, 0), (x0 + 1, y + 1, 0))) for y in range(NY - 1)], pair)
    for z0 in (-2, -1):
        quads([(((0, y, z0), (0, y, z0 + 1)), ((0, y + 1, z0), (0, y + 1, z0 + 1))) for y in range(NY - 1)], (0, 1))
    x = np.array(verts, dtype=np.float64)
    line = np.array([index[(0, y, 0)] for y in range(NY)])
    x[line, 0] += 0.3 * np.sin(np.pi * np.arange(NY) / (NY - 1))  # the bow
    return x, np.array(faces, dtype=np.int64), np.array(pairs, dtype=np.int64), line


def _twin(x, faces, pairs, iterations, weight, junction_steps):
    """Umbrella steps over the neighbours whose label sets hold the vertex's own, then the junction
    vertices (three labels or more) alone, in plain Python."""
    labels = [set() for _ in range(len(x))]
    for f, p in zip(faces, pairs):
        for v in f:
            labels[v] |= set(p.tolist())
    ring = [set() for _ in range(len(x))]
    for f in faces:
        for v in f:
            ring[v] |= {u for u in f if u != v and labels[u] >= labels[v]}
    junctions = [v for v in range(len(x)) if len(labels[v]) >= 3]

    def step(x, which):
        y = x.copy()
        for v in which:
            if ring[v]:
                y[v] = x[v] + weight * (np.mean([x[u] for u in sorted(ring[v])], axis=0) - x[v])
        return y

    for _ in range(iterations):
        x = step(x, range(len(x)))
        for _ in range(junction_steps):
            x = step(x, junctions)
    return x, junctions


def test_junction_vertices_are_the_triple_line():
    x, faces, pairs, line = _t_mesh()
    assert junction_vertices(faces, pairs, len(x)).tolist() == sorted(line.tolist())


def test_junction_steps_match_the_twin_and_straighten_the_line():
    x, faces, pairs, line = _t_mesh()
    for steps in (0, 3):
        got = smooth_partition(x, faces, pairs, 2, iterations=2, weight=0.5, volume_rounds=0, junction_steps=steps)
        want, junctions = _twin(x, faces, pairs, 2, 0.5, steps)
        assert sorted(junctions) == sorted(line.tolist())
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    plain = smooth_partition(x, faces, pairs, 2, iterations=2, weight=0.5, volume_rounds=0)
    lined = smooth_partition(x, faces, pairs, 2, iterations=2, weight=0.5, volume_rounds=0, junction_steps=3)
    # The line stays on the free surface (it moves along itself), and straighter than without the steps.
    assert np.all(lined[line, 2] == 0.0)
    bow = {name: np.ptp(m[line, 0]) for name, m in (("plain", plain), ("lined", lined))}
    assert bow["lined"] < 0.7 * bow["plain"] < 0.7 * 0.3, bow
