"""Crash safety: a run killed with SIGKILL keeps its frames and resumes bitwise identically."""

import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest
import yaml

from h5_compare import frames_equal
from mpfluids.io.h5part import frame_count, read_frame
from mpfluids.scene import scene_from_dict
import mpfluids.pipeline.simulate as S
from mpfluids.pipeline.simulate import simulate_to_file
from mpfluids.sph.simulate import SimulationError, Simulator

from scene_cases import box_scene

SCENE = box_scene(
    container={"shape": "box", "min": [0, 0, 0], "max": [0.6, 0.4, 0.6]},
    phases=[{"name": "light", "rest_density": 300.0}, {"name": "heavy", "rest_density": 1000.0}],
    fluid=[{"phase": "light", "shape": "box", "min": [0, 0, 0], "max": [0.3, 0.4, 0.25]}],
    emitters=[{"phase": "heavy", "center": [0.45, 0.2, 0.5], "normal": [0, 0, -1], "radius": 0.1,
               "speed": 1.5, "start": 0.0, "max_particles": 150}],
    physics={"gravity": [0, 0, -9.81], "speed_of_sound": 30.0, "interfacial_tension": 0.5, "cfl": 0.4},
    time={"end": 0.4, "frame_interval": 0.02},
)

#: Both pressure solvers (the scene exercises emission, tension, two phases and, for dfsph,
#: the warm starts' permutation at sorts, their zeroing at emission and their checkpoint).
SOLVERS = ["wcsph", "dfsph"]


def scene_of(solver):
    return {**SCENE, "physics": {**SCENE["physics"], "pressure_solver": solver}}


def cli(*args, threads=2, parallel_from=None):
    """The command and environment of ``mpfluids *args``; ``parallel_from``: PARALLEL_MIN_PARTICLES there."""
    env = {**os.environ, "NUMBA_NUM_THREADS": str(threads)}
    if parallel_from is None:
        return [sys.executable, "-m", "mpfluids.cli", *map(str, args)], env
    code = (f"import mpfluids.parallel as p; p.PARALLEL_MIN_PARTICLES = {int(parallel_from)}; "
            "from mpfluids.cli import run; run()")
    return [sys.executable, "-c", code, *map(str, args)], env


@pytest.fixture(params=SOLVERS)
def scene_file(tmp_path, request):
    p = tmp_path / "scene.yaml"
    p.write_text(yaml.safe_dump(scene_of(request.param)))
    return p


@pytest.mark.slow
def test_sigkill_then_resume_is_bitwise_identical(scene_file, tmp_path):
    ref = tmp_path / "ref.h5"
    cmd, env = cli("simulate", scene_file, "--out", ref, "--quiet")
    subprocess.run(cmd, env=env, check=True, capture_output=True)

    out = tmp_path / "killed.h5"
    cmd, env = cli("simulate", scene_file, "--out", out, "--quiet")
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline:
        if out.exists():
            try:
                if frame_count(out) >= 6:
                    break
            except OSError:
                pass  # index being replaced
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    n_before = frame_count(out)  # readable after the kill
    assert 6 <= n_before < 21, n_before
    for k in range(n_before):
        assert read_frame(out, k).positions.shape[1] == 3

    cmd, env = cli("simulate", scene_file, "--out", out, "--resume", "--quiet")
    subprocess.run(cmd, env=env, check=True, capture_output=True)
    assert frames_equal(ref, out) == 21
    assert not (tmp_path / "killed.h5.parts").exists()  # gathered into one file


@pytest.mark.slow
def test_serial_passes_and_parallel_ones_at_one_and_two_threads_give_the_same_bits(scene_file, tmp_path):
    # The scene is below PARALLEL_MIN_PARTICLES: its passes run serial unless told otherwise.
    outs = []
    for k, (threads, parallel_from) in enumerate([(2, None), (1, 0), (2, 0)]):
        out = tmp_path / f"run{k}.h5"
        cmd, env = cli("simulate", scene_file, "--out", out, "--quiet", threads=threads, parallel_from=parallel_from)
        subprocess.run(cmd, env=env, check=True, capture_output=True)
        outs.append(out)
    assert frames_equal(outs[0], outs[1]) == frames_equal(outs[0], outs[2]) == 21


@pytest.mark.parametrize("solver", SOLVERS)
def test_resume_in_process_and_refusals(tmp_path, solver):
    sc = scene_from_dict(scene_of(solver), source="resume")
    ref = tmp_path / "ref.h5"
    simulate_to_file(sc, ref)
    # Interrupt after 5 frames by raising from the frame callback, as a crash would.
    out = tmp_path / "out.h5"
    # the checkpoint writer of the stage, patched to crash (S is mpfluids.pipeline.simulate)

    original = S._save_checkpoint

    def crash_after_five(sim, path):
        original(sim, path)
        if sim.next_frame == 5:
            raise KeyboardInterrupt

    S._save_checkpoint = crash_after_five
    try:
        with pytest.raises(KeyboardInterrupt):
            simulate_to_file(sc, out)
    finally:
        S._save_checkpoint = original
    assert frame_count(out) == 5
    simulate_to_file(sc, out, resume=True)
    assert frames_equal(ref, out) == 21
    # Finished: no checkpoint left, so a resume starts afresh (and says so).
    sim, stats = simulate_to_file(sc, out, resume=True, end_time=0.04)
    assert stats.note.startswith("no checkpoint in") and stats.note.endswith("starting from t = 0")
    assert frame_count(out) == 3 and read_frame(out, 0).time == 0.0
    # A checkpoint of another scene is refused.
    other = scene_from_dict({**scene_of(solver), "seed": 99, "jitter": 0.1}, source="other")
    with pytest.raises(KeyboardInterrupt):
        S._save_checkpoint = crash_after_five
        try:
            simulate_to_file(sc, out)
        finally:
            S._save_checkpoint = original
    with pytest.raises(SimulationError, match="another scene"):
        simulate_to_file(other, out, resume=True)


def test_resume_without_checkpoint_starts_from_zero(tmp_path, capsys):
    sc = scene_from_dict(SCENE, source="fresh")
    ref, out = tmp_path / "ref.h5", tmp_path / "never_started.h5"
    _, plain = simulate_to_file(sc, ref, end_time=0.06)
    assert plain.note == ""
    _, stats = simulate_to_file(sc, out, resume=True, end_time=0.06)
    where = str(tmp_path / "never_started.h5.parts")
    assert stats.note == f"no checkpoint in {where}: starting from t = 0"
    assert stats.note in capsys.readouterr().err
    assert frames_equal(ref, out) == 4  # t = 0, 0.02, 0.04, 0.06: the run a plain start gives


def test_set_threads_caps_at_numba_threads():
    import numba

    from mpfluids.parallel import set_threads

    before = numba.get_num_threads()
    try:
        assert set_threads(10**6) == numba.config.NUMBA_NUM_THREADS == numba.get_num_threads()
        assert set_threads(1) == 1 == numba.get_num_threads()
        with pytest.raises(ValueError, match="positive"):
            set_threads(0)
    finally:
        numba.set_num_threads(before)


@pytest.mark.parametrize("limits, message", [
    ({"max_speed": 0.5}, r"speed .* beyond the limit 0\.5 m/s \(physics\.limits\.max_speed\)"),
    ({"max_density_error": 0.001}, r"density error .* beyond the limit 0\.001 \(physics\.limits\.max_density_error\)"),
    ({"min_time_step": 1.0}, r"time step .* collapsed below the floor 1 s \(physics\.limits\.min_time_step\)"),
])
def test_instability_stops_with_step_time_phase_particle(tmp_path, limits, message):
    data = {**SCENE, "physics": {**SCENE["physics"], "limits": limits}}
    sc = scene_from_dict(data, source="unstable")
    out = tmp_path / "u.h5"
    with pytest.raises(SimulationError, match=message) as info:
        simulate_to_file(sc, out)
    text = str(info.value)
    assert "at step" in text and "t = " in text and "of phase" in text and "particle id" in text
    # frames completed before the stop stay readable
    if frame_count(out) > 0:
        assert read_frame(out, 0).positions.shape[1] == 3


def test_nan_is_caught():
    sc = scene_from_dict(SCENE, source="nan")
    sim = Simulator(sc)
    sim.prepare()
    sim.v[3, 1] = np.nan
    with pytest.raises(SimulationError, match=r"non-finite velocity .* particle id \d+ of phase 'light'"):
        sim.advance()


@pytest.mark.slow
def test_soak_smoke_dam_break_ten_times_longer(tmp_path):
    # The smoke-sized two-phase dam break (scale 0.004, 0.2 s), run for ten times as long.
    from pathlib import Path

    from mpfluids.scene import load_scene

    root = Path(__file__).resolve().parents[2]
    sc = load_scene(root / "config" / "scenes" / "dam_break_2phase.yaml", overrides={"scale": 0.004})
    end = 10 * 0.2
    sim = Simulator(sc)
    n0 = sim.n
    worst = {"lost": 0, "finite": True}

    def on_frame(s, k):
        x = s.x[:s.n]
        worst["finite"] &= bool(np.all(np.isfinite(x)) and np.all(np.isfinite(s.v[:s.n])))
        worst["lost"] = max(worst["lost"], int(np.count_nonzero(~s.scene.container.contains(x, tol=0.5 * s.d))))

    sim.run(end_time=end, on_frame=on_frame)
    assert sim.t == pytest.approx(end)
    assert worst["finite"] and worst["lost"] == 0
    assert sim.n == n0 and np.bincount(sim.phase[:sim.n]).tolist() == np.bincount(Simulator(sc).phase[:n0]).tolist()
