#!/usr/bin/env python
"""Simulation speed: our multiphase WCSPH against SPlisHSPlasH's WCSPH, back to back.

The same two-phase dam break as the peer script (benchmarks/peers/splishsplash_wcsph.py):
a tank 3 nx d long, heavy block (1000) at one end and light block (200) at the other, each
nx x ny x nz particles at d = 0.1 m, h = 0.2 m, cubic spline, Akinci boundary particles,
a fixed time step of 5e-4 s, 2 threads. Our solver runs with interfacial tension off and
on (the peer has no inter-phase tension). Every repetition runs ours and the peer each in a
fresh process, interleaved (this VM's speed varies by up to 30% from one process to the
next, so one process decides nothing); the ratio is of the medians over the repetitions.
Prints particle-steps per second and the ratio, and writes benchmarks/results/sph.json.

    python benchmarks/bench_sph.py                  # 20k, 126k, 252k, 3 repetitions
    python benchmarks/bench_sph.py --sizes 126000 --repeat 5
    python benchmarks/bench_sph.py --sizes 20000 --steps 50 --smoke

Time to solution (``--time-to-solution``): our DFSPH (tension on) against SPlisHSPlasH's
DFSPH (peers/splishsplash_dfsph.py, no tension) on the same blocks, each a whole run of
``--end`` simulated seconds in a fresh process (construction to the end, numba cache warm,
compilation excluded; wall seconds, and the CPU seconds of all the process's threads, which
a crowded machine moves less than the wall time), with each tool's steps, iterations and largest density error
max(rho/rho0) - 1 over every particle and step; written under "time_to_solution" in
results/sph.json.

    python benchmarks/bench_sph.py --time-to-solution --sizes 20000 126000 --repeat 3

The comparison is at the same *largest* density error (issue 25: at most 1.5%), taken from
``SETTLE`` on for both (the peer's blocks start overlapping its walls). The two tolerances do
not mean the same: ours (``--tolerance``, physics.max_density_error) bounds the largest
linearised compression of every step, the peer's maxError (``--peer-max-error``) its *mean*
compression, so at equal settings the peer's largest error is several times ours. Each side
is therefore run at the setting that brings its own largest error to the bound (found with
``--sweep`` runs, stored under ``time_to_solution_sweep``: the peer's maxError and
``--peer-cfl-factor``, our tolerance), and those settings are the ones in
benchmarks/README.md's table.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _blocks import block_dims  # noqa: E402
from _machine import machine_info  # noqa: E402

D = 0.1
DT = 5e-4
#: Time to solution: the largest density error is also taken from this time on [s] (the
#: peer's blocks start overlapping its walls, with 12.6% compression in its first step).
SETTLE = 0.1


def our_scene(n_total: int, tension: float):
    """The benchmark's two-block dam break (the peer's particles, :func:`block_dims`).

    Parameters
    ----------
    n_total : int
        Particles wanted, both blocks together.
    tension : float
        Interfacial tension sigma [N/m]; 0 switches it off.

    Returns
    -------
    Scene
    """
    from mpfluids.scene import scene_from_dict

    nx, ny, nz = block_dims(n_total // 2)  # peer's y (up) is our z
    L, W, H = 3 * nx * D, nz * D, 1.5 * ny * D
    return scene_from_dict({
        "particle_diameter": D, "support_radius": 2 * D,
        "container": {"shape": "box", "min": [0, 0, 0], "max": [L, W, H]},
        "phases": [{"name": "heavy", "rest_density": 1000.0, "viscosity": 0.01},
                   {"name": "light", "rest_density": 200.0, "viscosity": 0.01}],
        "fluid": [{"phase": "heavy", "shape": "box", "min": [0, 0, 0], "max": [nx * D, W, ny * D]},
                  {"phase": "light", "shape": "box", "min": [L - nx * D, 0, 0], "max": [L, W, ny * D]}],
        "physics": {"gravity": [0, 0, -9.81], "speed_of_sound": 60.0, "interfacial_tension": tension,
                    "cfl": 0.4, "max_time_step": DT},
        "time": {"end": 100.0, "frame_interval": 100.0},
    }, source=f"bench-{n_total}")


def tts_scene(n_total: int, tension: float, tolerance: float, end: float, cfl: float = 0.4):
    """:func:`our_scene` with the dfsph solver to ``end`` [s], no fixed step cap, one frame at the end.

    ``cfl``: physics.cfl (the dfsph step moves the fastest particle min(cfl, 0.15) d).
    """
    from mpfluids.scene import scene_from_dict

    raw = json.loads(json.dumps(our_scene(n_total, tension).raw))
    raw["physics"].pop("max_time_step")
    raw["physics"].update(pressure_solver="dfsph", max_density_error=tolerance, cfl=cfl)
    raw["time"] = {"end": end, "frame_interval": end}
    return scene_from_dict(raw, source=f"bench-tts-{n_total}")


def run_ours_tts(n_total: int, tension: float, tolerance: float, end: float, cfl: float = 0.4) -> dict:
    """One whole DFSPH run of :func:`tts_scene`: wall time from construction to the end."""
    from mpfluids.sph.simulate import Simulator

    t0, c0 = time.perf_counter(), time.process_time()
    sim = Simulator(tts_scene(n_total, tension, tolerance, end, cfl))
    late = 0.0  # the largest error from t >= SETTLE on, as the peer script measures it too
    while sim.t < end * (1 - 1e-9):  # Simulator.run without frames
        sim.prepare()
        if sim.t >= SETTLE and sim.step_count:
            late = max(late, float(sim.delta[:sim.n].max()) / sim.delta_lattice - 1.0)
        sim.advance(end - sim.t)
    sim.prepare()  # the final state's densities (counted in the largest errors)
    late = max(late, float(sim.delta[:sim.n].max()) / sim.delta_lattice - 1.0)
    st = sim.stats
    st.steps = sim.step_count
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    assert np.all(np.isfinite(sim.x[:sim.n])), "our run went unstable"
    return {"tool": "mpfluids", "method": "DFSPH", "n_particles": sim.n, "tension": tension, "end": end,
            "max_density_error_target": tolerance, "cfl": cfl, "wall_s": round(wall, 3),
            "cpu_s": round(cpu, 3), "steps": st.steps,
            "density_iterations_per_step": round(st.density_iterations / max(st.steps, 1), 2),
            "divergence_iterations_per_step": round(st.divergence_iterations / max(st.steps, 1), 2),
            "retried_steps": st.retried_steps, "capped_solves": st.capped_solves, "corrections": st.corrections,
            "max_density_error": round(st.max_compression, 5), "max_density_error_after_settle": round(late, 5),
            "settle_s": SETTLE}


def run_peer_tts(n_total: int, end: float, max_error: float, cfl_factor: float = 0.5, threads: int = 2) -> dict | None:
    """SPlisHSPlasH's DFSPH on the same blocks (``peers/splishsplash_dfsph.py``, a subprocess)."""
    script = HERE / "peers" / "splishsplash_dfsph.py"
    env = {**os.environ, "OMP_NUM_THREADS": str(threads), "LD_PRELOAD": "libGLdispatch.so.0"}
    cmd = [sys.executable, str(script), "--n", str(n_total), "--end", str(end), "--max-error", str(max_error),
           "--cfl-factor", str(cfl_factor)]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    for line in proc.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[len("RESULT "):])
    print(f"SPlisHSPlasH did not run (exit {proc.returncode}): {proc.stderr[-400:]}", file=sys.stderr)
    return None


def time_to_solution(a) -> list:
    """Interleaved whole runs of ours and the peer per size; medians of ``a.repeat`` (default 3)."""
    repeat = a.repeat or 3
    rows = []
    for n in a.sizes:
        ours, peer = [], []
        for _ in range(repeat):
            if not a.no_ours:
                cmd = [sys.executable, str(Path(__file__).resolve()), "--tts-ours-only", "--sizes", str(n), "--end",
                       str(a.end), "--tolerance", str(a.tolerance), "--cfl", str(a.cfl), "--threads", str(a.threads)]
                load0 = _loadavg()
                proc = subprocess.run(cmd, capture_output=True, text=True)
                line = [x for x in proc.stdout.splitlines() if x.startswith("RESULT ")]
                if not line:
                    raise RuntimeError(f"our run failed (exit {proc.returncode}): {proc.stderr[-2000:]}")
                ours.append(json.loads(line[0][len("RESULT "):]) | {"loadavg_start": load0, "loadavg": _loadavg()})
            if not a.no_peer:
                load0 = _loadavg()
                res = run_peer_tts(n, a.end, a.peer_max_error, a.peer_cfl_factor, a.threads)
                if res is not None:
                    peer.append(res | {"loadavg_start": load0, "loadavg": _loadavg()})
        row = {"n_requested": n, "repeat": repeat, "ours": _median_of(ours, "wall_s") if ours else None,
               "splishsplash": _median_of(peer, "wall_s") if peer else None,
               # every run whole (seconds, steps, iterations, largest errors, load), not only the medians
               "ours_runs": ours, "splishsplash_runs": peer}
        if row["splishsplash"] and row["ours"]:
            row["speedup_vs_peer"] = round(row["splishsplash"]["wall_s"] / row["ours"]["wall_s"], 3)
        rows.append(row)
        o, p = row["ours"] or {}, row["splishsplash"] or {}
        print(f"{n:>8d} particles, {a.end:g} s: ours {o.get('wall_s', float('nan')):.1f} s ({o.get('steps')} steps, "
              f"largest error {o.get('max_density_error')}, from {SETTLE:g} s {o.get('max_density_error_after_settle')}), "
              f"SPlisHSPlasH {p.get('wall_s', float('nan')):.1f} s ({p.get('steps')} steps, largest error "
              f"{p.get('max_density_error')}, from {SETTLE:g} s {p.get('max_density_error_after_settle')}), "
              f"speedup {row.get('speedup_vs_peer', float('nan')):.2f} (medians of {repeat})", flush=True)
    return rows


def _loadavg() -> str:
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return ""


def step_times(sim, steps: int) -> np.ndarray:
    """Wall time of each of ``steps`` further steps of ``sim`` (a Simulator).

    Returns
    -------
    ndarray of float64, shape (steps,)
        Seconds per step.
    """
    times = np.empty(steps)
    for k in range(steps):
        t0 = time.perf_counter()
        sim.step()
        times[k] = time.perf_counter() - t0
    return times


def run_ours(n_total: int, steps: int, warmup: int, tension: float) -> dict:
    """Time ``steps`` steps of :func:`our_scene` after ``warmup`` untimed ones.

    Returns
    -------
    dict
        ``n_particles``, ``dt`` [s], median and mean step [ms], ``particle_steps_per_s``.
    """
    from mpfluids.sph.simulate import Simulator

    sim = Simulator(our_scene(n_total, tension))
    for _ in range(warmup):  # compile (or load the cache) and settle caches
        sim.step()
    times = step_times(sim, steps)
    assert np.all(np.isfinite(sim.x[:sim.n])), "our run went unstable"
    return {"tool": "mpfluids", "n_particles": sim.n, "tension": tension, "dt": sim.last_dt,
            "step_ms_median": 1e3 * float(np.median(times)), "step_ms_mean": 1e3 * float(times.mean()),
            "particle_steps_per_s": sim.n / float(np.median(times))}


def run_peer(n_total: int, steps: int, warmup: int) -> dict | None:
    """The same blocks in SPlisHSPlasH's WCSPH (``peers/splishsplash_wcsph.py``, a subprocess).

    Returns
    -------
    dict or None
        The peer's RESULT line plus ``particle_steps_per_s``; None if it did not run.
    """
    script = HERE / "peers" / "splishsplash_wcsph.py"
    env = {**os.environ, "OMP_NUM_THREADS": "2", "LD_PRELOAD": "libGLdispatch.so.0"}
    cmd = [sys.executable, str(script), "--n", str(n_total), "--steps", str(steps), "--warmup", str(warmup),
           "--dt", str(DT)]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    for line in proc.stdout.splitlines():
        if line.startswith("RESULT "):
            res = json.loads(line[len("RESULT "):])
            res["particle_steps_per_s"] = res["n_particles"] / (res["step_ms_median"] / 1e3)
            return res
    print(f"SPlisHSPlasH did not run (exit {proc.returncode}): {proc.stderr[-400:]}", file=sys.stderr)
    return None


def run_ours_process(n_total: int, steps: int, warmup: int, threads: int) -> dict:
    """:func:`run_ours` with tension off and on, in a fresh Python process.

    Returns
    -------
    dict
        ``{"ours_tension_off": ..., "ours_tension_on": ...}``, each as :func:`run_ours`.
    """
    cmd = [sys.executable, str(Path(__file__).resolve()), "--ours-only", "--sizes", str(n_total), "--steps", str(steps),
           "--warmup", str(warmup), "--threads", str(threads)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    for line in proc.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[len("RESULT "):])
    raise RuntimeError(f"our benchmark process failed (exit {proc.returncode}): {proc.stderr[-2000:]}")


def _median_of(runs: list, key: str) -> dict:
    """The run whose ``key`` is the median (the lower middle one for an even count), with every run's value."""
    ordered = sorted(runs, key=lambda r: r[key])
    med = dict(ordered[(len(ordered) - 1) // 2])
    med["runs_" + key] = [r[key] for r in runs]
    return med


def _mps(res: dict) -> str:
    return ", ".join(f"{v / 1e6:.3f}" for v in res["runs_particle_steps_per_s"])


def main(argv=None):
    """Command line (``--help``); writes ``results/sph.json`` unless ``--smoke``; returns the rows (list of dict)."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[20_000, 126_000, 252_000])
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--warmup", type=int, default=10)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--no-peer", action="store_true")
    ap.add_argument("--no-ours", action="store_true", help="time to solution: the peer's runs only")
    ap.add_argument("--repeat", type=int, default=None, help="repetitions, each in fresh processes (default 3, smoke 1)")
    ap.add_argument("--smoke", action="store_true", help="tiny run in this process, no result file")
    ap.add_argument("--ours-only", action="store_true", help=argparse.SUPPRESS)  # the child of run_ours_process
    ap.add_argument("--out", type=Path, default=HERE / "results" / "sph.json")
    ap.add_argument("--time-to-solution", action="store_true", help="whole DFSPH runs against SPlisHSPlasH's DFSPH")
    ap.add_argument("--end", type=float, default=1.0, help="time to solution: simulated seconds")
    ap.add_argument("--tolerance", type=float, default=0.01, help="time to solution: our physics.max_density_error")
    ap.add_argument("--peer-max-error", type=float, default=1.0, help="time to solution: the peer's MAX_ERROR [%%]")
    ap.add_argument("--cfl", type=float, default=0.4,
                    help="time to solution: our physics.cfl (the step moves the fastest particle min(cfl, 0.15) d)")
    ap.add_argument("--peer-cfl-factor", type=float, default=0.5,
                    help="time to solution: the peer's cflFactor (its step is cflFactor 0.4 d / |v + a dt|_max; default 0.5, its own)")
    ap.add_argument("--tts-ours-only", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--sweep", action="store_true",
                    help="time to solution: append the rows to time_to_solution_sweep instead of replacing "
                         "time_to_solution (settings tried to find the same largest error on both sides)")
    a = ap.parse_args(argv)
    from mpfluids.parallel import set_threads

    set_threads(a.threads)
    if a.tts_ours_only:
        (n,) = a.sizes
        print("RESULT " + json.dumps(run_ours_tts(n, 0.5, a.tolerance, a.end, a.cfl)), flush=True)
        return []
    if a.time_to_solution:
        rows = time_to_solution(a)
        if not a.smoke:
            doc = json.loads(a.out.read_text()) if a.out.exists() else {"benchmark": "sph"}
            entry = {"threads": a.threads, "end": a.end, "tolerance": a.tolerance, "cfl": a.cfl,
                     "peer_max_error_percent": a.peer_max_error, "peer_cfl_factor": a.peer_cfl_factor,
                     "machine": machine_info(), "rows": rows}
            if a.sweep:  # a setting tried on the way to the same accuracy: kept beside the comparison
                doc.setdefault("time_to_solution_sweep", []).append(entry)
            else:
                doc["time_to_solution"] = entry
            a.out.write_text(json.dumps(doc, indent=1))
        return rows
    if a.ours_only:
        (n,) = a.sizes
        print("RESULT " + json.dumps({"ours_tension_off": run_ours(n, a.steps, a.warmup, 0.0),
                                      "ours_tension_on": run_ours(n, a.steps, a.warmup, 0.5)}), flush=True)
        return []
    repeat = a.repeat or (1 if a.smoke else 3)
    if repeat < 1:
        ap.error(f"--repeat must be at least 1, got {repeat}")
    rows = []
    for n in a.sizes:
        ours_runs, peer_runs = [], []
        for _ in range(repeat):  # interleaved: ours and the peer see the same machine
            if a.smoke:
                ours_runs.append({"ours_tension_off": run_ours(n, a.steps, a.warmup, 0.0),
                                  "ours_tension_on": run_ours(n, a.steps, a.warmup, 0.5)})
            else:
                ours_runs.append(run_ours_process(n, a.steps, a.warmup, a.threads))
            if not a.no_peer:
                res = run_peer(n, a.steps, a.warmup)
                if res is not None:
                    peer_runs.append(res)
        row = {"n_requested": n, "repeat": repeat}
        for key in ("ours_tension_off", "ours_tension_on"):
            row[key] = _median_of([r[key] for r in ours_runs], "particle_steps_per_s")
        row["splishsplash"] = _median_of(peer_runs, "particle_steps_per_s") if peer_runs else None
        peer = row["splishsplash"]["particle_steps_per_s"] if row["splishsplash"] else float("nan")
        for key in ("ours_tension_off", "ours_tension_on"):
            row[key]["ratio_vs_peer"] = row[key]["particle_steps_per_s"] / peer
        rows.append(row)
        print(f"{row['ours_tension_off']['n_particles']:>8d} particles: ours {row['ours_tension_off']['particle_steps_per_s'] / 1e6:.3f} M/s "
              f"(tension on {row['ours_tension_on']['particle_steps_per_s'] / 1e6:.3f}), SPlisHSPlasH {peer / 1e6:.3f} M/s, "
              f"ratio {row['ours_tension_off']['ratio_vs_peer']:.2f} / {row['ours_tension_on']['ratio_vs_peer']:.2f}"
              f" (medians of {repeat}; M/s per run: off {_mps(row['ours_tension_off'])}, on {_mps(row['ours_tension_on'])}, "
              f"peer {_mps(row['splishsplash']) if row['splishsplash'] else '-'})", flush=True)
    if not a.smoke:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(json.dumps({"benchmark": "sph", "threads": a.threads, "dt": DT, "repeat": repeat,
                                     "machine": machine_info(), "rows": rows}, indent=1))
    return rows


if __name__ == "__main__":
    main()
