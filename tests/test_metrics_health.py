"""Health metrics on synthetic frames: separation, density error, lost particles, energy; Figure 2 lattice."""

import numpy as np
import pytest

from mpfluids.containers import Box
from mpfluids.metrics.density_contrast import contrast_summary, density_profile
from mpfluids.metrics.health import (density_error, kinetic_energy, particles_lost, phase_mean_heights,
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


def test_density_error_mean_and_max_per_phase():
    rho = np.array([200.0, 220.0, 1000.0, 990.0])
    ph = np.array([0, 0, 1, 1])
    err = density_error(rho, ph, REST[:2])
    assert err[0] == pytest.approx((0.05, 0.1))
    assert err[1] == pytest.approx((-0.005, 0.0))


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
