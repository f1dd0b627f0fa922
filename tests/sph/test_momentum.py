"""Pressure (Eq. 17) and viscosity (Eq. 6) pair forces conserve momentum."""

import numpy as np
import pytest

from mpfluids.sph.forces import accelerations
from mpfluids.sph.initial import lattice_block


def forces(x, v, phase, rho0, nu, d, h, modified, sigma=0.0):
    return accelerations(x, v, phase, rho0, nu, particle_diameter=d, support_radius=h, speed_of_sound=30.0,
                         density_model="modified" if modified else "standard", interfacial_tension=sigma)


@pytest.mark.parametrize("modified", [True, False])
def test_pair_forces_sum_to_zero(rng, modified):
    d, h = 0.1, 0.2
    x = lattice_block({"shape": "box", "min": [0, 0, 0], "max": [1.2, 1.2, 1.2]}, d)
    x = x + rng.uniform(-0.3 * d, 0.3 * d, x.shape)  # compressed and stretched pairs
    x *= 0.97  # compress slightly so pressures are positive
    v = rng.normal(scale=2.0, size=x.shape)
    phase = rng.integers(0, 3, len(x)).astype(np.int32)
    rho0 = np.array([1000.0, 200.0, 500.0])
    nu = np.array([0.01, 0.05, 0.002])
    a, p, m = forces(x, v, phase, rho0, nu, d, h, modified)
    assert np.count_nonzero(p) > len(x) // 2
    f = m[:, None] * a
    total = np.abs(f.sum(axis=0))
    scale = np.abs(f).sum(axis=0)
    assert np.all(total < 1e-12 * scale), (total, scale)


def test_viscosity_dissipates_kinetic_energy(rng):
    # Sheared streams in a uniform lattice: pressure is uniform in the bulk, and the viscous
    # power sum_i m_i v_i . a_i must be negative and scale with the viscosity.
    d, h = 0.1, 0.2
    x = lattice_block({"shape": "box", "min": [0, 0, 0], "max": [1.0, 1.0, 1.0]}, d)
    v = np.zeros_like(x)
    v[:, 0] = np.where(x[:, 2] > 0.5, 1.0, -1.0)
    phase = np.zeros(len(x), np.int32)
    power = []
    for nu in (0.0, 0.05, 0.1):
        a, _, m = forces(x, v, phase, np.array([1000.0]), np.array([nu]), d, h, True)
        power.append(np.sum(m * np.einsum("ij,ij->i", v, a)))
    assert power[0] == pytest.approx(0.0, abs=1e-9)  # pressure does no work on this shear flow
    assert power[1] < 0 and power[2] == pytest.approx(2 * power[1], rel=1e-9)


def test_tension_pulls_a_droplet_together(rng):
    # A cube of phase 1 inside phase 0: tension accelerates its surface particles inward.
    d, h = 0.1, 0.2
    x = lattice_block({"shape": "box", "min": [0, 0, 0], "max": [1.6, 1.6, 1.6]}, d)
    centre = x.mean(axis=0)
    inside = np.all(np.abs(x - centre) < 0.45, axis=1)
    phase = inside.astype(np.int32)
    v = np.zeros_like(x)
    rho0, nu = np.array([1000.0, 1000.0]), np.array([0.0, 0.0])
    xs, ph = x, phase
    a0, _, _ = forces(x, v, phase, rho0, nu, d, h, True, sigma=0.0)
    a1, _, _ = forces(x, v, phase, rho0, nu, d, h, True, sigma=5.0)
    da = a1 - a0
    shell = (ph == 1) & (np.max(np.abs(xs - centre), axis=1) > 0.3)
    radial = np.einsum("ij,ij->i", da[shell], xs[shell] - centre)
    assert np.mean(radial < 0) > 0.9


def _droplet(d, box, radius):
    x = lattice_block({"shape": "box", "min": [0, 0, 0], "max": [box, box, box]}, d)
    centre = np.full(3, box / 2)
    return x, centre, (np.linalg.norm(x - centre, axis=1) < radius).astype(np.int32)


def test_tension_on_a_sphere_follows_laplace():
    # Summed over the particles, the CSF force (sigma/2) V sum_k kappa_k n_k of a spherical
    # droplet approximates the integral of sigma kappa |grad c| over the interface: a
    # radial pull of sigma (2 / R) 4 pi R^2 = 8 pi R sigma toward the centre (Laplace).
    d, h, R, sigma = 0.05, 0.1, 0.4, 2.0
    x, centre, phase = _droplet(d, 1.4, R)
    v = np.zeros_like(x)
    rho0, nu = np.array([1000.0, 1000.0]), np.zeros(2)
    a0, _, m = forces(x, v, phase, rho0, nu, d, h, True, sigma=0.0)
    a1, _, _ = forces(x, v, phase, rho0, nu, d, h, True, sigma=sigma)
    rhat = (x - centre) / np.linalg.norm(x - centre, axis=1)[:, None]
    pull = -np.sum(m * np.einsum("ij,ij->i", a1 - a0, rhat))
    # SPH curvature of a colour field smoothed over h underestimates 2 / R (about 0.7 here).
    assert 0.6 < pull / (8 * np.pi * R * sigma) < 1.1
    assert np.linalg.norm(np.sum(m[:, None] * (a1 - a0), axis=0)) < 1e-6 * pull  # no net force


def test_three_phase_tension_reduces_to_two_phase():
    # With the third phase absent its indicator is zero and the other two indicators'
    # halves add up to the single-colour two-phase force (the code takes separate paths).
    d, h = 0.1, 0.2
    x, _, phase = _droplet(d, 1.6, 0.5)
    v = np.zeros_like(x)
    a2, _, _ = forces(x, v, phase, np.array([1000.0, 500.0]), np.full(2, 0.01), d, h, True, sigma=3.0)
    a3, _, _ = forces(x, v, phase, np.array([1000.0, 500.0, 200.0]), np.full(3, 0.01), d, h, True, sigma=3.0)
    np.testing.assert_allclose(a3, a2, rtol=1e-9, atol=1e-9 * np.abs(a2).max())
