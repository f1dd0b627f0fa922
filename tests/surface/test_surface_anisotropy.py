"""Anisotropy sanity on a resting lattice: round kernels in the bulk, flat ones at the free surface."""

import numpy as np
import pytest

from mpfluids.surface.methods.yu_turk2013 import anisotropic_kernels, default_k_s
from mpfluids.surface.calibration import resting_lattice

D, H = 0.1, 0.2


@pytest.fixture(scope="module")
def lattice_kernels():
    x = resting_lattice(16, 12, D)
    rng = np.random.default_rng(5)
    x = x + rng.uniform(-0.02 * D, 0.02 * D, x.shape)
    ak = anisotropic_kernels(x, np.zeros(len(x), dtype=np.int64), support_radius=H, particle_diameter=D)
    return x, ak


def _nearest(x, target):
    return int(np.argmin(np.linalg.norm(x - np.asarray(target), axis=1)))


def test_default_k_s_makes_bulk_kernels_identity_over_h():
    """k_s sigma_1 = 1 for a fully surrounded lattice particle (docs/method.md, "`anisotropic`")."""
    x = resting_lattice(12, 12, D)
    ak = anisotropic_kernels(x, np.zeros(len(x), dtype=np.int64), support_radius=H, particle_diameter=D)
    i = _nearest(x, [0.6, 0.6, 0.6])
    np.testing.assert_allclose(ak.G[i], np.eye(3) / H, atol=1e-9 / H)
    assert default_k_s(D, H) * D**2 == pytest.approx(0.4151, abs=1e-4)  # the value in the docstring


def test_bulk_particle_kernel_is_isotropic(lattice_kernels):
    x, ak = lattice_kernels
    i = _nearest(x, [0.8, 0.8, 0.6])
    ev = np.linalg.eigvalsh(ak.G[i])
    np.testing.assert_allclose(ev, 1.0 / H, rtol=0.10)
    assert ak.n_neighbours[i] > 25


def test_free_surface_particle_is_flattened_along_the_normal(lattice_kernels):
    x, ak = lattice_kernels
    i = _nearest(x, [0.8, 0.8, 1.2])  # top layer, centre
    ev, vec = np.linalg.eigh(ak.G[i])
    # The shortest kernel axis belongs to the largest eigenvalue of G.
    shortest = vec[:, -1]
    assert abs(shortest[2]) > 0.99
    assert ev[-1] > 1.5 * ev[0]
    # The smoothed centre moves into the fluid.
    assert ak.centres[i, 2] < x[i, 2] - 0.5 * D


def test_isolated_particle_gets_k_n_kernel():
    x = np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0]])
    ak = anisotropic_kernels(x, np.zeros(2, dtype=np.int64), support_radius=H, particle_diameter=D)
    np.testing.assert_allclose(ak.G[0], np.eye(3) / (0.5 * H))


def test_same_phase_vs_all_phases_at_a_liquid_interface():
    """At a liquid-liquid interface the all-phase kernel stays round (Eqs. 33 to 36)."""
    x = resting_lattice(14, 12, D)
    phase = (x[:, 2] > 0.6).astype(np.int64)
    i = _nearest(x, [0.7, 0.7, 0.55])
    per = anisotropic_kernels(x, phase, support_radius=H, particle_diameter=D, neighbours="same_phase")
    allp = anisotropic_kernels(x, phase, support_radius=H, particle_diameter=D, neighbours="all_phases")
    np.testing.assert_allclose(np.linalg.eigvalsh(allp.G[i]), 1.0 / H, rtol=0.02)
    assert np.linalg.eigvalsh(per.G[i])[-1] > 1.5 / H
    assert abs(allp.centres[i, 2] - x[i, 2]) < 1e-9
    assert per.centres[i, 2] < x[i, 2] - 0.5 * D


def test_smoothed_centres_are_the_anisotropic_kernels_centres():
    """partition's kernel centres (yu_turk2013.smoothed_centres) are Eq. 24 over every phase:
    bit for bit the centres of the anisotropic kernels with all-phase neighbours, and the
    original positions at lambda 0."""
    import surface_cases as sc
    from mpfluids.surface.methods.yu_turk2013 import anisotropic_kernels, smoothed_centres

    case = sc.droplet((12, 12, 12), radius=3.0)
    for lam in (0.0, 0.5, 0.9):
        mine = smoothed_centres(case.positions, support_radius=case.h, lambda_=lam)
        theirs = anisotropic_kernels(case.positions, case.phase, support_radius=case.h, particle_diameter=case.d,
                                     neighbours="all_phases", lambda_=lam).centres
        assert np.array_equal(mine, theirs)
    assert np.array_equal(smoothed_centres(case.positions, support_radius=case.h, lambda_=0.0), case.positions)


def _naive_kernels(x, phase, same_phase, h, lam, k_r, k_s, k_n, n_eps):
    """Eqs. 24 to 32 by brute force over every pair (numpy), for the gathered search's twin test."""
    l = 2.0 * h
    centres, G, count = np.empty_like(x), np.empty((len(x), 3, 3)), np.empty(len(x), dtype=np.int64)
    for i in range(len(x)):
        d = x - x[i]
        r = np.linalg.norm(d, axis=1)
        sel = (r < l) & ((phase == phase[i]) if same_phase else True)
        w = 1.0 - (r[sel] / l) ** 3
        mean = (w[:, None] * d[sel]).sum(axis=0) / w.sum()
        cov = np.einsum("n,np,nq->pq", w, d[sel], d[sel]) / w.sum() - np.outer(mean, mean)
        sigma, rot = np.linalg.eigh(cov)
        sigma, rot = sigma[::-1], rot[:, ::-1]
        if sel.sum() > n_eps:
            sg = k_s * np.array([sigma[0], max(sigma[1], sigma[0] / k_r), max(sigma[2], sigma[0] / k_r)])
        else:
            sg = np.full(3, k_n)
        centres[i], G[i], count[i] = x[i] + lam * mean, (rot / sg) @ rot.T / h, sel.sum()
    return centres, G, count


@pytest.mark.parametrize("neighbours", ["same_phase", "all_phases"])
def test_anisotropic_kernels_match_the_brute_force(neighbours):
    """The gathered search (one cell-sort per phase with same-phase neighbours) against every pair:
    a clustered, sheet-and-drops cloud with duplicate points and sparse phase labels."""
    rng = np.random.default_rng(11)
    x = np.vstack([rng.normal(size=(900, 3)) * 0.25, rng.uniform(-1.0, 1.0, (150, 3)),
                   np.c_[rng.uniform(-1, 1, (400, 2)), 0.01 * rng.normal(size=400) - 0.6]])
    x = np.vstack([x, x[:60]])[rng.permutation(len(x) + 60)]  # exact duplicates
    phase = rng.choice(np.array([0, 3, 7]), len(x))
    h, lam, k_r, k_s, k_n, n_eps = 0.1, 0.9, 4.0, 100.0, 0.5, 25
    ak = anisotropic_kernels(x, phase, support_radius=h, neighbours=neighbours, lambda_=lam, k_r=k_r, k_s=k_s,
                             k_n=k_n, n_eps=n_eps)
    centres, G, count = _naive_kernels(x, phase, neighbours == "same_phase", h, lam, k_r, k_s, k_n, n_eps)
    assert np.array_equal(ak.n_neighbours, count)
    assert (count > n_eps).any() and (count <= n_eps).any()
    np.testing.assert_allclose(ak.centres, centres, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ak.G, G, rtol=1e-7, atol=1e-7 / h)
