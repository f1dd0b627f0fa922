"""Settling, first impact and spray over a run: known series -> the summary and the report's health section."""

import numpy as np
import pandas as pd
import pytest

from mpfluids.metrics.health import LAYERED_WRONG_ORDER, first_impact_time, inflow_end_time, settle_time
from mpfluids.metrics.params import MeasureParams
from mpfluids.metrics.summary import summarise
from mpfluids.report.build import PARTLY, report_markdown
from mpfluids.scene import scene_from_dict


def test_settle_time_is_the_start_of_the_last_run_below_the_threshold():
    t = np.arange(6) * 0.5
    assert settle_time(t, [0.8, 0.05, 0.2, 0.09, 0.05, 0.01]) == 1.5   # the dip at 0.5 s does not count
    assert settle_time(t, [0.05, 0.04, 0.03, 0.02, 0.01, 0.0]) == 0.0
    assert np.isnan(settle_time(t, [0.8, 0.5, 0.3, 0.05, 0.05, 0.1]))   # 0.1 is not below 0.1
    assert settle_time(t, [np.nan, np.nan, 0.05, 0.05, 0.05, 0.05]) == 1.0  # one phase only: not layered yet
    assert settle_time(t, [0.3] * 5 + [0.2], threshold=0.25) == 2.5
    assert LAYERED_WRONG_ORDER == 0.1


def test_first_impact_is_the_peak_of_the_kinetic_energy_per_mass():
    t = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    assert first_impact_time(t, [np.nan, 1.0, 5.0, 2.0, 4.9]) == 0.2
    assert np.isnan(first_impact_time(t, [np.nan] * 5))
    with pytest.raises(ValueError, match="increase"):
        first_impact_time(t[::-1], np.ones(5))


def test_inflow_ends_when_the_particle_count_stops_changing():
    t = np.arange(5) * 0.5
    assert inflow_end_time(t, [10, 20, 30, 30, 30]) == 1.0
    assert inflow_end_time(t, [30] * 5) == 0.0
    assert inflow_end_time(t, [10, 20, 30, 40, 50]) == 2.0
    assert np.isnan(inflow_end_time([], []))


def health_rows(scene, times, spray, wrong_order, lost, ske, n=None, step_error=None):
    """Two phases per frame (heavy 1000 below light 200 at the end); ``step_error``: the
    simulator's record of each frame (100 steps a frame), else none (a foreign file)."""
    rows = []
    for k, t in enumerate(times):
        for p, (name, rho, z) in enumerate((("light", 200.0, 2.0), ("heavy", 1000.0, 1.0))):
            rows.append(dict(scene=scene, frame=k, time=t, phase=p, phase_name=name, rest_density=rho,
                             n_particles=100 if n is None else n[k],
                             density_error_mean=0.0, density_error_max=0.01 * (1 + p),
                             density_error_p99=0.001 * (k + 1) * (1 + p),
                             steps=np.nan if step_error is None else 100.0 * k,
                             step_density_error_max=np.nan if step_error is None else step_error[k],
                             particles_lost=lost[k],
                             kinetic_energy=ske[k] * 1200.0, specific_kinetic_energy=ske[k],
                             wrong_order_fraction=wrong_order[k], spray_fraction=spray[k], mean_height=z,
                             phase_spray_fraction=spray[k] * (1.5 if p == 0 else 0.5)))
    return rows


TIMES = np.round(np.arange(11) * 0.5, 6)
# "jet": spray high while falling (before the impact at 1.5 s), then a splash peaking at 3 s; poured until 3.5 s
JET = dict(spray=[0.0, 0.3, 0.4, 0.02, 0.03, 0.04, 0.08, 0.03, 0.02, 0.01, 0.01],
           n=[10, 40, 70, 100, 130, 160, 180, 200, 200, 200, 200],
           wrong_order=[0.9, 0.8, 0.6, 0.4, 0.2, 0.09, 0.12, 0.08, 0.05, 0.04, 0.03],
           lost=[0] * 11, ske=[0.0, 10.0, 40.0, 50.0, 20.0, 10.0, 5.0, 2.0, 1.0, 0.5, 0.2],
           step_error=[0.0, 0.01, 0.02, 0.09, 0.05, 0.03, 0.02, 0.02, 0.01, 0.01, 0.01])
# never settles, loses particles, never above the spray target after the impact
MIXED = dict(spray=[0.0, 0.01, 0.02, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01],
             wrong_order=[0.5] * 11, lost=[0, 0, 0, 2, 3, 3, 3, 3, 3, 3, 1],
             ske=[0.0, 3.0, 2.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0])


@pytest.fixture(scope="module")
def tables():
    health = pd.DataFrame(health_rows("jet", TIMES, **JET) + health_rows("mixed", TIMES, **MIXED))
    contrast = pd.DataFrame(dict(z_rel=[0.0], modified_error=[0.0], standard_error=[0.5], rest_density=[1000.0]))
    surfaces = pd.DataFrame(columns=["scene", "method", "frame", "gap_thickness_d", "overlap_thickness_d",
                                     "normal_noise_deg", "free_surface_median_d"])
    phases = pd.DataFrame(columns=["scene", "method", "frame", "phase", "volume_error"])
    return health, summarise(surfaces, phases, health, contrast)


def q(summary, scene, quantity):
    r = summary[(summary.scene == scene) & (summary.quantity == quantity)]
    assert len(r) == 1, (scene, quantity)
    return float(r.value.iloc[0])


def test_summary_spray_counts_only_from_the_first_impact_on(tables):
    _, s = tables
    assert q(s, "jet", "first_impact_time") == 1.5
    assert q(s, "jet", "spray_max_after_impact") == 0.08   # not the falling jet's 0.4
    assert q(s, "jet", "spray_max_time") == 3.0
    assert q(s, "jet", "spray_final") == 0.01
    assert q(s, "mixed", "first_impact_time") == 0.5
    assert q(s, "mixed", "spray_max_after_impact") == 0.02
    assert q(s, "jet", "inflow_end_time") == 3.5
    assert q(s, "jet", "spray_max_after_inflow") == 0.03
    assert q(s, "mixed", "inflow_end_time") == 0.0
    assert q(s, "mixed", "spray_max_after_inflow") == 0.02


def test_summary_settle_time_final_order_and_lost(tables):
    _, s = tables
    assert q(s, "jet", "settle_time") == 3.5
    assert q(s, "jet", "wrong_order_final") == 0.03
    assert np.isnan(q(s, "mixed", "settle_time"))
    assert q(s, "mixed", "end_time") == 5.0
    assert q(s, "mixed", "particles_lost_max") == 3
    assert q(s, "mixed", "particles_lost_final") == 1


def scene(name):
    return scene_from_dict({
        "name": name, "particle_diameter": 0.1, "container": {"shape": "box", "min": [0, 0, 0], "max": [1, 1, 1]},
        "phases": [{"name": "light", "rest_density": 200}, {"name": "heavy", "rest_density": 1000}],
        "fluid": [{"phase": "heavy", "shape": "box", "min": [0, 0, 0], "max": [1, 1, 0.2]},
                  {"phase": "light", "shape": "box", "min": [0, 0, 0.2], "max": [1, 1, 0.4]}],
        "physics": {"speed_of_sound": 20}, "time": {"end": 5.0, "frame_interval": 0.5}})


def test_report_shows_spray_settling_and_lost_per_scene(tables):
    health, summary = tables
    config = {"profile": "test", "results": "r", "methods": ["symmetric"],
              "scenes": {s: {"file": f"{s}.yaml", "scale": 1.0, "extract_times": [1.0, 5.0]} for s in ("jet", "mixed")}}
    interface = pd.DataFrame(columns=["scene", "method", "pair", "phase_a", "phase_b", "gap_thickness_d",
                                      "overlap_thickness_d", "interface_area"])
    md, claims = report_markdown(summary, interface, health, figures={}, config=config,
                                 scenes={s: scene(s) for s in ("jet", "mixed")}, runtimes=pd.DataFrame(),
                                 measure=MeasureParams(), machine={"cpu": "x", "cores": 2, "os": "y", "python": "3"},
                                 packages={}, generated="now")
    section = md.split("### Spray and settling", 1)[1].split("\n## ", 1)[0]
    per_scene, over_time = section.split("Over time", 1)
    rows = {ln.split("|")[1].strip(): [c.strip() for c in ln.strip().strip("|").split("|")]
            for ln in per_scene.splitlines() if ln.startswith("| jet") or ln.startswith("| mixed")}
    # scene, impact, spray max, at, inflow end, spray max after both, last, target, settled, wrong-order last,
    # lost max, lost last
    assert rows["jet"] == ["jet", "1.5", "0.08", "3", "3.5", "0.03", "0.01", "after the pour only", "3.5", "0.03",
                           "0", "0"]
    assert rows["mixed"] == ["mixed", "0.5", "0.02", "1", "0", "0.02", "0.01", "met", "not settled by 5 s", "0.5",
                             "3", "1"]
    assert len([ln for ln in over_time.splitlines() if ln.startswith("| jet |")]) == 11   # every 0.5 s
    assert "| jet | 3 | 0.08 | light 0.12, heavy 0.04 | 0.12 | 0 | 360 |" in over_time
    c6 = next(c for c in claims if c.number == 6)
    assert "jet: wrong-order pairs 0.9 -> 0.03, settled (below 0.1 for good) at t = 3.5 s" in c6.measured
    assert "mixed: wrong-order pairs 0.5 -> 0.5, not settled by the end (t = 5 s)" in c6.measured
    assert "particles lost 3" in c6.measured and c6.verdict == PARTLY   # jet layered, mixed not


def test_compression_over_the_steps_and_the_frames(tables):
    _, s = tables
    # the simulator's record: the largest of every frame's largest over its steps, and the steps to the end
    assert q(s, "jet", "density_error_max_steps") == pytest.approx(0.09)
    assert q(s, "jet", "steps_final") == 1000
    # a file without the record: not available, not zero
    assert np.isnan(q(s, "mixed", "density_error_max_steps")) and np.isnan(q(s, "mixed", "steps_final"))
    # over the frames: the worst phase's max, and its 99th percentile in the last frame (the largest)
    assert q(s, "jet", "density_error_max") == pytest.approx(0.02)
    assert q(s, "jet", "density_error_p99_max") == pytest.approx(0.022)
