"""The workflow survives interruption: snakemake killed mid-simulation, rerun, the same bits."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from h5_compare import frames_equal

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow

SCENE = "cylinder_3phase"


def config(tmp_path, results):
    cfg = yaml.safe_load((ROOT / "config" / "smoke.yaml").read_text())
    cfg["results"] = str(results)
    # Long enough that the kill lands mid-run: the smoke cylinder to 0.6 s took 4 s once
    # the list build got faster, and finished before the Ctrl-C.
    cfg["scenes"][SCENE]["end"] = 2.0
    cfg["scenes"][SCENE]["extract_times"] = [2.0]
    path = tmp_path / f"{Path(results).name}.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path, cfg


def _default_sigint():
    # A shell without job control starts `cmd &` with SIGINT ignored, and children inherit
    # that: CI started in the background would make snakemake deaf to the test's Ctrl-C.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def snakemake(path, target, **kw):
    # The target first: --configfile takes every value that follows it.
    return subprocess.Popen([sys.executable, "-m", "snakemake", str(target), "-j1", "--configfile", str(path)],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True, preexec_fn=_default_sigint, **kw)


def test_killed_snakemake_resumes_the_simulation_bitwise(tmp_path):
    ref_cfg, _ = config(tmp_path, tmp_path / "ref")
    ref_target = tmp_path / "ref" / "simulate" / f"{SCENE}.h5"
    p = snakemake(ref_cfg, ref_target)
    out, _ = p.communicate(timeout=600)
    assert p.returncode == 0, out[-3000:]

    path, _ = config(tmp_path, tmp_path / "killed")
    target = tmp_path / "killed" / "simulate" / f"{SCENE}.h5"
    parts = Path(f"{target}.part.h5.parts")
    p = snakemake(path, target)
    deadline = time.monotonic() + 600
    while not (parts / "step_000002.h5").exists():  # a few frames written, the run still going
        assert p.poll() is None, "the simulation finished before it could be interrupted"
        assert time.monotonic() < deadline
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGINT)  # Ctrl-C to snakemake and its job
    out, _ = p.communicate(timeout=120)
    assert p.returncode != 0 and not target.exists(), out[-3000:]
    assert (parts / "checkpoint.npz").exists()

    p = snakemake(path, target)
    out, _ = p.communicate(timeout=600)
    assert p.returncode == 0, out[-3000:]
    log = (tmp_path / "killed" / "logs" / "simulate" / f"{SCENE}.log").read_text()
    assert "resum" in log.lower(), log
    assert frames_equal(ref_target, target) == 21  # t = 0 .. 2 s every 0.1 s


def test_scene_comment_keeps_the_simulation_and_a_changed_value_reruns_it(tmp_path):
    # The simulate rule reads the scene file as `ancient` input with its content's digest as a
    # parameter: a comment (a newer mtime) plans no job, a changed value plans the simulation.
    scene = tmp_path / "scene.yaml"
    scene.write_text((ROOT / "config" / "scenes" / f"{SCENE}.yaml").read_text())
    cfg = yaml.safe_load((ROOT / "config" / "smoke.yaml").read_text())
    cfg["results"] = str(tmp_path / "results")
    cfg["scenes"] = {SCENE: {**cfg["scenes"][SCENE], "file": str(scene), "end": 0.05, "extract_times": [0.05]}}
    path = tmp_path / "cfg.yaml"
    path.write_text(yaml.safe_dump(cfg))
    target = tmp_path / "results" / "simulate" / f"{SCENE}.h5"

    def planned():
        r = subprocess.run([sys.executable, "-m", "snakemake", str(target), "-n", "--configfile", str(path)],
                           cwd=ROOT, capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
        return "rule simulate" in r.stdout + r.stderr

    p = snakemake(path, target)
    out, _ = p.communicate(timeout=600)
    assert p.returncode == 0, out[-3000:]
    assert not planned()
    time.sleep(1.1)  # a strictly newer mtime on any file system
    scene.write_text(scene.read_text() + "\n# a comment added after the run\n")
    assert scene.stat().st_mtime > target.stat().st_mtime
    assert not planned()
    raw = yaml.safe_load(scene.read_text())
    raw["phases"][0]["viscosity"] = 2 * raw["phases"][0]["viscosity"]
    scene.write_text(yaml.safe_dump(raw))
    assert planned()
