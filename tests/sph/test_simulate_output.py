"""Simulation output: H5Part layout, CLI, determinism, emitter counts, conservation."""

import h5py
import numpy as np
import pytest
import yaml

from mpfluids.cli import main
from mpfluids.io.h5part import read_boundary, read_frame
from mpfluids.scene import scene_from_dict
from mpfluids.sph.simulate import Simulator

from scene_cases import box_scene

TWO_PHASE = dict(
    phases=[{"name": "light", "rest_density": 200.0, "viscosity": 0.01, "color": [0.2, 0.4, 1.0]},
            {"name": "heavy", "rest_density": 1000.0, "viscosity": 0.01, "color": [1.0, 0.8, 0.1]}],
    fluid=[{"phase": "light", "shape": "box", "min": [0, 0, 0], "max": [0.2, 0.5, 0.3]},
           {"phase": "heavy", "shape": "box", "min": [0.3, 0, 0], "max": [0.5, 0.5, 0.3]}],
    physics={"gravity": [0, 0, -9.81], "speed_of_sound": 30.0, "interfacial_tension": 0.5, "cfl": 0.4},
    time={"end": 0.06, "frame_interval": 0.02},
)


@pytest.fixture
def scene_file(tmp_path):
    p = tmp_path / "two_phase.yaml"
    p.write_text(yaml.safe_dump(box_scene(**TWO_PHASE)))
    return p


def test_cli_writes_h5part(scene_file, tmp_path, capsys):
    out = tmp_path / "frames.h5"
    assert main(["simulate", str(scene_file), "--out", str(out), "--quiet"]) == 0
    assert "particle-steps/s" in capsys.readouterr().out
    with h5py.File(out) as f:
        steps = sorted(k for k in f if k.startswith("Step#"))
        assert steps == ["Step#0", "Step#1", "Step#2", "Step#3"]
        for k in ("particle_diameter", "support_radius", "rest_density", "phase_names", "scene", "mpfluids_version"):
            assert k in f.attrs
        assert list(f.attrs["rest_density"]) == [200.0, 1000.0]
        assert [s.decode() if isinstance(s, bytes) else s for s in f.attrs["phase_names"]] == ["light", "heavy"]
        assert "heavy" in f.attrs["scene"]
        g = f["Step#2"]
        assert g.attrs["TimeValue"] == pytest.approx(0.04)
        n = g["x"].shape[0]
        for k in ("x", "y", "z", "vx", "vy", "vz", "phase", "density", "pressure"):
            assert g[k].shape == (n,)
        assert set(f["Boundary"]) >= {"x", "y", "z", "volume"}
    fr = read_frame(out)
    assert fr.time == pytest.approx(0.06) and np.bincount(fr.phase).tolist() == [240, 240]
    assert fr.velocities is not None and np.abs(fr.velocities).max() > 0
    bx, bv = read_boundary(out)
    assert len(bx) == len(bv) > 0 and np.all(bv > 0)


def test_rerun_is_bitwise_identical(scene_file, tmp_path):
    outs = [tmp_path / "a.h5", tmp_path / "b.h5"]
    for o in outs:
        assert main(["simulate", str(scene_file), "--out", str(o), "--quiet"]) == 0
    with h5py.File(outs[0]) as fa, h5py.File(outs[1]) as fb:
        for step in (k for k in fa if k.startswith("Step#")):
            for name in fa[step]:
                assert np.array_equal(fa[step][name][...], fb[step][name][...]), (step, name)


def test_emitter_injects_exact_count_of_its_phase():
    sc = scene_from_dict(box_scene(
        container={"shape": "box", "min": [0, 0, 0], "max": [0.6, 0.6, 0.6]},
        phases=[{"name": "water", "rest_density": 1000.0}, {"name": "oil", "rest_density": 300.0}],
        fluid=[],
        emitters=[{"phase": "oil", "center": [0.3, 0.3, 0.5], "normal": [0, 0, -1], "radius": 0.12,
                   "speed": 2.0, "start": 0.01, "max_particles": 100}],
        time={"end": 0.35, "frame_interval": 0.05}), source="emit")
    sim = Simulator(sc)
    counts = []
    sim.run(on_frame=lambda s, k: counts.append(s.n))
    # 9 disc sites per layer, a layer every d / speed = 0.025 s from t = 0.01 s.
    assert counts[0] == 0 and counts[1] == 9 * 2 and counts[-1] == 100
    f = sim.fields_by_id()
    assert np.all(f["phase"] == 1)
    assert np.all(f["z"] < 0.5)  # moved away from the disc downwards
    assert sim.capacity >= 100


def test_mass_and_particle_count_conserved_and_nothing_lost(tmp_path):
    sc = scene_from_dict(box_scene(**{**TWO_PHASE, "time": {"end": 0.3, "frame_interval": 0.1}}), source="t")
    sim = Simulator(sc)
    n0 = sim.n
    lost = []
    sim.run(on_frame=lambda s, k: lost.append(int(np.count_nonzero(~s.scene.container.contains(s.x[:s.n], tol=0.5 * s.d)))))
    f = sim.fields_by_id()
    assert sim.n == n0 and np.bincount(f["phase"]).tolist() == [240, 240]
    assert max(lost) == 0
    assert np.all(np.isfinite(f["x"])) and np.all(f["pressure"] >= 0)


class _Frames:
    """A writer that keeps what the simulator hands it."""

    def __init__(self):
        self.frames = []

    def write(self, time, fields, attrs=None):
        self.frames.append((time, attrs))


@pytest.mark.parametrize("solver", ["wcsph", "dfsph"])
def test_frames_record_steps_and_the_largest_compression_of_every_step(solver):
    data = box_scene(**TWO_PHASE)
    if solver == "dfsph":
        data["physics"] = {**data["physics"], "pressure_solver": "dfsph"}
    sim = Simulator(scene_from_dict(data, source="record"))
    # The twin: the compression of every state the steps produce, read off after each density pass.
    seen = []
    prepare = sim.prepare

    def recorded_prepare(**kw):
        prepare(**kw)
        n = sim.n
        seen.append((sim.step_count, float(np.max(sim.density[:n] / sim.rest_density[sim.phase[:n]])) - 1.0))

    sim.prepare = recorded_prepare
    out = _Frames()
    stats = sim.run(out)
    steps = [a["Steps"] for _, a in out.frames]
    assert steps[0] == 0 and steps[-1] == stats.steps and np.all(np.diff(steps) > 0)
    for k, (_, attrs) in enumerate(out.frames):
        lo = steps[k - 1] if k else -1
        want = max(c for s, c in seen if lo < s <= steps[k])
        assert attrs["MaxDensityError"] == want
    assert max(a["MaxDensityError"] for _, a in out.frames) > 0  # the run compresses
