"""Cell-list neighbour search against a brute-force O(n^2) twin."""

import numpy as np
import pytest

from mpfluids.neighbors import CellGrid, assign_cells, counting_sort, neighbor_pairs


def brute_force(points, radius):
    d = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=-1)
    return [set(np.nonzero(d[i] <= radius)[0].tolist()) for i in range(len(points))]


@pytest.mark.parametrize("n, radius, spread", [(1500, 0.1, 1.0), (800, 0.3, 1.0), (600, 0.05, 0.2), (300, 2.0, 1.0)])
def test_equals_brute_force(rng, n, radius, spread):
    pts = rng.random((n, 3)) * spread + rng.normal(size=3) * 10
    offsets, nbrs = neighbor_pairs(pts, radius)
    ref = brute_force(pts, radius)
    got = [set(nbrs[offsets[i]:offsets[i + 1]].tolist()) for i in range(n)]
    assert got == ref


def test_clustered_and_degenerate(rng):
    pts = np.vstack([np.zeros((50, 3)), rng.normal(scale=0.01, size=(100, 3)), [[5.0, 5.0, 5.0]]])
    offsets, nbrs = neighbor_pairs(pts, 0.02)
    ref = brute_force(pts, 0.02)
    assert [set(nbrs[offsets[i]:offsets[i + 1]].tolist()) for i in range(len(pts))] == ref
    o1, n1 = neighbor_pairs(np.zeros((1, 3)), 1.0)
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
        neighbor_pairs(np.zeros((4, 2)), 1.0)
    with pytest.raises(ValueError, match="radius"):
        neighbor_pairs(np.zeros((4, 3)), -1.0)
