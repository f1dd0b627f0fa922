"""The first `mpfluids` commands after an install: whole commands with an empty numba cache.

    python benchmarks/cold_start.py [--runs 3] [--only extract] [--compare] [--json FILE]
    python benchmarks/cold_start.py --runs 3 --compare --json benchmarks/results/cold_start.json

runs each of issue 23's commands ``--runs`` times as its own process (``python -m
mpfluids.cli``, as the ``mpfluids`` script does), each time with a new empty
``NUMBA_CACHE_DIR``, and prints the median wall time, the spread and the one-minute load
average at each start (on a shared machine the load says how far to trust a figure):

- ``simulate``: a 480-particle two-phase box with interfacial tension to 0.1 s (103 steps);
- ``extract``: one frame of the two-phase SPlisHSPlasH dam break in ``tests/data`` (the
  README's example, default method);
- ``--help``, ``extract --help`` and an argument error, which must not compile or import numba.

A first run compiles with helper processes on the spare cores (:mod:`mpfluids.startup`);
``--compare`` also times simulate and extract without them (``MPFLUIDS_COMPILE_AHEAD=0``),
each right after the run with them.

    python benchmarks/cold_start.py --record [NAME ...]

records the compile helpers' manifests again (``extract-<method>`` of every method and the
simulate runs of ``RECORDED_SIMULATIONS``, or the NAMEs given), each from a run with an empty cache, into
``src/mpfluids/manifests/``; tests/test_startup.py says when they are stale.

    python benchmarks/cold_start.py --kernels simulate scene.yaml --out /tmp/o.h5 --quiet

runs one command in this process instead, with an empty cache of its own, and lists per
compiled function the wall and CPU seconds numba spent compiling it (its ``numba:compile``
events; a kernel's time includes the functions it calls, which are listed too). ``[par]``
marks ``parallel=True`` variants.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: The small scene of the ``simulate`` figure: 480 particles of two phases, tension on.
SMALL_SCENE = """\
particle_diameter: 0.1
container: {shape: box, min: [0, 0, 0], max: [1.2, 0.6, 1.0]}
phases:
  - {name: light, rest_density: 200, viscosity: 0.01, color: [0.2, 0.4, 1.0]}
  - {name: heavy, rest_density: 1000, viscosity: 0.01, color: [1.0, 0.8, 0.1]}
fluid:
  - {phase: heavy, shape: box, min: [0, 0, 0], max: [0.5, 0.6, 0.8]}
  - {phase: light, shape: box, min: [0.7, 0, 0], max: [1.2, 0.6, 0.8]}
physics: {gravity: [0, 0, -9.81], speed_of_sound: 40, interfacial_tension: 0.5, cfl: 0.4}
time: {end: 0.1, frame_interval: 0.05}
"""

_VTK = "tests/data/splishsplash/vtk/ParticleData_{}_{{}}.vtk"


def commands(work: Path) -> dict[str, list[str]]:
    """The timed commands (arguments of ``mpfluids``), their outputs under ``work``."""
    scene = work / "small_scene.yaml"
    scene.write_text(SMALL_SCENE)
    return {
        "simulate (480 particles, 0.1 s)": ["simulate", str(scene), "--out", str(work / "out.h5"), "--quiet"],
        "extract (one SPlisHSPlasH frame, default method)": [
            "extract", "heavy=" + _VTK.format("heavy"), "light=" + _VTK.format("light"), "--particle-radius", "0.05",
            "--up", "y", "--frame", "5", "--out", str(work / "meshes"), "--quiet"],
        "--help": ["--help"],
        "extract --help": ["extract", "--help"],
        "extract, argument error": ["extract", "x.h5", "--out", str(work / "o"), "--iso", "1.0"],
    }


def time_cold(args: list[str], work: Path, *, ahead: bool = True) -> tuple[float, float, int]:
    """Wall seconds, the load average at the start and the exit code of one run with an empty
    cache (``ahead``: with mpfluids.startup's helpers, as a user's first run has them)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=tempfile.mkdtemp(prefix="cache_", dir=work),
               MPFLUIDS_COMPILE_AHEAD="1" if ahead else "0",
               PYTHONPATH=os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]))
    load = os.getloadavg()[0]
    t = time.perf_counter()
    rc = subprocess.run([sys.executable, "-m", "mpfluids.cli", *args], cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                        stderr=subprocess.DEVNULL).returncode
    return time.perf_counter() - t, load, rc


def measure(runs: int, only: str = "", compare: bool = False) -> dict:
    """Each command (whose name contains ``only``) ``runs`` times, in turn (so that a change of
    load touches them alike); prints each run as it ends. ``compare``: each kernel command also
    without the compile helpers (``MPFLUIDS_COMPILE_AHEAD=0``), right after it."""
    with tempfile.TemporaryDirectory(prefix="mpfluids_cold_") as tmp:
        names = [name for name in commands(Path(tmp)) if only in name]
        if compare:
            names = [v for name in names for v in ((name, name + ", no helpers") if name.split()[0] in
                                                   ("simulate", "extract") and "error" not in name and "--help" not in name else (name,))]
        got = {name: [] for name in names}
        for k in range(runs):
            # Outputs of each run in a folder of their own: extract skips the frames it finds written.
            for v, name in enumerate(names):
                # (and of each variant: both read the same inputs, each writes its own outputs)
                work = Path(tmp) / f"run_{k + 1}" / str(v)
                work.mkdir(parents=True)
                args = commands(work)[name.removesuffix(", no helpers")]
                got[name].append(time_cold(args, work, ahead=not name.endswith(", no helpers")))
                wall, load, rc = got[name][-1]
                print(f"run {k + 1}: {name}: {wall:.2f} s (load {load:.1f}, exit {rc})", flush=True)
    out = {}
    for name, rows in got.items():
        wall = [r[0] for r in rows]
        out[name] = {"median_s": statistics.median(wall), "min_s": min(wall), "max_s": max(wall),
                     "load": [round(r[1], 1) for r in rows], "exit_codes": sorted({r[2] for r in rows})}
    return out


def compiled_kernels(argv: list[str]) -> int:
    """Run one command in this process with an empty cache; list what numba compiled."""
    os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="mpfluids_cold_")
    from numba.core import event

    wall, cpu, started = collections.defaultdict(float), collections.defaultdict(float), {}

    class Compiles(event.Listener):
        def on_start(self, ev):
            started[id(ev.data["dispatcher"]), str(ev.data["args"])] = time.perf_counter(), time.process_time()

        def on_end(self, ev):
            d = ev.data["dispatcher"]
            t0 = started.pop((id(d), str(ev.data["args"])), None)
            if t0 is not None:
                par = " [par]" if d.targetoptions.get("parallel") else ""
                key = f"{d.py_func.__module__}.{d.py_func.__qualname__}{par}"
                wall[key] += time.perf_counter() - t0[0]
                cpu[key] += time.process_time() - t0[1]

    event.register("numba:compile", Compiles())
    t, c = time.perf_counter(), time.process_time()
    from mpfluids.cli import main as mpfluids

    rc = mpfluids(argv)
    print(f"exit {rc}: {time.perf_counter() - t:.1f} s wall, {time.process_time() - c:.1f} s CPU, "
          f"{len(wall)} functions compiled, load {os.getloadavg()[0]:.1f}")
    print("   wall      CPU  function")
    for name, s in sorted(wall.items(), key=lambda kv: -cpu[kv[0]]):
        print(f"{s:7.2f}  {cpu[name]:7.2f}  {name}")
    return rc


#: The scenes whose runs the simulate manifests are recorded from: ``SMALL_SCENE`` as it is (its
#: passes serial) and at d = 0.045 m (5,300 particles: prange passes), with each solver.
RECORDED_SIMULATIONS = {
    "simulate-wcsph-serial": SMALL_SCENE,
    "simulate-wcsph-parallel": SMALL_SCENE.replace("particle_diameter: 0.1", "particle_diameter: 0.045"),
    "simulate-dfsph-serial": SMALL_SCENE.replace("cfl: 0.4}", "cfl: 0.4, pressure_solver: dfsph}"),
    "simulate-dfsph-parallel": SMALL_SCENE.replace("particle_diameter: 0.1", "particle_diameter: 0.045")
    .replace("cfl: 0.4}", "cfl: 0.4, pressure_solver: dfsph}"),
}


def record_manifests(names: list[str]) -> int:
    """Record ``mpfluids.startup``'s manifests ``extract-<method>`` (the extract command of
    :func:`commands` with that method) and those of :data:`RECORDED_SIMULATIONS`, each in a
    process of its own with an empty cache."""
    for name in names:
        with tempfile.TemporaryDirectory(prefix="mpfluids_record_") as tmp:
            if name in RECORDED_SIMULATIONS:
                scene = Path(tmp) / "scene.yaml"
                scene.write_text(RECORDED_SIMULATIONS[name])
                args = ["simulate", str(scene), "--out", str(Path(tmp) / "out.h5"), "--quiet"]
                what = "mpfluids simulate (benchmarks/cold_start.py RECORDED_SIMULATIONS)"
            else:
                args = (commands(Path(tmp))["extract (one SPlisHSPlasH frame, default method)"]
                        + ["--method", name.removeprefix("extract-")])
                what = "mpfluids " + " ".join(args).replace(tmp, "$WORK")
            code = ("import sys; from mpfluids import startup; from mpfluids.cli import main; "
                    "startup.start_numba_target(); "
                    f"e = startup.record({name!r}, lambda: main(sys.argv[1:]), command_name={what!r}); "
                    "print(len(e), 'kernels')")
            env = dict(os.environ, MPFLUIDS_COMPILE_AHEAD="0", NUMBA_CACHE_DIR=str(Path(tmp) / "cache"),
                       PYTHONPATH=os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]))
            r = subprocess.run([sys.executable, "-c", code, *args], cwd=ROOT, env=env, capture_output=True, text=True)
            print(f"{name}: {r.stdout.strip().splitlines()[-1] if r.stdout.strip() else r.stderr[-500:]}")
            if r.returncode:
                return r.returncode
    return 0


def main(argv: list[str]) -> int:
    if argv[:1] == ["--kernels"]:
        return compiled_kernels(argv[1:])
    if argv[:1] == ["--record"]:
        from mpfluids.surface.params import METHODS

        return record_manifests(argv[1:] or [*(f"extract-{m}" for m in METHODS), *RECORDED_SIMULATIONS])
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=3, help="runs of each command (default 3)")
    ap.add_argument("--json", type=Path, help="also write the figures here")
    ap.add_argument("--only", default="", help="only the commands whose name contains this (e.g. extract)")
    ap.add_argument("--compare", action="store_true",
                    help="also run simulate and extract without the compile helpers (MPFLUIDS_COMPILE_AHEAD=0)")
    a = ap.parse_args(argv)
    res = measure(a.runs, a.only, a.compare)
    print(f"{'command':50s} {'median':>8s} {'min':>7s} {'max':>7s}  load at each start")
    for name, r in res.items():
        bad = "" if r["exit_codes"] in ([0], [2]) else f"  exit codes {r['exit_codes']}"
        print(f"{name:50s} {r['median_s']:7.2f}s {r['min_s']:6.2f}s {r['max_s']:6.2f}s  {r['load']}{bad}")
    if a.json:
        from _machine import machine_info

        a.json.write_text(json.dumps({"commands": res, "runs": a.runs, "machine": machine_info()}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
