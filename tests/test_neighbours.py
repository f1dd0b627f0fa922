"""Cell-list neighbour searches against brute-force O(n^2) twins."""

import numba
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


@numba.njit
def _gathered(beg, end, xs, cell_start, origin, inv_cell, dims, reach, radius, run_cells, cap, found, counts):
    """The gathered search over [beg, end) of the cell-sorted xs: neighbours' coordinates and r^2, in order."""
    x0 = np.ascontiguousarray(xs[:, 0])
    x1 = np.ascontiguousarray(xs[:, 1])
    x2 = np.ascontiguousarray(xs[:, 2])
    g0, g1, g2 = np.empty(cap), np.empty(cap), np.empty(cap)
    gx = np.empty(cap, dtype=np.int64)
    r2, near, near_r2 = np.empty(cap), np.empty(cap, dtype=np.uint64), np.empty(cap)
    nx, ny = dims[0], dims[1]
    tagged = run_cells > 1
    run_y, run_z, run_lo, run_hi, m = -1, -1, 0, -1, 0
    for i in range(beg, end):
        cx, cy, cz = neighbours.point_cell(x0[i], x1[i], x2[i], origin, inv_cell, dims)
        if cy != run_y or cz != run_z or cx < run_lo or cx > run_hi:
            run_y, run_z, run_lo = cy, cz, cx
            m, run_hi = neighbours.gather_run(x0, x1, x2, cell_start, origin, inv_cell, dims, i, end, cx, cy, cz,
                                              run_cells, reach, radius, g0, g1, g2, gx, tagged)
        k = neighbours.near_in_run(x0[i], x1[i], x2[i], cx, reach, radius, g0, g1, g2, gx, tagged, m, r2, near,
                                   near_r2)
        counts[i] = k
        for t in range(k):
            j = near[t]
            found[i, t, 0], found[i, t, 1], found[i, t, 2], found[i, t, 3] = g0[j], g1[j], g2[j], near_r2[t]


@pytest.mark.parametrize("reach, run_cells", [(2, 1), (2, 8), (1, 3), (3, 2)])
@pytest.mark.parametrize("cloud", ["uniform", "clustered", "sheet and duplicates"])
def test_gathered_search_is_the_row_search(rng, reach, run_cells, cloud):
    """gather_run + near_in_run against a brute-force twin: the neighbours of the cells within
    reach (the row search's), within the radius, in the row search's order (ascending sorted
    index), with the same squared distances; whatever the chunks."""
    radius = 0.2
    if cloud == "uniform":
        x = rng.random((1500, 3)) * [2.0, 1.5, 1.0] + 3.0
    elif cloud == "clustered":
        x = np.vstack([rng.normal(scale=0.03, size=(300, 3)) + rng.random(3) for _ in range(4)] + [rng.random((200, 3))])
    else:
        x = np.vstack([np.c_[rng.random((600, 2)), 0.01 * rng.normal(size=600)], np.repeat(rng.random((30, 3)), 8, 0)])
    grid = CellGrid.covering(x.min(0), x.max(0), radius / reach)
    order, cell_start = counting_sort(assign_cells(x, grid), grid)
    xs = x[order]
    n = len(x)
    cap = neighbours.run_capacity(cell_start, grid, reach=reach, run_cells=run_cells)
    found, counts = np.zeros((n, n, 4)), np.zeros(n, dtype=np.int64)
    bounds = np.unique(np.r_[0, rng.integers(0, n, 5), n])
    for beg, end in zip(bounds[:-1], bounds[1:]):
        _gathered(beg, end, xs, cell_start, grid.origin, 1.0 / grid.cell_size, grid.dims, reach, radius, run_cells,
                  cap, found, counts)
    cell = np.floor((xs - grid.origin) * (1.0 / grid.cell_size)).astype(np.int64)
    d = xs[:, None, :] - xs[None, :, :]
    r2 = d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1] + d[..., 2] * d[..., 2]
    for i in range(n):
        js = np.nonzero((np.abs(cell - cell[i]).max(axis=1) <= reach) & (r2[i] < radius * radius))[0]
        assert counts[i] == len(js)
        assert np.array_equal(found[i, :len(js), :3], xs[js]) and np.array_equal(found[i, :len(js), 3], r2[i, js])


def test_run_capacity_bounds_every_run(rng):
    x = np.vstack([rng.random((400, 3)), np.zeros((50, 3))])
    grid = CellGrid.covering(x.min(0), x.max(0), 0.1)
    _, cell_start = counting_sort(assign_cells(x, grid), grid)
    occ = np.diff(cell_start).reshape(grid.dims[::-1])
    for reach, run_cells in ((2, 1), (2, 8), (1, 40)):
        cap = neighbours.run_capacity(cell_start, grid, reach=reach, run_cells=run_cells)
        w = run_cells + 2 * reach
        most = max(occ[max(z - reach, 0):z + reach + 1, max(y - reach, 0):y + reach + 1, max(c - reach, 0):c + w - reach].sum()
                   for z in range(occ.shape[0]) for y in range(occ.shape[1]) for c in range(occ.shape[2]))
        assert most <= cap <= len(x)
