"""Health metrics on synthetic frames: separation, density error, lost particles, energy, spray; Figure 2 lattice."""

import numpy as np
import pytest

from mpfluids.containers import Box
from mpfluids.io.frame import ParticleFrame
from mpfluids.lattice import lattice_indices, lattice_sites
from mpfluids.metrics.density_contrast import contrast_summary, density_profile
from mpfluids.metrics.health import (SPRAY_NEIGHBOURS, density_error, frame_health, kinetic_energy,
                                     neighbour_counts, particles_lost, phase_mean_heights, spray_fraction,
                                     wrong_order_fraction)

REST = np.array([200.0, 1000.0, 500.0])  # light, heavy, middle


def layers(order, n=50, rng=None):
    """Phases stacked bottom to top in ``order``, n particles each, heights jittered within each layer."""
    rng = rng or np.random.default_rng(0)
    z, ph = [], []
    for level, k in enumerate(order):
        z.append(level + rng.uniform(0.05, 0.95, n))
        ph.append(np.full(n, k))
    return np.concatenate(z), np.concatenate(ph)


def test_layered_by_density_gives_zero_and_reversed_gives_one():
    z, ph = layers([1, 2, 0])                # heavy, middle, light from the bottom
    assert wrong_order_fraction(z, ph, REST) == 0.0
    z, ph = layers([0, 2, 1])                # light at the bottom: fully reversed
    assert wrong_order_fraction(z, ph, REST) == 1.0


def test_partly_wrong_order_counts_pairs():
    # two phases: heavy at the bottom, but one heavy particle above all light ones
    z = np.array([0.0, 0.1, 5.0, 1.0, 1.1])
    ph = np.array([1, 1, 1, 0, 0])
    assert wrong_order_fraction(z, ph, REST[:2]) == pytest.approx(2 / 6)


def test_random_mixture_is_about_one_half():
    rng = np.random.default_rng(1)
    z = rng.uniform(0, 1, 4000)
    ph = rng.integers(0, 3, 4000)
    assert wrong_order_fraction(z, ph, REST) == pytest.approx(0.5, abs=0.03)


def test_one_phase_has_no_separation_measure():
    assert np.isnan(wrong_order_fraction(np.arange(5.0), np.zeros(5, int), REST))


def test_mean_heights():
    z, ph = layers([1, 2, 0])
    h = phase_mean_heights(z, ph, 3)
    assert h[1] < h[2] < h[0]


def test_density_error_mean_max_and_99th_percentile_per_phase():
    rho = np.array([200.0, 220.0, 1000.0, 990.0])
    ph = np.array([0, 0, 1, 1])
    err = density_error(rho, ph, REST[:2])
    # numpy's linear percentile of two values: 1% of the way down from the larger
    assert err[0] == pytest.approx((0.05, 0.1, 0.099))
    assert err[1] == pytest.approx((-0.005, 0.0, -0.0001))
    # 101 errors 0, 0.001, ..., 0.1: the 99th percentile is 0.099, the one particle above it is left out
    e = np.arange(101) / 1000.0
    assert density_error(1000.0 * (1 + e), np.zeros(101, int), [1000.0])[0][2] == pytest.approx(0.099)


def test_particles_lost_outside_the_container_beyond_tolerance():
    box = Box(np.zeros(3), np.ones(3))
    x = np.array([[0.5, 0.5, 0.5], [0.5, 0.5, -0.04], [0.5, 0.5, -0.2], [2.0, 0.5, 0.5]])
    assert particles_lost(x, box, tol=0.05) == 2
    assert particles_lost(x[:2], box, tol=0.05) == 0


def test_kinetic_energy():
    v = np.array([[1.0, 0, 0], [0, 2.0, 0]])
    assert kinetic_energy(v, np.array([0, 1]), np.array([2.0, 3.0])) == pytest.approx(0.5 * 2 + 0.5 * 3 * 4)


def test_density_contrast_lattice_modified_keeps_the_jump_standard_smears_it():
    prof = density_profile()
    s = contrast_summary(prof)
    assert s["modified_max_error"] < 1e-9
    assert s["standard_max_error"] > 0.3    # the light layer next to the heavy one
    bulk = prof[np.abs(prof.z_rel) < 6]
    far = bulk[np.abs(bulk.z_rel) > 2]
    assert np.allclose(far.standard, far.rest_density)


def naive_neighbour_counts(x, h):
    r = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
    return (r < h).sum(axis=1) - 1   # itself not counted


@pytest.mark.parametrize("h, interior, depth", [(2.0, 26, 1), (2.5, 80, 2)])
def test_lattice_block_neighbour_counts(h, interior, depth):
    # unit lattice: offsets k with |k| < h; h = 2: |k|^2 in {1, 2, 3} -> 6 + 12 + 8 (the 6 at
    # exactly 2 are on the support's edge, W = 0); h = 2.5: also |k|^2 = 4, 5, 6 -> + 6 + 24 + 24
    idx = lattice_indices((7, 7, 7))
    c = neighbour_counts(lattice_sites(idx, 1.0), support_radius=h)
    inner = np.all((idx >= depth) & (idx < 7 - depth), axis=1)
    assert np.all(c[inner] == interior)
    if h == 2.0:   # corner: the 2 x 2 x 2 cube minus itself; edge 2 x 2 x 3 - 1; face 2 x 3 x 3 - 1
        on_face = ((idx == 0) | (idx == 6)).sum(axis=1)
        assert np.all(c[on_face == 3] == 7) and np.all(c[on_face == 2] == 11) and np.all(c[on_face == 1] == 17)


def test_isolated_particle_is_spray_and_block_is_not():
    block = lattice_sites(lattice_indices((5, 5, 5)), 0.1)
    x = np.vstack([block, [[3.0, 3.0, 3.0]]])
    c = neighbour_counts(x, support_radius=0.2)
    assert c[-1] == 0
    # only the 8 corners (7 neighbours) and the isolated particle have fewer than 10
    assert spray_fraction(x, support_radius=0.2) == pytest.approx(9 / 126)
    assert spray_fraction(x, support_radius=0.2, min_neighbours=8) == pytest.approx(9 / 126)
    assert spray_fraction(x, support_radius=0.2, min_neighbours=7) == pytest.approx(1 / 126)


def test_neighbour_counts_equal_the_pair_count_on_random_points():
    rng = np.random.default_rng(5)
    x = rng.uniform(0, 1.5, (600, 3))
    x[:20] += rng.uniform(-50, 50, (20, 3))   # far outliers, clamped into the grid's border cells
    assert np.array_equal(neighbour_counts(x, support_radius=0.2), naive_neighbour_counts(x, 0.2))


def test_neighbour_counts_reject_bad_input():
    with pytest.raises(ValueError, match="support_radius"):
        neighbour_counts(np.zeros((3, 3)), support_radius=0.0)
    with pytest.raises(ValueError, match="shape"):
        neighbour_counts(np.zeros((3, 2)), support_radius=0.2)
    assert neighbour_counts(np.zeros((0, 3)), support_radius=0.2).shape == (0,)
    assert np.isnan(spray_fraction(np.zeros((0, 3)), support_radius=0.2))


def test_frame_health_rows_carry_the_spray_fraction():
    # phase 0: a 4 x 4 x 4 block (8 corners spray); phase 1: two particles far apart (both spray)
    block = lattice_sites(lattice_indices((4, 4, 4)), 0.1)
    x = np.vstack([block, [[5.0, 5.0, 5.0], [8.0, 8.0, 8.0]]])
    ph = np.r_[np.zeros(64, np.int32), np.ones(2, np.int32)]
    fr = ParticleFrame(positions=x, phase=ph, rest_density=np.array([1000.0, 200.0]), particle_diameter=0.1,
                       support_radius=0.2, phase_names=["a", "b"])
    rows = frame_health(fr, Box(np.zeros(3), np.full(3, 10.0)), np.array([1.0, 0.2]))
    assert [r["spray_fraction"] for r in rows] == pytest.approx([10 / 66, 10 / 66])
    assert [r["phase_spray_fraction"] for r in rows] == pytest.approx([8 / 64, 1.0])
    assert SPRAY_NEIGHBOURS == 10
