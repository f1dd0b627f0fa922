#!/usr/bin/env python
"""Scaling: time per particle-step, time per extracted particle, peak memory per particle.

Sizes 10k, 40k, 160k, 640k of the bench_sph two-phase dam break (d = 0.1 m, h = 0.2 m,
fixed step 5e-4 s, 2 threads). Each size runs in its own process so the peak resident
memory (ru_maxrss) belongs to that size alone; the baseline (interpreter, numba, a
warm-up on a tiny scene) is subtracted before dividing by the particle count. The time of
one process on this (virtual) machine varies by up to 30% from one process to the next
while it is steady within one, so every size runs in ``--repeats`` processes, the sizes
interleaved, and the table gives the median over them (all values are kept in the JSON).

    python benchmarks/bench_scaling.py                 # writes benchmarks/results/scaling.json
    python benchmarks/bench_scaling.py --smoke         # 4k and 8k, a few steps
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


def one(n_total: int, steps: int, extract: bool, threads: int) -> dict:
    """Time per particle-step and memory per particle of one size (run in its own process).

    Parameters
    ----------
    n_total : int
        Particles.
    steps : int
        Timed steps.
    extract : bool
        Also time one surface extraction of the end state.
    threads : int
        numba threads.

    Returns
    -------
    dict
        ``n_particles``, ``seconds_per_step``, ``ns_per_particle_step``, RSS [MB],
        ``bytes_per_particle`` and, with ``extract``, ``extract_us_per_particle``.
    """
    import numpy as np

    from bench_sph import our_scene, step_times
    from mpfluids.parallel import set_threads
    from mpfluids.sph.simulate import Simulator

    set_threads(threads)
    warm = Simulator(our_scene(2000, 0.5))  # compile / load caches, outside the measurement
    for _ in range(3):
        warm.step()
    del warm
    base = _rss_mb()
    sim = Simulator(our_scene(n_total, 0.5))
    sim.step()
    times = step_times(sim, steps)
    sim_peak = _rss_mb()
    n = sim.n
    row = {"n_particles": n, "seconds_per_step": float(np.median(times)),
           "ns_per_particle_step": 1e9 * float(np.median(times)) / n,
           "peak_rss_mb": sim_peak, "baseline_rss_mb": base,
           "bytes_per_particle": (sim_peak - base) * 2**20 / n}
    if extract:
        from mpfluids.surface import extract_surfaces

        f = sim.fields_by_id()
        pos = np.column_stack([f["x"], f["y"], f["z"]])
        del sim
        extract_surfaces(pos[:2000], f["phase"][:2000], np.array([1000.0, 200.0]), method="symmetric",
                         particle_diameter=0.1, support_radius=0.2)  # warm-up
        t0 = time.perf_counter()
        extract_surfaces(pos, f["phase"], np.array([1000.0, 200.0]), method="symmetric",
                         particle_diameter=0.1, support_radius=0.2)
        dt = time.perf_counter() - t0
        row.update({"extract_seconds": dt, "extract_us_per_particle": 1e6 * dt / n, "peak_rss_after_extract_mb": _rss_mb()})
    return row


def main(argv=None):
    """Command line (``--help``): one subprocess per size; writes ``results/scaling.json``."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 40_000, 160_000, 640_000])
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=5, help="processes per size, sizes interleaved; medians reported")
    ap.add_argument("--no-extract", action="store_true")
    ap.add_argument("--one", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--smoke", action="store_true", help="4k and 8k particles, 3 steps, no result file")
    ap.add_argument("--out", type=Path, default=HERE / "results" / "scaling.json")
    a = ap.parse_args(argv)
    if a.one:
        print("ROW " + json.dumps(one(a.one, a.steps, not a.no_extract, a.threads)), flush=True)
        return 0
    sizes, steps, repeats = ([4000, 8000], 3, 1) if a.smoke else (a.sizes, a.steps, a.repeats)
    runs = {n: [] for n in sizes}
    for rep in range(repeats):
        for n in sizes:
            cmd = [sys.executable, __file__, "--one", str(n), "--steps", str(steps), "--threads", str(a.threads)]
            if a.no_extract:
                cmd.append("--no-extract")
            out = subprocess.run(cmd, capture_output=True, text=True)
            line = next((ln for ln in out.stdout.splitlines() if ln.startswith("ROW ")), None)
            if line is None:
                raise RuntimeError(f"size {n} failed: {out.stderr[-600:]}")
            row = json.loads(line[4:])
            runs[n].append(row)
            ext = f", extraction {row['extract_us_per_particle']:.2f} us/particle" if "extract_seconds" in row else ""
            print(f"[{rep + 1}/{repeats}] {row['n_particles']:>8d} particles: {row['ns_per_particle_step']:.0f} "
                  f"ns/particle-step, {row['bytes_per_particle']:.0f} B/particle peak{ext}", flush=True)
    rows = []
    for n in sizes:
        reps = runs[n]
        row = dict(reps[0])
        for key in ("seconds_per_step", "ns_per_particle_step", "bytes_per_particle", "peak_rss_mb",
                    "extract_seconds", "extract_us_per_particle", "peak_rss_after_extract_mb"):
            if key in row:
                row[key] = float(np.median([r[key] for r in reps]))
                row[key + "_all"] = [r[key] for r in reps]
        rows.append(row)
    ref = next((r for r in rows if r["n_particles"] >= 30_000), rows[0])
    for r in rows:
        r["time_ratio_vs_40k"] = r["ns_per_particle_step"] / ref["ns_per_particle_step"]
    if not a.smoke:
        from _machine import machine_info

        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(json.dumps({"benchmark": "scaling", "threads": a.threads, "repeats": repeats,
                                     "statistic": "median over repeats of each process's median step",
                                     "machine": machine_info(), "rows": rows}, indent=1))
    return rows


if __name__ == "__main__":
    sys.exit(0 if main() is not None else 1)
