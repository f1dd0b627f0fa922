"""Verlet lists (mpfluids.sph.verlet): every pair within h is found until a rebuild is due, and rebuilds come when due."""

import numpy as np

from mpfluids.neighbours import neighbour_pairs
from mpfluids.scene import scene_from_dict
from mpfluids.sph.density import densities_both
from mpfluids.sph.simulate import Simulator
from mpfluids.sph.verlet import SKIN


def two_block_scene():
    return scene_from_dict({
        "particle_diameter": 0.05,
        "container": {"shape": "box", "min": [0, 0, 0], "max": [1.2, 0.4, 0.8]},
        "phases": [{"name": "light", "rest_density": 200.0}, {"name": "heavy", "rest_density": 1000.0}],
        "fluid": [{"phase": "heavy", "shape": "box", "min": [0, 0, 0], "max": [0.4, 0.4, 0.5]},
                  {"phase": "light", "shape": "box", "min": [0.8, 0, 0], "max": [1.2, 0.4, 0.5]}],
        "physics": {"gravity": [0, 0, -9.81], "speed_of_sound": 30.0, "interfacial_tension": 0.1},
        "time": {"end": 1.0, "frame_interval": 0.1},
    }, source="verlet")


def test_lists_hold_every_neighbour_and_the_densities_of_a_fresh_search():
    sim = Simulator(two_block_scene())
    for _ in range(60):  # the blocks slump: particles move, the lists are rebuilt now and then
        sim.step()
    sim.prepare()
    assert sim.stats.list_builds >= 2
    n, x = sim.n, sim.x[:sim.n]
    offsets, nbrs = neighbour_pairs(x, sim.h * (1 - 1e-12))  # r < h (W(h) = 0)
    counts = sim._nbr_count[:n]
    assert np.array_equal(np.diff(offsets), counts)
    for i in range(n):
        assert set(nbrs[offsets[i]:offsets[i + 1]].tolist()) == set(sim._nbr[i, :counts[i]].tolist())
    # The same densities as a sort and cell search of these positions from scratch.
    b = sim.boundary
    modified, _ = densities_both(x, sim.phase[:n], sim.rest_density, particle_diameter=sim.d, support_radius=sim.h,
                                 boundary_positions=b.positions, boundary_volumes=b.volumes)
    np.testing.assert_allclose(sim.density[:n], modified, rtol=1e-12)


def test_a_rebuild_comes_when_a_particle_moved_half_the_skin():
    sim = Simulator(two_block_scene())
    sim.prepare()
    builds = sim.stats.list_builds
    half_skin = 0.5 * SKIN * sim.h
    sim.x[5, 0] += 0.9 * half_skin
    sim.prepare()
    assert sim.stats.list_builds == builds  # still valid
    sim.x[5, 0] += 0.2 * half_skin
    sim.prepare()
    assert sim.stats.list_builds == builds + 1
    sim.prepare(rebuild=True)
    assert sim.stats.list_builds == builds + 2


def test_blocked_candidate_search_equals_its_cell_by_cell_twin():
    """The gathered-block search gives the naive search's lists exactly, also when its buffers must widen."""
    from mpfluids.neighbours import CellGrid, assign_cells, counting_sort
    from mpfluids.sph import verlet

    rng = np.random.default_rng(7)
    # A uniform cloud with a dense clump (more points per block than the first buffers hold).
    x = np.vstack([rng.uniform(0, 1.0, (4000, 3)), rng.normal(0.5, 0.01, (600, 3))])
    radius = 0.07
    grid = CellGrid.covering(x.min(axis=0), x.max(axis=0), radius / verlet.REACH)
    order, cell_start = counting_sort(assign_cells(x, grid), grid)
    xs = np.ascontiguousarray(x[order])
    n = len(xs)
    lists = verlet.CandidateLists(n, 8)
    lists._gather_buffers(64)  # forces both widenings: buffers and list width
    empty_boundary = np.zeros((0, 3))
    bcs = np.zeros(grid.n_cells + 1, np.int64)
    lists.build(n, xs, cell_start, grid, empty_boundary, bcs, verlet.boundary_near(bcs, grid), radius)
    ref = np.zeros((n, lists.fluid.shape[1]), np.int32)
    ref_count = np.zeros(n, np.int32)
    verlet._fluid_candidates_naive(n, xs, cell_start, grid.origin, 1.0 / grid.cell_size, grid.dims, radius,
                                   ref, ref_count)
    assert ref_count.max() > 8 and lists._gathered_j.shape[1] > 64
    np.testing.assert_array_equal(lists.fluid_count[:n], ref_count)
    for i in range(n):
        np.testing.assert_array_equal(lists.fluid[i, :ref_count[i]], ref[i, :ref_count[i]])
    # and the naive search is right: every point within the radius, by brute force
    for i in range(0, n, 37):
        inside = np.flatnonzero(((xs - xs[i]) ** 2).sum(axis=1) < radius * radius)
        np.testing.assert_array_equal(np.sort(ref[i, :ref_count[i]]), inside)
