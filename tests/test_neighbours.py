"""Cell-list neighbour search against a brute-force O(n^2) twin."""

import numpy as np
import pytest

from mpfluids import neighbours
from mpfluids.neighbours import CellGrid, assign_cells, counting_sort, nearest_points, neighbour_pairs


def brute_force(points, radius):
    d = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=-1)
    return [set(np.nonzero(d[i] <= radius)[0].tolist()) for i in range(len(points))]


@pytest.mark.parametrize("n, radius, spread", [(1500, 0.1, 1.0), (800, 0.3, 1.0), (600, 0.05, 0.2), (300, 2.0, 1.0)])
def test_equals_brute_force(rng, n, radius, spread):
    pts = rng.random((n, 3)) * spread + rng.normal(size=3) * 10
    offsets, nbrs = neighbour_pairs(pts, radius)
    ref = brute_force(pts, radius)
    got = [set(nbrs[offsets[i]:offsets[i + 1]].tolist()) for i in range(n)]
    assert got == ref


def test_clustered_and_degenerate(rng):
    pts = np.vstack([np.zeros((50, 3)), rng.normal(scale=0.01, size=(100, 3)), [[5.0, 5.0, 5.0]]])
    offsets, nbrs = neighbour_pairs(pts, 0.02)
    ref = brute_force(pts, 0.02)
    assert [set(nbrs[offsets[i]:offsets[i + 1]].tolist()) for i in range(len(pts))] == ref
    o1, n1 = neighbour_pairs(np.zeros((1, 3)), 1.0)
    assert n1.tolist() == [0]


def test_counting_sort_is_stable_and_groups_cells(rng):
    pts = rng.random((5000, 3))
    grid = CellGrid.covering(np.zeros(3), np.ones(3), 0.1)
    cells = assign_cells(pts, grid)
    order, start = counting_sort(cells, grid)
    assert np.array_equal(order, np.argsort(cells, kind="stable"))
    sorted_cells = cells[order]
    for c in np.unique(cells)[:50]:
        assert np.all(sorted_cells[start[c]:start[c + 1]] == c)
    assert start[-1] == len(pts)


def test_rejects_bad_input():
    with pytest.raises(ValueError, match="shape"):
        neighbour_pairs(np.zeros((4, 2)), 1.0)
    with pytest.raises(ValueError, match="radius"):
        neighbour_pairs(np.zeros((4, 3)), -1.0)


def _nearest_brute_force(points, queries):
    d2 = ((queries[:, None, :] - points[None, :, :]) ** 2).sum(axis=2)
    return d2.argmin(axis=1), np.sqrt(d2.min(axis=1))  # argmin: the lowest index among ties


@pytest.mark.parametrize("case", ["cloud", "surface", "one point", "far queries", "duplicates"])
@pytest.mark.parametrize("grid_search", [True, False])
def test_nearest_points_equal_brute_force(rng, case, grid_search, monkeypatch):
    # Either path for every case: the shells (however far) or the k-d tree of far queries.
    monkeypatch.setattr(neighbours, "_MAX_CELL_VISITS", 1e15 if grid_search else 0)
    if case == "surface":  # a mesh's vertices: a sphere's surface, queries near it and inside
        u = rng.normal(size=(3000, 3))
        points = 1.5 * u / np.linalg.norm(u, axis=1, keepdims=True)
        queries = points[:400] * rng.uniform(0.0, 1.1, size=(400, 1))
    elif case == "one point":
        points, queries = np.array([[0.5, -1.0, 2.0]]), rng.normal(size=(50, 3))
    elif case == "duplicates":  # every point twice: ties go to the lower index
        base = rng.integers(0, 4, size=(300, 3)) * 0.25
        points, queries = np.concatenate([base, base]), rng.integers(0, 4, size=(200, 3)) * 0.25 + 0.01
    else:
        points = rng.uniform(0, [3.0, 2.0, 1.0], size=(2000, 3))
        queries = rng.uniform(-1, 4, size=(500, 3)) * (3.0 if case == "far queries" else 1.0)
    index, distance = nearest_points(points, queries)
    want_index, want_distance = _nearest_brute_force(points, queries)
    np.testing.assert_allclose(distance, want_distance, rtol=0, atol=1e-12)
    if grid_search:
        np.testing.assert_array_equal(index, want_index)
    np.testing.assert_allclose(np.linalg.norm(points[index] - queries, axis=1), want_distance, rtol=0, atol=1e-12)


def test_nearest_points_rejects_bad_input():
    with pytest.raises(ValueError, match="points must have shape"):
        nearest_points(np.zeros((0, 3)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="queries must have shape"):
        nearest_points(np.zeros((4, 3)), np.zeros((2, 2)))
    index, distance = nearest_points(np.zeros((4, 3)), np.zeros((0, 3)))
    assert index.shape == distance.shape == (0,)
