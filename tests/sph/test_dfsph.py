"""The DFSPH kernels (mpfluids.sph.dfsph): the diagonal, momentum, convergence, scene checks."""

import copy

import numpy as np
import pytest

from mpfluids.scene import SceneError, scene_from_dict
from mpfluids.sph import dfsph as D
from mpfluids.sph.simulate import DFSPH_SAFETY, Simulator

from scene_cases import box_scene


def two_phase(**physics):
    data = box_scene(
        seed=3, jitter=0.15,
        container={"shape": "box", "min": [0, 0, 0], "max": [0.4, 0.3, 0.4]},
        phases=[{"name": "light", "rest_density": 200.0}, {"name": "heavy", "rest_density": 1000.0}],
        fluid=[{"phase": "heavy", "shape": "box", "min": [0, 0, 0], "max": [0.2, 0.3, 0.25]},
               {"phase": "light", "shape": "box", "min": [0.2, 0, 0], "max": [0.4, 0.3, 0.25]}])
    data["physics"].update(pressure_solver="dfsph", **physics)
    return scene_from_dict(data, source="dfsph")


def response(sim, kappa):
    """The linear part of the density residual, d(pred) [1/m^3], for the unknown kappa."""
    n = sim.n
    u = np.zeros((sim.capacity, 3))
    D._impulse_pass(n, sim.x, sim.phase, sim._inv_mass, sim._nbr, sim._nbr_count, sim._pair_g, sim._bgrad,
                    D.C_B * sim.delta_lattice, kappa, np.zeros_like(u), 0.0, u)
    flat = np.full(sim.capacity, sim.delta_lattice)  # delta = delta_lattice: only the linear part is left
    resid, nxt = np.zeros(sim.capacity), np.zeros(sim.capacity)
    D._jacobi_pass(n, sim.x, sim._nbr, sim._nbr_count, sim._pair_g, sim._bgrad, sim.delta_lattice, flat, True,
                   sim._alpha, sim._active, u, np.zeros(sim.capacity), nxt, 0.0, resid, np.zeros(sim.capacity))
    return resid[:n] * sim.delta_lattice, u


def test_alpha_is_the_exact_diagonal():
    # Two phases (mass ratio 5) against walls: the response of particle i's linearised
    # density to its own unknown is -1/alpha_i (c_b and the 1/m_j weights consistent).
    sim = Simulator(two_phase())
    sim.prepare()
    n = sim.n
    rng = np.random.default_rng(0)
    picks = list(rng.choice(n, 12, replace=False))
    picks += [int(np.argmax(sim._bgrad[:n, 2] ** 2)), int(np.flatnonzero(sim._mixed[:n])[0])]  # a wall, an interface
    for i in picks:
        e = np.zeros(sim.capacity)
        e[i] = 1.0
        dpred, _ = response(sim, e)
        assert sim._alpha[i] > 0
        assert dpred[i] == pytest.approx(-1.0 / sim._alpha[i], rel=1e-6)


def test_pressure_response_is_symmetric_at_walls_and_every_diagonal_positive():
    # The density response to the unknowns is A = B^T M^-1 B when the wall force is the adjoint
    # of the wall's share of the constraint (C_B = 1): symmetric, positive semi-definite, so
    # relaxed Jacobi has a positive diagonal everywhere, also for a particle pressed into a
    # wall (with the WCSPH mirror's 2 that diagonal goes negative and its alpha was floored
    # to 0: a light particle under a heavy phase on the floor was never relieved).
    sim = Simulator(two_phase())
    sim.prepare()
    n = sim.n
    assert np.all(sim._alpha[:n] > 0)
    wall = np.argsort(-np.sum(sim._bgrad[:n] ** 2, axis=1))[:6]  # the particles nearest a wall
    for i in wall:
        e_i = np.zeros(sim.capacity)
        e_i[i] = 1.0
        col_i, _ = response(sim, e_i)
        for j in np.flatnonzero(col_i)[:8]:
            e_j = np.zeros(sim.capacity)
            e_j[j] = 1.0
            col_j, _ = response(sim, e_j)
            assert col_i[j] == pytest.approx(col_j[i], rel=1e-9, abs=1e-12 * abs(col_i[i]))


def test_pressure_impulse_conserves_momentum_away_from_walls():
    data = box_scene(seed=5, jitter=0.2, container={"shape": "box", "min": [0, 0, 0], "max": [1.0, 1.0, 1.0]},
                     fluid=[{"phase": "water", "shape": "box", "min": [0.3, 0.3, 0.3], "max": [0.7, 0.7, 0.7]}])
    data["physics"] = {"gravity": [0, 0, 0], "speed_of_sound": 30.0, "pressure_solver": "dfsph"}
    sim = Simulator(scene_from_dict(data, source="momentum"))
    sim.prepare()
    n = sim.n
    assert np.all(sim._bgrad[:n] == 0)
    kappa = np.random.default_rng(1).random(sim.capacity)
    _, u = response(sim, kappa)
    m = sim.mass[sim.phase[:n]][:, None]
    total = np.abs((m * u[:n]).sum(axis=0)).max()
    assert total <= 1e-12 * np.abs(m * u[:n]).sum()


def test_compressed_block_converges_to_the_target():
    sc = two_phase(gravity=[0, 0, 0], max_density_error=0.005)
    sim = Simulator(sc)
    sim.x[:sim.n] = 0.2 + (sim.x[:sim.n] - 0.2) * 0.97  # about 9% compressed
    sim.prepare()
    assert sim.delta[:sim.n].max() / sim.delta_lattice - 1 > 0.05
    sim.advance()
    assert sim.stats.capped_solves == 0 and sim.stats.density_iterations >= 2
    assert sim._resid[:sim.n].max() <= DFSPH_SAFETY * 0.005
    assert np.all(sim._pi_rho[:sim.n] >= 0) and np.all(sim._pi_v[:sim.n] >= 0)
    assert sim._pi_rho[:sim.n].max() > 0


def test_scene_checks():
    base = box_scene()
    ok = copy.deepcopy(base)
    ok["physics"].update(pressure_solver="dfsph", max_density_error=0.02, max_divergence_error=0.002)
    sc = scene_from_dict(ok)
    assert (sc.pressure_solver, sc.density_tolerance, sc.divergence_tolerance) == ("dfsph", 0.02, 0.002)
    assert sc.limits["max_density_error"] == 1.0  # the abort bound is another key
    plain = scene_from_dict(base)
    assert (plain.pressure_solver, plain.density_tolerance) == ("wcsph", 0.01)
    bad = copy.deepcopy(base)
    bad["physics"].update(pressure_solver="dfsph", density_model="standard")
    with pytest.raises(SceneError, match="physics.density_model: the dfsph solver needs the modified density"):
        scene_from_dict(bad)
    bad = copy.deepcopy(base)
    bad["physics"]["max_density_error"] = 0.01  # with wcsph: a target it has not got
    with pytest.raises(SceneError, match="physics.max_density_error: is a target of the dfsph solver"):
        scene_from_dict(bad)
    bad = copy.deepcopy(base)
    bad["physics"]["pressure_solver"] = "iisph"
    with pytest.raises(SceneError, match="pressure_solver"):
        scene_from_dict(bad)
    with pytest.raises(ValueError, match="needs the modified density"):
        Simulator(sc, density_model="standard")
