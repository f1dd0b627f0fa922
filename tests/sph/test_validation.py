"""The solver against known answers: Martin & Moyce's dam break, hydrostatics, buoyancy."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from mpfluids.scene import scene_from_dict
from mpfluids.sph.simulate import Simulator

G = 9.81

# Martin & Moyce (1952), n^2 = 2 (docs/method.md, "Validation from outside the paper"): T = t sqrt(2g/a), Z = front / a.
#: The pressure solvers every validation runs with (physics.pressure_solver).
SOLVERS = ["wcsph", "dfsph"]


def check_dfsph(sim):
    """Call last in a test: a DFSPH run's realised largest compression (of every state a step
    produced, every particle) is at most its target (physics.max_density_error, default 1%).

    The solve bounds the linearised compression at 0.8 of the target; the realised one went
    beyond it, to 1.2-2.8% in these scenes (while a column's pressure builds up at the floor,
    and where light particles are pressed onto the floor by a heavier fluid), until the
    simulator corrected such states' positions (``RunStats.corrections``). (Solves that stop
    at the iteration cap are counted in ``sim.stats.capped_solves``; the step goes on.)"""
    if not sim.dfsph:
        return
    realised, target = sim.stats.max_compression, sim.scene.density_tolerance
    assert realised <= target, sim.stats


MARTIN_MOYCE = np.array([(0.832, 1.217), (1.219, 1.474), (1.997, 2.292), (2.547, 2.995), (3.345, 4.134), (4.034, 4.944)])


def column_scene(a, d, *, width_particles=4, c=40.0, nu=0.01, end=1.0, interval=0.01, solver="wcsph"):
    # A slab of width_particles standing for Martin & Moyce's 2D flow: its y faces are
    # symmetry planes (free-slip), the floor and the end walls hold the fluid (no-slip).
    w = width_particles * d
    return scene_from_dict({
        "particle_diameter": d,
        "container": {"shape": "box", "min": [0, 0, 0], "max": [5 * a, w, 2.5 * a]},
        "phases": [{"name": "water", "rest_density": 1000.0, "viscosity": nu}],
        "fluid": [{"phase": "water", "shape": "box", "min": [0, 0, 0], "max": [a, w, 2 * a]}],
        "physics": {"gravity": [0, 0, -G], "speed_of_sound": c, "cfl": 0.4, "wall_friction": "no_slip",
                    "symmetry_faces": ["y-", "y+"], "pressure_solver": solver},
        "time": {"end": end, "frame_interval": interval},
    }, source="martin-moyce")


@pytest.mark.slow
@pytest.mark.parametrize("solver", SOLVERS)
def test_dam_break_front_follows_martin_moyce(solver):
    a, d = 0.4, 0.025
    t_end = 3.05 * np.sqrt(a / (2 * G))
    sim = Simulator(column_scene(a, d, end=t_end, solver=solver))
    T, Z, lost = [], [], []

    def on_frame(s, k):
        x = s.x[:s.n]
        T.append(s.t * np.sqrt(2 * G / a))
        Z.append(x[:, 0].max() / a)
        lost.append(int(np.count_nonzero(~s.scene.container.contains(x, tol=0.5 * d))))

    sim.run(on_frame=on_frame)
    ref = MARTIN_MOYCE[MARTIN_MOYCE[:, 0] <= 3.0]
    z_sim = np.interp(ref[:, 0], T, Z)
    err = (z_sim - ref[:, 1]) / ref[:, 1]
    # With no-slip walls the front is 3.0, 5.3, 0.2, -3.1% off the experiment (mean |err|
    # 2.9%); with free-slip walls it ran 6.1, 10.1, 8.4, 7.3% ahead.
    assert np.mean(np.abs(err)) <= 0.04, np.c_[ref, z_sim, err]
    assert np.all(np.abs(err) <= 0.07), np.c_[ref, z_sim, err]
    assert max(lost) == 0
    print(f"martin-moyce {solver}: err {np.round(err, 4).tolist()} mean |err| {np.mean(np.abs(err)):.4f} "
          f"steps {sim.stats.steps} max compression {sim.stats.max_compression:.4f} wall {sim.stats.wall_seconds:.1f} s")
    check_dfsph(sim)


def test_resting_block_has_rest_density_at_walls():
    # Boundary volumes (Akinci, normalised to the lattice) make a lattice block resting in a
    # box corner rest density where it is fully covered by fluid and walls: exactly in the
    # bulk and along flat walls, within 2% where two or three walls meet (edge sampling).
    d = 0.05
    sc = scene_from_dict({
        "particle_diameter": d,
        "container": {"shape": "box", "min": [0, 0, 0], "max": [1.0, 1.0, 1.0]},
        "phases": [{"name": "water", "rest_density": 1000.0}],
        "fluid": [{"phase": "water", "shape": "box", "min": [0, 0, 0], "max": [0.6, 0.6, 0.5]}],
        "physics": {"speed_of_sound": 40.0}, "time": {"end": 0.1, "frame_interval": 0.1},
    }, source="rest")
    sim = Simulator(sc)
    sim.prepare()
    x, rho, h = sim.x[:sim.n], sim.density[:sim.n] / 1000.0, sim.h
    covered = (x[:, 0] < 0.6 - h) & (x[:, 1] < 0.6 - h) & (x[:, 2] < 0.5 - h)
    near = (x < h).sum(axis=1)  # how many walls (x = 0, y = 0, z = 0) lie within the support
    assert np.max(np.abs(rho[covered & (near == 0)] - 1)) < 1e-12
    assert np.max(np.abs(rho[covered & (near == 1)] - 1)) < 1e-12
    assert np.max(np.abs(rho[covered & (near >= 2)] - 1)) < 0.02


@pytest.mark.slow
@pytest.mark.parametrize("solver", SOLVERS)
def test_hydrostatic_column(solver):
    d, rho0 = 0.04, 1000.0
    sc = scene_from_dict({
        "particle_diameter": d,
        "container": {"shape": "box", "min": [0, 0, 0], "max": [0.4, 0.4, 1.0]},
        "phases": [{"name": "water", "rest_density": rho0, "viscosity": 0.05}],
        "fluid": [{"phase": "water", "shape": "box", "min": [0, 0, 0], "max": [0.4, 0.4, 0.8]}],
        # c = 80 m/s keeps the compression (and the lattice disorder it brings, which the
        # symmetric pressure gradient answers with a zeroth-order error of a few percent
        # of g) small; at c = 40 m/s the slope is 4.8% above rho0 g.
        "physics": {"gravity": [0, 0, -G], "speed_of_sound": 80.0, "cfl": 0.4, "pressure_solver": solver},
        # The column rings (its acoustic period 4 H / c is 0.04 s; single frames' slopes scatter
        # by 30%): frames 0.02 s apart sampled two phases of it and passed or failed by chance.
        # 0.0037 s samples the ringing evenly (162 frames in the averaging window). DFSPH has no
        # acoustic ringing: 0.02 s.
        "time": {"end": 1.6, "frame_interval": 0.0037 if solver == "wcsph" else 0.02},
    }, source="hydrostatic")
    sim = Simulator(sc)
    p_sum, z_sum, frames, lost = 0, 0, 0, []

    def on_frame(s, k):
        nonlocal p_sum, z_sum, frames
        f = s.fields_by_id()
        lost.append(int(np.count_nonzero(~s.scene.container.contains(s.x[:s.n], tol=0.5 * d))))
        if s.t >= 1.0:  # average over the settled end
            p_sum = p_sum + f["pressure"]
            z_sum = z_sum + f["z"]
            frames += 1

    sim.run(on_frame=on_frame)
    p, z = p_sum / frames, z_sum / frames
    f = sim.fields_by_id()
    x, y = f["x"], f["y"]
    surface = np.sort(z)[-100:].mean() + 0.5 * d  # top layer (10 x 10) plus half a spacing
    h = sim.h
    # Away from the walls, the floor and the free surface (within ~one support of the
    # surface the depth itself is uncertain by a quarter spacing: 6% at 2h).
    interior = (x > h) & (x < 0.4 - h) & (y > h) & (y < 0.4 - h) & (z > h) & (z < surface - 3 * h)
    depth = surface - z[interior]
    expected = rho0 * G * depth
    # Sampled evenly, the time-averaged pressure runs 5-7% above rho0 g depth, before and after
    # the pair-list rewrite (6390752: slope 1.062, layers 1.03-1.069; now 1.050, 1.02-1.072): the
    # lattice rearranges under load and the symmetric gradient's zeroth-order error grows with
    # the disorder (a perfect lattice would need 2% less). Layer means within 9%, slope within 7%.
    bins = np.floor(z[interior] / d).astype(int)
    # DFSPH: the frames' pressure is the mean over each frame interval of the density solve's
    # pressure and the divergence solve's impulse (their layers 0.97-1.04, slope 1.03).
    slope = np.polyfit(depth, p[interior], 1)[0]
    print(f"hydrostatic {solver}: slope / rho0 g {slope / (rho0 * G):.4f}, layers / rho0 g depth "
          f"{[round(float(np.mean(p[interior][bins == b]) / np.mean(expected[bins == b])), 3) for b in np.unique(bins)]} "
          f"steps {sim.stats.steps} max compression {sim.stats.max_compression:.4f} wall {sim.stats.wall_seconds:.1f} s")
    assert slope == pytest.approx(rho0 * G, rel=0.07)
    assert max(lost) == 0
    off = [(b, depth[bins == b].mean()) for b in np.unique(bins)
           if np.mean(p[interior][bins == b]) != pytest.approx(np.mean(expected[bins == b]), rel=0.09)]
    assert not off, off
    check_dfsph(sim)


@pytest.mark.slow
@pytest.mark.parametrize("solver", SOLVERS)
def test_light_phase_rises_above_heavy_phase(solver):
    d = 0.04
    sc = scene_from_dict({
        "particle_diameter": d, "seed": 7, "jitter": 0.1,
        "container": {"shape": "box", "min": [0, 0, 0], "max": [0.4, 0.4, 1.0]},
        "phases": [{"name": "light", "rest_density": 200.0, "viscosity": 0.02},
                   {"name": "heavy", "rest_density": 1000.0, "viscosity": 0.02}],
        "fluid": [{"phase": "light", "shape": "box", "min": [0, 0, 0], "max": [0.4, 0.4, 0.4]},
                  {"phase": "heavy", "shape": "box", "min": [0, 0, 0.4], "max": [0.4, 0.4, 0.8]}],
        "physics": {"gravity": [0, 0, -G], "speed_of_sound": 30.0, "interfacial_tension": 0.05, "cfl": 0.4,
                    "pressure_solver": solver},
        "time": {"end": 2.5, "frame_interval": 0.5},
    }, source="separation")
    sim = Simulator(sc)
    f0 = None

    def on_frame(s, k):
        nonlocal f0
        if k == 0:
            f0 = s.fields_by_id()

    sim.run(on_frame=on_frame)
    f = sim.fields_by_id()
    light, heavy = f["phase"] == 0, f["phase"] == 1
    assert f0["z"][light].mean() < f0["z"][heavy].mean() - 0.3  # it started upside down
    gap = f["z"][light].mean() - f["z"][heavy].mean()
    print(f"buoyancy {solver}: gap {gap:.4f} steps {sim.stats.steps} max compression {sim.stats.max_compression:.4f} "
          f"wall {sim.stats.wall_seconds:.1f} s")
    assert gap > 0.2, gap  # fully layered would be about 0.4
    assert np.count_nonzero(~sc.container.contains(np.c_[f["x"], f["y"], f["z"]], tol=0.5 * d)) == 0
    check_dfsph(sim)


def layers_scene(phases, layers, *, d=0.05, width=0.3, end, solver, tension=0.0, seed=0, jitter=0.0):
    """Horizontal layers (names bottom to top, each ``layers[k]`` high) filling a box of ``width``."""
    fluid, z = [], 0.0
    for name, hk in layers:
        fluid.append({"phase": name, "shape": "box", "min": [0, 0, z], "max": [width, width, z + hk]})
        z += hk
    return scene_from_dict({
        "particle_diameter": d, "seed": seed, "jitter": jitter,
        "container": {"shape": "box", "min": [0, 0, 0], "max": [width, width, z + 0.2]},
        "phases": phases, "fluid": fluid,
        "physics": {"gravity": [0, 0, -G], "speed_of_sound": 30.0, "cfl": 0.4, "interfacial_tension": tension,
                    "pressure_solver": solver},
        "time": {"end": end, "frame_interval": end},
    }, source="layers")


@pytest.mark.slow
@pytest.mark.parametrize("solver", SOLVERS)
def test_two_layers_rest_with_a_sharp_density_jump(solver):
    # Figure 2's effect in a run: heavy (1000) under light (200) at rest stays at rest, each
    # phase at its own rest density right at the interface (the modified density), with no
    # spurious currents driven by the pressure balance across the jump.
    H = 0.5
    sc = layers_scene([{"name": "light", "rest_density": 200.0, "viscosity": 0.02},
                       {"name": "heavy", "rest_density": 1000.0, "viscosity": 0.02}],
                      [("heavy", 0.25), ("light", 0.25)], end=0.5, solver=solver)
    sim = Simulator(sc)
    sim.run()
    n, h = sim.n, sim.h
    x, ph, rho = sim.x[:n], sim.phase[:n], sim.density[:n] / sim.rest_density[sim.phase[:n]]
    interface = (np.abs(x[:, 2] - 0.25) < h) & np.all((x[:, :2] > h) & (x[:, :2] < 0.3 - h), axis=1)
    err = np.max(np.abs(rho[interface] - 1))
    speed = np.sqrt((sim.v[:n] ** 2).sum(axis=1))
    vmax, vmean = float(speed.max()), float(speed.mean())
    zl, zh = x[ph == 0, 2].mean(), x[ph == 1, 2].mean()
    print(f"two layers {solver}: interface |rho/rho0 - 1| max {err:.4f}, max |v| {vmax:.4f} m/s "
          f"({vmax / np.sqrt(G * H):.4f} sqrt(gH)), mean {vmean / np.sqrt(G * H):.4f} sqrt(gH), steps {sim.stats.steps}, max compression "
          f"{sim.stats.max_compression:.4f}, wall {sim.stats.wall_seconds:.1f} s")
    assert err < 0.02
    # Gravity starts at t = 0 and the layers settle by a fraction of a spacing: at 0.5 s both
    # solvers keep the fastest particle (at the free surface) below 0.08 sqrt(g H) and the mean
    # below 0.03 sqrt(g H).
    assert vmax < 0.1 * np.sqrt(G * H)
    assert vmean < 0.03 * np.sqrt(G * H)
    assert zl > zh + 0.2
    check_dfsph(sim)


@pytest.mark.slow
@pytest.mark.parametrize("solver", SOLVERS)
def test_three_phases_layer_by_density(solver):
    # The cylinder scene's density ratio 9 at test size: three layers set in the wrong order
    # (heaviest on top) sort themselves by density.
    from mpfluids.metrics.health import LAYERED_WRONG_ORDER, wrong_order_fraction

    phases = [{"name": "light", "rest_density": 100.0, "viscosity": 0.02},
              {"name": "middle", "rest_density": 300.0, "viscosity": 0.02},
              {"name": "heavy", "rest_density": 900.0, "viscosity": 0.02}]
    sc = layers_scene(phases, [("light", 0.15), ("middle", 0.15), ("heavy", 0.15)], d=0.05, width=0.25, end=2.5,
                      solver=solver, tension=0.05, seed=4, jitter=0.1)
    sim = Simulator(sc)
    sim.run()
    n = sim.n
    wrong = wrong_order_fraction(sim.x[:n, 2], sim.phase[:n], sim.rest_density)
    print(f"three phases {solver}: wrong-order fraction {wrong:.4f}, steps {sim.stats.steps}, max compression "
          f"{sim.stats.max_compression:.4f}, wall {sim.stats.wall_seconds:.1f} s")
    assert wrong < LAYERED_WRONG_ORDER
    assert np.count_nonzero(~sc.container.contains(sim.x[:n], tol=0.5 * sim.d)) == 0
    check_dfsph(sim)


@pytest.mark.slow
def test_laplace_pressure_of_a_droplet():
    # A spherical drop (R = 6 d) of one phase in another of the same density, no gravity: at
    # rest the pressure inside exceeds the pressure outside by Young-Laplace's 2 sigma / R.
    # Measured 0.94 of it at this resolution (the kernel-smoothed curvature of a sphere of
    # radius 3h), the same at sigma = 2 and 5 N/m; the bound is 10%. WCSPH only: the DFSPH
    # pressure is a per-step multiplier whose noise, about rho0 tol d^2 / dt^2 (some 200 Pa
    # here at tol = 5e-4), is ten times this jump.
    d, side, radius, sigma, end = 0.05, 1.0, 0.3, 5.0, 0.6
    centre = side / 2
    sc = scene_from_dict({
        "particle_diameter": d,
        "container": {"shape": "box", "min": [0, 0, 0], "max": [side] * 3},
        "phases": [{"name": "outer", "rest_density": 1000.0, "viscosity": 0.05},
                   {"name": "drop", "rest_density": 1000.0, "viscosity": 0.05}],
        "fluid": [{"phase": "outer", "shape": "box", "min": [0, 0, 0], "max": [side] * 3}],
        "physics": {"gravity": [0, 0, 0], "speed_of_sound": 20.0, "interfacial_tension": sigma, "cfl": 0.4},
        "time": {"end": end, "frame_interval": 0.02},
    }, source="laplace")
    sim = Simulator(sc)
    sim.prepare()
    n = sim.n
    inside = np.linalg.norm(sim.x[:n] - centre, axis=1) < radius
    sim.phase[:n][inside] = 1  # the particles within the sphere become the drop
    r_drop = (3 * np.count_nonzero(inside) * d**3 / (4 * np.pi)) ** (1 / 3)  # its lattice volume's radius
    jumps = []

    def on_frame(s, k):
        if s.t < end / 2:  # after the start's ringing
            return
        f = s.fields_by_id()
        r = np.sqrt((f["x"] - centre) ** 2 + (f["y"] - centre) ** 2 + (f["z"] - centre) ** 2)
        core = (f["phase"] == 1) & (r < r_drop - 2 * s.h)
        shell = (f["phase"] == 0) & (r > r_drop + 2 * s.h) & (r < r_drop + 4 * s.h)
        jumps.append(f["pressure"][core].mean() - f["pressure"][shell].mean())

    sim.run(on_frame=on_frame)
    jump = float(np.mean(jumps))
    print(f"laplace: jump {jump:.2f} Pa, 2 sigma / R {2 * sigma / r_drop:.2f} Pa, ratio {jump * r_drop / (2 * sigma):.3f}")
    assert jump == pytest.approx(2 * sigma / r_drop, rel=0.10)


@pytest.mark.slow
@pytest.mark.parametrize("name, end", [("dam_break_2phase", 0.5), ("cylinder_3phase", 1.5), ("cocktail", 1.5)])
def test_paper_scenes_with_dfsph_stay_within_the_density_target(name, end):
    # The workflow's scenes (a fiftieth of the default profile's particles; the cocktail's pour
    # under way, the cylinder's light phases under the 9x heavier one) run by DFSPH: every state
    # a step produced within physics.max_density_error, every particle inside the container.
    raw = yaml.safe_load((Path(__file__).resolve().parents[2] / "config" / "scenes" / f"{name}.yaml").read_text())
    raw["scale"] = 0.02
    raw["physics"]["pressure_solver"] = "dfsph"
    raw["time"] = {"end": end, "frame_interval": end / 3}
    sc = scene_from_dict(raw, source=name)
    sim = Simulator(sc)
    sim.run()
    print(f"{name} dfsph: {sim.n} particles, steps {sim.stats.steps}, corrections {sim.stats.corrections}, "
          f"max compression {sim.stats.max_compression:.4f}")
    assert sim.stats.steps > 20 and sim.stats.max_compression > 0.5 * sc.density_tolerance  # the fluid is loaded
    assert np.count_nonzero(~sc.container.contains(sim.x[:sim.n], tol=0.5 * sim.d)) == 0
    check_dfsph(sim)
