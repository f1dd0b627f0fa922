"""At rest in layers (issue 24): fill level, the layering's flat interfaces, the health columns, the
summary's ratios and the report's table, on frames and tables with known answers."""

import math

import numpy as np
import pandas as pd
import pytest

from mpfluids.containers import Box, Cylinder, Goblet
from mpfluids.io.frame import ParticleFrame
from mpfluids.lattice import lattice_indices, lattice_sites
from mpfluids.metrics.health import ABOVE_SURFACE_D, fill_level, flat_interfaces, frame_health
from mpfluids.metrics.summary import summarise
from mpfluids.pipeline.measure import _add_flat_areas
from mpfluids.report.build import THRESHOLDS, _at_rest


def test_fill_level_of_known_solids():
    box = Box(np.zeros(3), np.array([2.0, 3.0, 4.0]))
    assert fill_level(12.0, box) == pytest.approx(2.0, abs=1e-8)
    assert fill_level(0.0, box) == 0.0
    assert np.isnan(fill_level(30.0, box))  # more than the closed box holds
    assert fill_level(30.0, Box(np.zeros(3), np.array([2.0, 3.0, 4.0]), closed=False)) == pytest.approx(5.0, abs=1e-8)
    cyl = Cylinder(np.zeros(2), 1.0, 0.5, 3.0)
    assert fill_level(math.pi, cyl) == pytest.approx(1.5, abs=1e-8)
    # the goblet of test_containers: flat floor of radius 1, wall widening to 2 at z = 1; half way up
    g = Goblet(np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 1.0]]), np.zeros(2))
    assert fill_level(math.pi * 0.5 * (1 + 1.5 + 2.25) / 3, g) == pytest.approx(0.5, abs=1e-8)


def test_flat_interfaces_of_three_layers_by_density():
    # 30 particles of the heaviest (index 1) at z 0..2.9, 20 of the middle (2) above, 10 of the lightest (0) on top,
    # given in shuffled order: the interfaces lie between the layers, bottom to top
    z = np.arange(60) * 0.1
    phase = np.r_[np.ones(30, int), np.full(20, 2), np.zeros(10, int)]
    perm = np.random.default_rng(0).permutation(60)
    out = flat_interfaces(z[perm], phase[perm], [100.0, 900.0, 300.0])
    assert [(a, b) for a, b, _ in out] == [(1, 2), (2, 0)]
    assert [h for _, _, h in out] == pytest.approx([2.95, 4.95])
    # a phase without particles is no layer
    out = flat_interfaces(z[:50], phase[:50], [100.0, 900.0, 300.0])
    assert [(a, b) for a, b, _ in out] == [(1, 2)]
    assert flat_interfaces(z[:30], phase[:30], [100.0, 900.0, 300.0]) == []


def test_frame_health_counts_particles_above_the_fill_level():
    # a 10 x 10 x 4 lattice at d = 0.1 fills the 1 x 1 m box to 0.4 m; two particles are thrown up, to
    # z = 0.6 (just below the fill level of all 402, 0.402 m, + 2 d: not counted) and to z = 0.9
    d = 0.1
    block = lattice_sites(lattice_indices((10, 10, 4)), d)
    x = np.vstack([block, [[0.5, 0.5, 0.5 + 0.1], [0.5, 0.5, 0.9]]])
    ph = np.zeros(x.shape[0], np.int32)
    fr = ParticleFrame(positions=x, phase=ph, rest_density=np.array([1000.0]), particle_diameter=d,
                       support_radius=2 * d, phase_names=["a"])
    rows = frame_health(fr, Box(np.zeros(3), np.array([1.0, 1.0, 2.0])), np.array([1.0]))
    assert rows[0]["fill_level"] == pytest.approx(402 * d**3, abs=1e-6)  # 402 particles' volume on a 1 m^2 floor
    assert rows[0]["above_surface"] == 1
    assert ABOVE_SURFACE_D == 2.0


def test_flat_area_beside_each_adjacent_pair():
    # heavy (1) below middle (2) below light (0) in a cylinder of radius 2: both interfaces are flat discs of 4 pi;
    # the light-heavy pair (0-1) is not adjacent in density
    z = np.arange(60) * 0.1
    x = np.column_stack([np.zeros(60), np.zeros(60), z])
    phase = np.r_[np.ones(30, int), np.full(20, 2), np.zeros(10, int)]
    fr = ParticleFrame(positions=x, phase=phase, rest_density=np.array([100.0, 900.0, 300.0]), particle_diameter=0.1,
                       support_radius=0.2, phase_names=["light", "heavy", "middle"])
    pairs = [dict(pair="0-1", interface_area=1.0), dict(pair="1-2", interface_area=8 * math.pi),
             dict(pair="0-2", interface_area=4 * math.pi)]
    _add_flat_areas(pairs, fr, Cylinder(np.zeros(2), 2.0, -1.0, 10.0))
    by = {r["pair"]: r for r in pairs}
    assert by["1-2"]["flat_area"] == pytest.approx(4 * math.pi) and by["1-2"]["interface_area_ratio"] == pytest.approx(2.0)
    assert by["1-2"]["interface_height"] == pytest.approx(2.95)
    assert by["0-2"]["interface_area_ratio"] == pytest.approx(1.0)
    assert np.isnan(by["0-1"]["flat_area"]) and np.isnan(by["0-1"]["interface_area_ratio"])
    none = [dict(pair="0-1", interface_area=1.0)]
    _add_flat_areas(none, fr, None)  # no container: nothing to compare with
    assert np.isnan(none[0]["interface_area_ratio"])


def _health(scene, ke, above):
    return [dict(scene=scene, frame=k, time=0.5 * k, phase=p, phase_name=n, rest_density=rho, n_particles=10,
                 density_error_mean=0.0, density_error_max=0.0, density_error_p99=0.0, steps=10.0 * k,
                 step_density_error_max=0.0, particles_lost=0, kinetic_energy=e, specific_kinetic_energy=e / 10,
                 wrong_order_fraction=0.04, spray_fraction=0.0, mean_height=z, phase_spray_fraction=0.0,
                 fill_level=1.0, above_surface=above[k])
            for k, e in enumerate(ke) for p, (n, rho, z) in enumerate((("light", 200.0, 2.0), ("heavy", 1000.0, 1.0)))]


def test_summary_and_report_judge_the_rest_targets():
    health = pd.DataFrame(_health("calm", [0.0, 100.0, 50.0, 0.5], [0, 3, 1, 0])
                          + _health("sloshing", [0.0, 100.0, 50.0, 20.0], [0, 3, 1, 2]))
    interface = pd.DataFrame([dict(scene=s, method=m, frame=f, pair="0-1", interface_area=a, interface_area_ratio=r)
                              for s, rs in (("calm", (3.0, 1.2)), ("sloshing", (3.0, 2.5)))
                              for m in ("symmetric", "partition") for f, r in ((0, rs[0]), (3, rs[1]))
                              for a in (1.0,)])
    contrast = pd.DataFrame(dict(z_rel=[0.0], modified_error=[0.0], standard_error=[0.5], rest_density=[1000.0]))
    surfaces = pd.DataFrame(columns=["scene", "method", "frame", "gap_thickness_d", "overlap_thickness_d",
                                     "normal_noise_deg", "free_surface_median_d"])
    phases = pd.DataFrame(columns=["scene", "method", "frame", "phase", "volume_error"])
    s = summarise(surfaces, phases, health, contrast, interface)
    S = {(r.scene, r.method, r.quantity): r.value for r in s.itertuples()}
    assert S[("calm", "", "kinetic_energy_ratio_final")] == pytest.approx(0.005)
    assert S[("sloshing", "", "kinetic_energy_ratio_final")] == pytest.approx(0.2)
    assert S[("calm", "", "above_surface_final")] == 0 and S[("sloshing", "", "above_surface_final")] == 2
    assert S[("calm", "", "interface_area_ratio_final")] == pytest.approx(1.2)  # the last extracted frame's
    assert S[("sloshing", "", "interface_area_ratio_final")] == pytest.approx(2.5)
    md = _at_rest(S, ["calm", "sloshing", "old"])
    rows = {ln.split("|")[1].strip(): [c.strip() for c in ln.strip().strip("|").split("|")]
            for ln in md.splitlines() if ln.startswith("| ") and not ln.startswith("| Scene")}
    assert rows["calm"] == ["calm", "1.5", "0.005", "0.04", "1.2", "0", "met"]
    assert rows["sloshing"][-1] == "not met"
    assert rows["old"][-1] == "n/a"  # a scene without the figures
    assert (THRESHOLDS["rest_kinetic"], THRESHOLDS["rest_wrong_order"], THRESHOLDS["rest_interface"]) == (0.01, 0.05, 1.5)
