"""Modified density (Eqs. 7-9) against known answers: rest state, and the density jump (Figure 2)."""

import numpy as np
import pytest

from mpfluids.sph.density import densities_both
from mpfluids.sph.initial import lattice_block


def lattice(n, d):
    return lattice_block({"shape": "box", "min": [0, 0, 0], "max": [n * d] * 3}, d)


def test_fully_surrounded_particle_has_rest_density_exactly():
    d, h = 0.1, 0.2
    x = lattice(9, d)
    for rho0 in (200.0, 1000.0):
        mod, std = densities_both(x, np.zeros(len(x), np.int32), np.array([rho0]), particle_diameter=d, support_radius=h)
        centre = np.argmin(np.linalg.norm(x - x.mean(axis=0), axis=1))
        assert mod[centre] == pytest.approx(rho0, rel=1e-12)
        assert std[centre] == pytest.approx(rho0, rel=1e-12)  # one phase: both models agree


def test_modified_density_keeps_the_jump_standard_smears_it():
    d, h = 0.1, 0.2
    n = 16
    x = lattice(n, d)
    heavy_below = x[:, 2] < 0.5 * n * d
    phase = np.where(heavy_below, 0, 1).astype(np.int32)
    rho0 = np.array([1000.0, 200.0])
    mod, std = densities_both(x, phase, rho0, particle_diameter=d, support_radius=h)
    # Particles in the two layers touching the interface, away from the block's free faces.
    margin = h + 1e-9
    lo, hi = x.min(axis=0) + margin, x.max(axis=0) - margin
    interior = np.all((x[:, :2] >= lo[:2]) & (x[:, :2] <= hi[:2]), axis=1)
    interface = interior & (np.abs(x[:, 2] - 0.5 * n * d) < d)
    assert interface.sum() > 100
    own = rho0[phase[interface]]
    assert np.max(np.abs(mod[interface] / own - 1)) < 0.02
    # The standard density is off by more than 10% on both sides of the interface.
    err_std = np.abs(std[interface] / own - 1)
    assert np.min(err_std) > 0.10
    for k in (0, 1):
        assert np.all(err_std[phase[interface] == k] > 0.10)


def test_free_surface_deficiency_is_the_same_in_both_models():
    # A single phase: modified and standard density are the same formula (paper section 4.1).
    d, h = 0.1, 0.2
    x = lattice(6, d)
    mod, std = densities_both(x, np.zeros(len(x), np.int32), np.array([700.0]), particle_diameter=d, support_radius=h)
    assert np.allclose(mod, std, rtol=1e-12)
    assert mod.min() < 0.7 * 700  # a corner particle misses most neighbours
