"""Interface metrics on synthetic grid fields with known gap and overlap volumes."""

import numpy as np
import pytest

from mpfluids.grid import Grid
from mpfluids.metrics.defects import (LABEL_GAP, LABEL_OVERLAP, free_surface_displacement, interface_defects,
                                      phase_colour_fields, phase_volumes, reference_interface_areas, section_labels)
from mpfluids.metrics.smoothness import normal_noise
from mpfluids.surface import Mesh
from mpfluids.surface.marching import march

S = 0.1  # grid spacing [m]
N = 40   # samples per axis: a 4 m box


def grid():
    return Grid(np.zeros(3), S, (N, N, N))


def slab(lo, hi, axis=0):
    """Implicit function positive for lo < coordinate < hi (samples at i * S), others across the grid's core."""
    g = grid()
    c = g.axis(axis)
    inside = np.full(g.shape, -1.0, dtype=np.float32)
    core = [slice(5, N - 5)] * 3
    sel = (c > lo) & (c < hi) & (np.arange(N) >= 5) & (np.arange(N) < N - 5)
    idx = [np.arange(N)[cs] for cs in core]
    idx[axis] = np.nonzero(sel)[0]
    inside[np.ix_(*idx)] = 1.0
    return inside


def fluid():
    return slab(-1.0, 10.0)  # the whole core: samples 5 .. 34 on every axis


def count(lo, hi):
    c = grid().axis(0)
    return int(np.count_nonzero((c > lo) & (c < hi) & (np.arange(N) >= 5) & (np.arange(N) < N - 5)))


# The metric interpolates the fields trilinearly between samples (as marching cubes does),
# which rounds the slabs' edges where they meet the fluid's sides: 1% of these volumes.
EDGE = 0.01


def test_gap_between_two_slabs_has_the_known_volume():
    g = grid()
    a = slab(-1.0, 1.65)     # samples 5 .. 16
    b = slab(2.05, 10.0)     # samples 21 .. 34 -> samples 17 .. 20 are the gap (4 layers)
    inside = np.stack([a, b])
    expected = 4 * 30 * 30 * g.cell_volume
    res = interface_defects(inside, fluid(), g)
    assert res.gap_volume == pytest.approx(expected, rel=EDGE)
    assert res.overlap_volume == 0
    assert res.pair_gap_volume == {"0-1": res.gap_volume}
    assert res.pair_overlap_volume == {"0-1": 0.0}


def test_overlap_between_two_slabs_has_the_known_volume():
    g = grid()
    a = slab(-1.0, 2.05)     # samples 5 .. 20
    b = slab(1.65, 10.0)     # samples 17 .. 34 -> 17 .. 20 claimed twice
    inside = np.stack([a, b])
    expected = 4 * 30 * 30 * g.cell_volume
    res = interface_defects(inside, fluid(), g)
    assert res.pair_overlap_volume["0-1"] == pytest.approx(expected, rel=EDGE)
    assert res.pair_gap_volume["0-1"] == pytest.approx(0.0, abs=EDGE * expected)
    assert res.overlap_volume == pytest.approx(res.pair_overlap_volume["0-1"])


def test_three_phases_attribute_each_gap_to_its_interface():
    # One function for the tested total and the reported one: before, the report summed the
    # pair gaps (metrics.surfaces.pair_defects) and the tests checked interface_defects' total.
    # On the known cases (tests/surface_cases.py, h margin) both agreed to the bit except the
    # anisotropic three-layer case: 0.7692382812500003 reported vs 0.7692382812500002 m^3 tested
    # (summation order, 1 ulp); the report now prints the tested total. Smoke profile: no change.
    g = grid()
    a = slab(-1.0, 1.25)      # samples 5 .. 12
    b = slab(1.45, 2.25)      # samples 15 .. 22 (gap 13, 14 with a: 2 layers)
    c = slab(2.55, 10.0)      # samples 26 .. 34 (gap 23 .. 25 with b: 3 layers)
    inside = np.stack([a, b, c])
    layer = 30 * 30 * g.cell_volume
    res = interface_defects(inside, fluid(), g)
    pairs = res.pair_gap_volume
    assert pairs["0-1"] == pytest.approx(2 * layer, rel=2 * EDGE)
    assert pairs["1-2"] == pytest.approx(3 * layer, rel=2 * EDGE)
    assert pairs["0-2"] == 0
    assert sum(pairs.values()) == pytest.approx(res.gap_volume)
    assert res.gap_volume == pytest.approx(5 * layer, rel=2 * EDGE)


def linear_phases(a_below: float, b_above: float):
    """Phase a claims x < a_below, phase b x > b_above (linear fields), within the fluid's core."""
    g = grid()
    x = g.axis(0)[:, None, None] + np.zeros(g.shape)
    return np.stack([a_below - x, x - b_above]).astype(np.float32)


@pytest.mark.parametrize("a_below, b_above", [(1.695, 1.705), (1.64, 1.77), (1.61, 1.79)])
def test_gap_between_samples_is_measured_at_its_width(a_below, b_above):
    # Whole-sample counting sees 0 or 1 or 2 spacings (0.1 m) whatever the width; the
    # subsampled count resolves it to a quarter spacing. Core: 3 m x 3 m.
    g = grid()
    inside = linear_phases(a_below, b_above)
    true = (b_above - a_below) * 3.0 * 3.0
    gap = interface_defects(inside, fluid(), g).gap_volume
    assert gap == pytest.approx(true, abs=0.25 * S * 9.0 + EDGE * true)
    claims = (inside > 0).sum(axis=0)
    whole = g.cell_volume * np.count_nonzero((claims == 0) & (fluid() > 0))
    assert abs(gap - true) < abs(whole - true)


def test_free_surface_margin_excludes_the_shell_below_the_fluid_surface():
    g = grid()
    inside = np.stack([slab(-1.0, 10.0) * 0 - 1.0, slab(-1.0, 10.0) * 0 - 1.0])  # nothing claimed
    all_gap = interface_defects(inside, fluid(), g).gap_volume
    assert all_gap == pytest.approx(30 ** 3 * g.cell_volume, rel=EDGE)
    deep = interface_defects(inside, fluid(), g, free_surface_margin=0.5).pair_gap_volume["0-1"]
    # samples farther than 0.5 m (5 spacings) from the outside: a core of 30 - 2 * 5 = 20 per axis
    assert deep == pytest.approx(20 ** 3 * g.cell_volume)


def test_section_labels_paint_gap_and_overlap():
    g = grid()
    a = slab(-1.0, 1.65)
    b = slab(2.05, 10.0)
    lab, ext = section_labels(np.stack([a, b]), fluid(), g, axis=1, position=2.0)
    assert lab.shape == (N, N)
    assert np.count_nonzero(lab == LABEL_GAP) == 4 * 30
    assert np.count_nonzero(lab == LABEL_OVERLAP) == 0
    assert np.count_nonzero(lab == 1) == 12 * 30 and np.count_nonzero(lab == 2) == 14 * 30
    assert ext == (0.0, (N - 1) * S, 0.0, (N - 1) * S)


def test_section_samples_exactly_on_a_shared_interface_are_no_gap():
    """A shared interface through a sample layer (both functions 0 there, as partition's) is
    painted as a phase, and the metric counts no gap either."""
    g = grid()
    a = slab(-1.0, 1.65)     # samples 5 .. 16
    b = slab(1.75, 10.0)     # samples 18 .. 34; sample 17 is on the interface
    a[17, 5:N - 5, 5:N - 5] = 0.0
    b[17, 5:N - 5, 5:N - 5] = 0.0
    inside = np.stack([a, b])
    lab, _ = section_labels(inside, fluid(), g, axis=1, position=2.0)
    assert np.count_nonzero(lab == LABEL_GAP) == 0
    assert np.count_nonzero(lab == 1) == 13 * 30
    # (away from the fluid's sides, where the interpolation to the outside rounds every edge)
    res = interface_defects(inside, fluid(), g, free_surface_margin=0.25)
    assert res.gap_volume < 0.01 * 30 * 30 * g.cell_volume  # the 0 layer has no volume


def test_free_surface_displacement_of_a_lowered_top():
    g = grid()
    ref = slab(-1.0, 2.95, axis=2)        # top sample 29
    low = slab(-1.0, 2.55, axis=2)        # top sample 25: 4 spacings lower
    res = free_surface_displacement(np.stack([low]), ref, g)
    # both crossings interpolate halfway between +1 and -1 samples: the shift is exact
    assert res["median"] == pytest.approx(-0.4)
    assert res["mean"] == pytest.approx(-0.4)
    assert res["columns"] == 30 * 30


def sphere_field(radius, noise=0.0, seed=0):
    g = grid()
    p = g.points().reshape(g.shape + (3,))
    r = np.linalg.norm(p - 2.0, axis=-1)
    f = (radius - r).astype(np.float32)
    if noise:
        f += noise * np.random.default_rng(seed).standard_normal(f.shape).astype(np.float32)
    return g, f


def test_normal_noise_is_zero_for_a_plane_and_grows_with_field_noise():
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0], [2, 1, 0]], float)
    f = np.array([[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]])
    assert normal_noise(Mesh(v, f), radius=1.0)[0] == pytest.approx(0.0, abs=1e-6)
    g, smooth = sphere_field(1.2)
    _, noisy = sphere_field(1.2, noise=0.05)
    m0, m1 = march(smooth, g), march(noisy, g)
    r0, r1 = normal_noise(m0, radius=0.3)[0], normal_noise(m1, radius=0.3)[0]
    assert r0 < 3.0          # marching-cubes facets of a sphere of 12 cells radius, mean within 3 cells
    assert r1 > 1.5 * r0


def test_reference_interface_area_of_two_stacked_blocks():
    from mpfluids.surface.calibration import ISO_SYMMETRIC, resting_lattice

    d, h = 1.0, 2.0
    x = resting_lattice(12, 12, d)
    phase = (x[:, 2] > 6.0).astype(int)
    g = Grid.covering(x.min(axis=0), x.max(axis=0), 0.25 * d, h + 0.25 * d)
    areas = reference_interface_areas(phase_colour_fields(x, phase, 2, g, support_radius=h), g, iso=ISO_SYMMETRIC)
    assert areas["0-1"] == pytest.approx(144.0, rel=0.1)   # the 12 d x 12 d contact plane
    apart = x.copy()
    apart[phase == 1, 2] += 3.0 * d                         # separated by more than the kernel support
    g2 = Grid.covering(apart.min(axis=0), apart.max(axis=0), 0.25 * d, h + 0.25 * d)
    areas = reference_interface_areas(phase_colour_fields(apart, phase, 2, g2, support_radius=h), g2, iso=ISO_SYMMETRIC)
    assert areas["0-1"] == 0.0


def test_section_labels_use_the_defects_region():
    g = grid()
    inside = np.stack([slab(-1.0, 10.0) * 0 - 1.0, slab(-1.0, 10.0) * 0 - 1.0])  # nothing claimed
    res = interface_defects(inside, fluid(), g, free_surface_margin=0.5)
    lab, _ = section_labels(inside, fluid(), g, axis=1, position=2.0, region=res.region)
    # a 20 x 20 core deeper than 0.5 m is gap, the rest of the 30 x 30 fluid is the free shell
    assert np.count_nonzero(lab == LABEL_GAP) == 20 * 20
    assert np.count_nonzero(lab != 0) == 30 * 30


def test_phase_volumes_of_a_cube_mesh():
    # the unit cube, outward triangles: 1 m^3; 1000 particles of d = 0.1 m, m = rho0 d^3
    v = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    vol = phase_volumes([Mesh(v, f), Mesh.empty()], [1000, 0], [1.2, 0.3], [1200.0, 300.0])
    assert vol["mesh_volume"] == pytest.approx([1.0, 0.0])
    assert vol["particle_volume"] == pytest.approx([1.0, 0.0])
    assert vol["volume_error"][0] == pytest.approx(0.0, abs=1e-12) and np.isnan(vol["volume_error"][1])


@pytest.mark.parametrize("shape, fill", [((7, 5, 9), 0.9), ((30, 20, 25), 0.97), ((40, 41, 3), 0.5), ((1, 1, 6), 0.5)])
def test_distance_to_background_equals_scipy_exact_edt(shape, fill):
    from scipy.ndimage import distance_transform_edt

    from mpfluids.metrics.defects import distance_to_background

    fg = np.random.default_rng(len(shape) + shape[0]).random(shape) < fill
    fg.flat[0] = False
    assert np.array_equal(distance_to_background(fg), distance_transform_edt(fg))


def test_distance_to_background_of_a_ball_and_of_no_background():
    from mpfluids.metrics.defects import distance_to_background

    n = 41
    g = np.indices((n, n, n)) - n // 2
    r = np.sqrt((g**2).sum(axis=0))
    inside = r <= 15
    d = distance_to_background(inside)
    # The nearest sample outside the ball r <= 15 is at r^2 = 226 (e.g. (15, 1, 0)): 225 is still inside.
    assert d[n // 2, n // 2, n // 2] == pytest.approx(np.sqrt(226.0), rel=1e-12)
    assert np.all(d[~inside] == 0)
    assert np.all(np.isinf(distance_to_background(np.ones((3, 4, 5), bool))))
