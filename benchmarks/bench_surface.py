"""Surface-extraction benchmark: our three methods beside pysplashsurf, on the same particles.

    python benchmarks/bench_surface.py                  # settled block 50k + 250k, dam-break splash frame
    python benchmarks/bench_surface.py --smoke          # a few thousand particles, seconds
    python benchmarks/bench_surface.py --splash FILE.h5 # the last frame of your own simulation
    python benchmarks/bench_surface.py --process        # whole processes: `mpfluids extract` vs `pysplashsurf reconstruct`

Particle sets (the same for everyone):

- ``block_<n>``: a settled two-phase block (jittered cubic lattice, heavy phase below,
  ``tests/surface_cases.py: settled_block``), d = 0.1 m, h = 2d;
- ``splash``: by default (``--splash dam-break``) the two-phase dam break of
  ``config/scenes/dam_break_2phase.yaml`` at scale 0.2 (about 50k particles, d = 0.17 m)
  simulated by us to t = 0.9 s, while the columns collide and splash (simulated once, about
  a minute, and kept in ``benchmarks/results/splash_dam_break.h5``, git-ignored); or the last
  frame of any H5Part file (``--splash FILE.h5``); or ``synthetic``, a two-phase pool plus
  a sheet and a cloud of droplets.

Runs per set, interleaved in every repetition so that all see the same machine load
(medians over ``--reps`` repetitions, wall clock, the first call of everything JIT-warmed
on a small block beforehand):

- ``symmetric``, ``anisotropic``, ``multiphase``: ours, per phase (2 phases);
- ``symmetric_1``: ours symmetric with all particles as one phase;
- ``pysplashsurf_1``: pysplashsurf on all particles as one phase;
- ``pysplashsurf``: pysplashsurf once per phase, times summed;
- ``symmetric_3``, ``anisotropic_3``, ``multiphase_3``: ours on the same particles split
  into three phases (thirds by height).

Same settings for ours and pysplashsurf: particle radius r = d/2, compact support
4r = h (pysplashsurf ``smoothing_length=2.0`` radii), cube size 0.5 r = d/4, iso 0.6 for
pysplashsurf and our calibrated iso (0.586) for ``symmetric``; pysplashsurf gets float32
positions, no smoothing. ``rest_density`` only scales its masses.

Peak memory (``--memory``): ``rss`` (default) runs every (set, run) once more in a
subprocess and reports the growth of the resident set's peak during the call over the
resident set after loading and a JIT warm-up (the peak VmHWM is reset first through
/proc/self/clear_refs; where that fails, the growth of ``ru_maxrss``); it counts every
allocation (numpy, numba, Rust). ``tracemalloc`` (the ``--smoke`` default) reports the peak of the Python
and numpy allocations only (not pysplashsurf's Rust heap). ``none`` skips it.

Prints a table and writes ``benchmarks/results/surface.json`` (or ``--out``).

``--process`` times whole commands as a user types them instead (the ``mpfluids`` and
``pysplashsurf`` scripts beside this interpreter, with this source tree first on
``PYTHONPATH`` and bytecode cached as a default Python does), on
``block_256k`` written once as PLY point files: ``mpfluids extract fluid=block.ply
--particle-radius r --method symmetric`` against ``pysplashsurf reconstruct block.ply -r r
-l 2 -c 0.5`` (one phase, both at their defaults, which agree: support 4r, cell r/2),
the same command with no ``--method`` (the default, ``partition``, at its own default cell
of d/2 = r), and ``--method partition`` against ``--method symmetric`` on the same particles as three
phases (three files, thirds by height), and both tools' start-up alone (``mpfluids extract
--help``, ``pysplashsurf reconstruct --help``). Medians of ``--reps`` interleaved repetitions
with a warm numba cache, plus the first process with an empty ``NUMBA_CACHE_DIR``
(compiling) and the second one (cached). The load average (``/proc/loadavg``) before and after
is stored beside the figures: on a shared machine only ratios from one run count. The
result goes into the ``process`` entry of the JSON (the other entries are kept).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE.parent / "tests"))  # the jittered-lattice cases live beside the tests
sys.path.insert(0, str(HERE))

import surface_cases as sc  # noqa: E402
from _machine import machine_info  # noqa: E402

from mpfluids.surface import extract_surfaces  # noqa: E402

OURS = ("symmetric", "anisotropic", "multiphase")
RUNS = ("symmetric", "symmetric_1", "pysplashsurf_1", "pysplashsurf", "anisotropic", "multiphase",
        "symmetric_3", "anisotropic_3", "multiphase_3")
PSS_ISO = 0.6


def _splashsurf():
    try:
        import pysplashsurf
    except ImportError:
        return None
    return pysplashsurf


# ---------------------------------------------------------------------------- particle sets

class ParticleSet:
    def __init__(self, name, positions, phase, rest_density, d, h, source):
        self.name = name
        self.positions = np.ascontiguousarray(positions, dtype=np.float64)
        self.phase = np.asarray(phase, dtype=np.int64)
        self.rest_density = np.asarray(rest_density, dtype=np.float64)
        self.d = float(d)
        self.h = float(h)
        self.source = source

    @property
    def n(self):
        return int(self.positions.shape[0])

    def variant(self, phases: int):
        """The same particles as 1 phase, as given (2), or as 3 phases by height."""
        if phases == 1:
            return np.zeros(self.n, dtype=np.int64), np.array([1000.0])
        if phases == 3:
            rank = np.argsort(np.argsort(self.positions[:, 2], kind="stable"), kind="stable")
            return (3 * rank // self.n).astype(np.int64), np.array([1000.0, 500.0, 200.0])
        return self.phase, self.rest_density


def settled(n):
    c = sc.settled_block(n)
    return ParticleSet(f"block_{len(c.positions) // 1000}k", c.positions, c.phase, c.rest_density, c.d, c.h,
                       "tests/surface_cases.py settled_block (jittered lattice, 2 phases)")


def synthetic_splash(n_target=60_000, d=sc.D, seed=11):
    """A pool (two layers), a rising sheet and a cloud of droplets of 1 to 30 particles, ~n_target in all."""
    rng = np.random.default_rng(seed)
    n_pool = int(0.8 * n_target)
    nz = max(4, int(round((n_pool / 9.0) ** (1.0 / 3.0))))
    nx = 3 * nz
    pos, idx = sc.lattice((nx, nx, nz), d, 0.1, seed)
    phase = (idx[:, 2] >= nz // 2).astype(np.int64)
    # A sheet thrown up along one wall, two to three particles thick, phase 1.
    ns = int(0.1 * n_target)
    sheet = np.column_stack([rng.uniform(0.0, nx * d, ns), rng.uniform(0.0, 2.5 * d, ns),
                             nz * d + rng.uniform(0.0, 0.8 * nz * d, ns)])
    sheet = sheet[np.argsort(sheet[:, 2])]
    # Droplets: small jittered clusters scattered above the pool, either phase.
    drops, dphase = [], []
    left = n_target - len(pos) - ns
    while left > 0:
        m = int(min(left, rng.integers(1, 31)))
        centre = np.array([rng.uniform(0.0, nx * d), rng.uniform(0.0, nx * d), nz * d + rng.uniform(2 * d, nz * d)])
        drops.append(centre + rng.normal(scale=0.6 * d * m ** (1 / 3), size=(m, 3)))
        dphase.append(np.full(m, int(rng.integers(0, 2))))
        left -= m
    x = np.concatenate([pos, sheet] + drops)
    ph = np.concatenate([phase, np.ones(ns, dtype=np.int64)] + dphase)
    return ParticleSet(f"splash_synthetic_{len(x) // 1000}k", x, ph, [1000.0, 200.0], d, 2 * d,
                       "synthetic: two-layer pool + sheet + droplet cloud")


SPLASH_SCENE = ROOT / "config" / "scenes" / "dam_break_2phase.yaml"
SPLASH_SCALE, SPLASH_TIME = 0.2, 0.9


def dam_break_splash_file() -> Path:
    """The default splash frame's H5Part file: simulated on first use, then reused."""
    path = HERE / "results" / "splash_dam_break.h5"
    if not path.exists():
        from dataclasses import replace

        from mpfluids.scene import load_scene
        from mpfluids.pipeline.simulate import simulate_to_file

        scene = load_scene(SPLASH_SCENE, overrides={"scale": SPLASH_SCALE})
        scene = replace(scene, end_time=SPLASH_TIME, frame_interval=SPLASH_TIME)
        print(f"simulating the splash frame ({SPLASH_SCENE.name}, scale {SPLASH_SCALE}, to t = {SPLASH_TIME} s) "
              f"into {path}", flush=True)
        simulate_to_file(scene, path)
    return path


def splash_from_file(path):
    from mpfluids.io.h5part import read_frame

    fr = read_frame(path)
    return ParticleSet(f"splash_{len(fr.positions) // 1000}k", fr.positions, np.asarray(fr.phase, dtype=np.int64),
                       fr.rest_density, fr.particle_diameter, fr.support_radius,
                       f"{path} last frame, t = {fr.time:g} s")


# ---------------------------------------------------------------------------- one run

def _ours(ps, method, phases):
    phase, rest = ps.variant(phases)
    res = extract_surfaces(ps.positions, phase, rest, method=method, particle_diameter=ps.d,
                           support_radius=ps.h, cell_size=ps.d / 4)
    band = [round(float(v.get("band", np.nan)), 4) for v in res.stats.values()]
    return dict(stages=dict(res.timings), triangles=res.triangle_counts(), grid=list(res.grid.shape), band=band)


def _pss_call(pss, pts, r):
    out = pss.reconstruction_pipeline(np.ascontiguousarray(pts, dtype=np.float32), particle_radius=r,
                                      rest_density=1000.0, smoothing_length=2.0, cube_size=0.5,
                                      iso_surface_threshold=PSS_ISO)
    mesh = out[0] if isinstance(out, tuple) else out
    return int(np.asarray(mesh.mesh.triangles).shape[0])


def _pss(pss, ps, per_phase):
    r = ps.d / 2
    if not per_phase:
        return dict(triangles=[_pss_call(pss, ps.positions, r)])
    tris, stages = [], {}
    for k in range(len(ps.rest_density)):
        t = time.perf_counter()
        tris.append(_pss_call(pss, ps.positions[ps.phase == k], r))
        stages[f"phase_{k}"] = time.perf_counter() - t
    return dict(triangles=tris, stages=stages)


def run_one(name, ps, pss):
    """(seconds, info) of one run; None if the run is not available."""
    t = time.perf_counter()
    if name.startswith("pysplashsurf"):
        if pss is None:
            return None
        info = _pss(pss, ps, per_phase=(name == "pysplashsurf"))
    else:
        method, _, phases = name.partition("_")
        info = _ours(ps, method, int(phases) if phases else 2)
    return time.perf_counter() - t, info


# ---------------------------------------------------------------------------- memory

def _status_kib(key):
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(key + ":"):
                return int(line.split()[1])
    raise KeyError(key)


def _reset_peak() -> bool:
    """Reset the peak resident set size (VmHWM) to the current one (Linux >= 4.0)."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def _worker(argv):
    """Subprocess: load a set, warm up (JIT), run once, print the peak-RSS growth [MiB] as JSON.

    The peak is reset after the warm-up (/proc/self/clear_refs), so JIT compilation or
    loading does not hide the run's own peak; where that is not possible, the growth of
    ru_maxrss is reported instead.
    """
    npz, name = argv
    z = np.load(npz)
    ps = ParticleSet(str(z["name"]), z["positions"], z["phase"], z["rest_density"], float(z["d"]), float(z["h"]), "")
    pss = _splashsurf() if name.startswith("pysplashsurf") else None
    warm = settled(800)
    run_one(name, warm, pss)
    run_one(name, warm, pss)
    if _reset_peak():
        base = _status_kib("VmRSS")
        run_one(name, ps, pss)
        peak, how = _status_kib("VmHWM") - base, "VmHWM"
    else:
        base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        run_one(name, ps, pss)
        peak, how = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - base, "ru_maxrss"
    print(json.dumps(dict(peak_mib=peak / 1024.0, how=how)))
    return 0


def memory_rss(ps, names):
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        npz = Path(tmp) / "set.npz"
        np.savez(npz, name=ps.name, positions=ps.positions, phase=ps.phase, rest_density=ps.rest_density,
                 d=ps.d, h=ps.h)
        for name in names:
            p = subprocess.run([sys.executable, __file__, "--worker", str(npz), name], capture_output=True,
                               text=True, check=False)
            try:
                out[name] = json.loads(p.stdout.strip().splitlines()[-1])["peak_mib"]
            except (IndexError, ValueError, KeyError):
                out[name] = None
                print(f"memory worker {ps.name}/{name} failed: {p.stderr[-500:]}", file=sys.stderr)
    return out


def memory_tracemalloc(ps, names, pss):
    out = {}
    for name in names:
        tracemalloc.start()
        tracemalloc.reset_peak()
        base = tracemalloc.get_traced_memory()[0]
        res = run_one(name, ps, pss)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        out[name] = None if res is None else (peak - base) / 2**20
    return out


# ---------------------------------------------------------------------------- main

def _median_stages(infos):
    keys = infos[0].get("stages", {}).keys()
    return {k: round(statistics.median(i["stages"][k] for i in infos), 4) for k in keys}


def bench_set(ps, pss, reps, memory):
    names = [n for n in RUNS if not (n.startswith("pysplashsurf") and pss is None)]
    times = {n: [] for n in names}
    infos = {n: [] for n in names}
    for _ in range(reps):
        for n in names:  # interleaved: every run sees the same load
            r = run_one(n, ps, pss)
            times[n].append(r[0])
            infos[n].append(r[1])
    rows = {}
    for n in names:
        rows[n] = dict(seconds=round(statistics.median(times[n]), 4), all_seconds=[round(t, 4) for t in times[n]],
                       triangles=infos[n][-1]["triangles"], stages=_median_stages(infos[n]))
        for key in ("grid", "band"):
            if key in infos[n][-1]:
                rows[n][key] = infos[n][-1][key]
    if memory == "rss":
        mem = memory_rss(ps, names)
    elif memory == "tracemalloc":
        mem = memory_tracemalloc(ps, names, pss)
    else:
        mem = {}
    for n in names:
        rows[n]["peak_memory_mib"] = None if mem.get(n) is None else round(mem[n], 1)
    for n in RUNS:
        rows.setdefault(n, None)
    sym = rows["symmetric"]["seconds"]
    ratios = dict(symmetric_over_pysplashsurf=None, symmetric_1_over_pysplashsurf_1=None,
                  multiphase_3_over_symmetric_3=round(rows["multiphase_3"]["seconds"] / rows["symmetric_3"]["seconds"], 3),
                  multiphase_over_symmetric=round(rows["multiphase"]["seconds"] / sym, 3),
                  anisotropic_over_symmetric=round(rows["anisotropic"]["seconds"] / sym, 3))
    if rows["pysplashsurf"]:
        ratios["symmetric_over_pysplashsurf"] = round(sym / rows["pysplashsurf"]["seconds"], 3)
        ratios["symmetric_1_over_pysplashsurf_1"] = round(rows["symmetric_1"]["seconds"]
                                                          / rows["pysplashsurf_1"]["seconds"], 3)
    return dict(name=ps.name, source=ps.source, n_particles=ps.n,
                n_per_phase=[int(np.count_nonzero(ps.phase == k)) for k in range(len(ps.rest_density))],
                d=ps.d, h=ps.h, cell_size=ps.d / 4, runs=rows, ratios=ratios)


def print_table(results, memory):
    head = f"{'set':>22} {'run':>15} {'seconds':>8} {'triangles':>22} {'mem MiB':>8}  stages [s]"
    print(head)
    print("-" * len(head))
    for res in results:
        for n, row in res["runs"].items():
            if row is None:
                print(f"{res['name']:>22} {n:>15} {'n/a':>8}")
                continue
            tris = "+".join(str(t) for t in row["triangles"])
            mem = "" if row["peak_memory_mib"] is None else f"{row['peak_memory_mib']:.0f}"
            st = " ".join(f"{k}={v:.2f}" for k, v in row["stages"].items() if k != "total")
            print(f"{res['name']:>22} {n:>15} {row['seconds']:8.2f} {tris:>22} {mem:>8}  {st}")
        print(f"{'':>22} ratios: " + ", ".join(f"{k} {v}" for k, v in res["ratios"].items()))
    print(f"(memory: {memory})")


# ---------------------------------------------------------------------------- whole processes

def write_ply_points(path, positions) -> Path:
    """Particles as a binary PLY point cloud (float32 x, y, z), a format both tools read."""
    pts = np.ascontiguousarray(positions, dtype="<f4")
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(pts)}\n"
              "property float x\nproperty float y\nproperty float z\nend_header\n")
    path = Path(path)
    path.write_bytes(header.encode("ascii") + pts.tobytes())
    return path


def _load() -> str:
    """The 1, 5 and 15 minute load averages, as ``uptime`` prints them."""
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def _proc_loadavg() -> str | None:
    """``cat /proc/loadavg``: the load averages, running/total tasks, last process id (Linux)."""
    try:
        return Path("/proc/loadavg").read_text().strip()
    except OSError:
        return None


def _console_script(name: str, fallback: list) -> list:
    """The command a user types, from this interpreter's own ``bin`` (no shell shim in between)."""
    script = Path(sys.executable).parent / name
    return [str(script)] if script.exists() else fallback


def _timed(cmd, env) -> float:
    t0 = time.perf_counter()
    r = subprocess.run(cmd, env=env, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))} failed ({r.returncode}):\n{r.stderr[-3000:]}")
    return dt


def bench_process(n: int, reps: int, *, splashsurf: bool, compile_run: bool) -> dict:
    """Whole-command seconds of ``mpfluids extract`` and ``pysplashsurf reconstruct`` on one frame."""
    ps = settled(n)
    r = ps.d / 2
    work = Path(tempfile.mkdtemp(prefix="bench_process_"))
    one = write_ply_points(work / "block.ply", ps.positions)
    phase3, _ = ps.variant(3)
    three = [write_ply_points(work / f"p{k}.ply", ps.positions[phase3 == k]) for k in range(3)]
    mpfluids = _console_script("mpfluids", [sys.executable, "-m", "mpfluids.cli"])
    ours = mpfluids + ["extract"]
    pss = _console_script("pysplashsurf", ["pysplashsurf"])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]))
    # As a default Python does, keep compiled bytecode (an environment may switch it off, which
    # recompiles our modules in every process; the installed packages have theirs anyway).
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    if compile_run:  # an empty cache of our own, so that the first process compiles
        env["NUMBA_CACHE_DIR"] = str(work / "numba_cache")
    counter = iter(range(10**6))

    def out():
        return str(work / f"out{next(counter)}")

    cmds = {
        "mpfluids_symmetric": lambda: ours + [f"fluid={one}", "--particle-radius", repr(r), "--method", "symmetric",
                                              "--quiet", "--out", out()],
        # The command with its defaults: the partition method (no --method), as a user first types it.
        "mpfluids_default": lambda: ours + [f"fluid={one}", "--particle-radius", repr(r), "--quiet", "--out", out()],
        "pysplashsurf": lambda: pss + ["reconstruct", str(one), "-r", repr(r), "-l", "2.0", "-c", "0.5",
                                       "-q", "-o", out() + ".ply"],
        "mpfluids_symmetric_3": lambda: ours + [f"p{k}={f}" for k, f in enumerate(three)] + [
            "--particle-radius", repr(r), "--method", "symmetric", "--quiet", "--out", out()],
        "mpfluids_partition_3": lambda: ours + [f"p{k}={f}" for k, f in enumerate(three)] + [
            "--particle-radius", repr(r), "--method", "partition", "--quiet", "--out", out()],
    }
    # Start-up alone: the same commands asked for their help (imports, parser; no particle read).
    start_up = {"mpfluids": lambda: ours + ["--help"], "pysplashsurf": lambda: pss + ["reconstruct", "--help"]}
    if not splashsurf:
        del cmds["pysplashsurf"], start_up["pysplashsurf"]
    load_before, proc_before = _load(), _proc_loadavg()
    compile_s = {}
    if compile_run:  # the empty cache: the first process compiles, the second loads
        compile_s["first_process"] = _timed(cmds["mpfluids_symmetric"](), env)
        compile_s["second_process"] = _timed(cmds["mpfluids_symmetric"](), env)
    every = {**cmds, **{f"start_up_{k}": v for k, v in start_up.items()}}
    for name, make in every.items():  # warm every command once (partition compiles its own kernels)
        _timed(make(), env)
    times = {name: [] for name in every}
    for _ in range(reps):
        for name, make in every.items():  # interleaved: every command sees the same load
            times[name].append(_timed(make(), env))
    med = {name: statistics.median(t) for name, t in times.items()}
    res = dict(name=ps.name, n_particles=ps.n, particle_radius=r, reps=reps,
               seconds={k: med[k] for k in cmds}, all_seconds={k: times[k] for k in cmds},
               start_up_seconds={k: med[f"start_up_{k}"] for k in start_up},
               start_up_all_seconds={k: times[f"start_up_{k}"] for k in start_up},
               load_average_before=load_before, load_average_after=_load(),
               proc_loadavg_before=proc_before, proc_loadavg_after=_proc_loadavg(),
               commands={name: " ".join(map(str, make())).replace(str(work), "$WORK") for name, make in every.items()},
               ratios={"partition_3_over_symmetric_3": round(med["mpfluids_partition_3"] / med["mpfluids_symmetric_3"], 3)})
    if splashsurf:
        res["ratios"]["mpfluids_over_pysplashsurf"] = round(med["mpfluids_symmetric"] / med["pysplashsurf"], 3)
        res["ratios"]["default_over_pysplashsurf"] = round(med["mpfluids_default"] / med["pysplashsurf"], 3)
        res["ratios"]["start_up_mpfluids_over_pysplashsurf"] = round(
            med["start_up_mpfluids"] / med["start_up_pysplashsurf"], 3)
    res["environment"] = dict(bytecode="cached (PYTHONDONTWRITEBYTECODE unset for the commands)",
                              NUMBA_NUM_THREADS=os.environ.get("NUMBA_NUM_THREADS"),
                              executables=dict(mpfluids=mpfluids[0], pysplashsurf=pss[0]))
    if compile_s:
        res["compile"] = compile_s
    import shutil
    shutil.rmtree(work, ignore_errors=True)
    return res


def main_process(args) -> int:
    import numba

    out = args.out or HERE / "results" / ("surface_smoke.json" if args.smoke else "surface.json")
    n = args.sizes[0] if args.sizes else (2000 if args.smoke else 256_000)
    reps = args.reps or (1 if args.smoke else 3)
    res = bench_process(n, reps, splashsurf=not args.no_splashsurf and _splashsurf() is not None,
                        compile_run=not args.smoke)
    res["threads"] = int(numba.get_num_threads())
    for k, v in res["seconds"].items():
        print(f"{res['name']} {k:>22}: {v:7.2f} s  (runs {', '.join(f'{t:.2f}' for t in res['all_seconds'][k])})")
    print("ratios: " + ", ".join(f"{k} {v}" for k, v in res["ratios"].items()))
    if "compile" in res:
        print(f"mpfluids extract first process (empty NUMBA_CACHE_DIR) {res['compile']['first_process']:.1f} s, "
              f"second {res['compile']['second_process']:.1f} s")
    for k, v in res["start_up_seconds"].items():
        runs = ", ".join(f"{t:.2f}" for t in res["start_up_all_seconds"][k])
        print(f"start-up (--help) {k:>14}: {v:7.2f} s  (runs {runs})")
    print(f"/proc/loadavg before {res['proc_loadavg_before']}, after {res['proc_loadavg_after']}")
    data = json.loads(out.read_text()) if out.exists() else {}
    data["process"] = dict(machine=machine_info(), statistic="median wall-clock seconds of whole commands", **res)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(data, indent=2))
    print(f"wrote {out} (process)")
    return 0


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "--worker":
        return _worker(argv[1:])
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--smoke", action="store_true", help="tiny sets, one repetition, runs in seconds")
    ap.add_argument("--sizes", type=int, nargs="*", default=None, help="settled-block sizes (default 50000 250000)")
    ap.add_argument("--splash", default=None,
                    help="'dam-break' (default): our dam break at scale 0.2 at t = 0.9 s; an H5Part file whose last "
                         "frame is the splash set; 'synthetic' for a synthetic one (the --smoke default); 'none' to skip")
    ap.add_argument("--reps", type=int, default=None, help="repetitions, median reported (default 3, smoke 1)")
    ap.add_argument("--memory", choices=("rss", "tracemalloc", "none"), default=None,
                    help="peak-memory measurement (default rss; smoke tracemalloc)")
    ap.add_argument("--no-splashsurf", action="store_true", help="skip pysplashsurf")
    ap.add_argument("--out", type=Path, default=None, help="JSON output (default benchmarks/results/surface.json)")
    ap.add_argument("--process", action="store_true",
                    help="whole commands: `mpfluids extract` vs `pysplashsurf reconstruct`, compile time (see above)")
    args = ap.parse_args(argv)
    if args.process:
        return main_process(args)
    sizes = args.sizes if args.sizes is not None else ([2000] if args.smoke else [50_000, 250_000])
    reps = args.reps or (1 if args.smoke else 3)
    memory = args.memory or ("tracemalloc" if args.smoke else "rss")
    out = args.out or HERE / "results" / ("surface_smoke.json" if args.smoke else "surface.json")
    pss = None if args.no_splashsurf else _splashsurf()

    sets = [settled(n) for n in sizes]
    splash = args.splash or ("synthetic" if args.smoke else "dam-break")
    if splash == "dam-break":
        sets.append(splash_from_file(dam_break_splash_file()))
    elif splash == "synthetic":
        sets.append(synthetic_splash(3000 if args.smoke else 60_000))
    elif splash != "none":
        sets.append(splash_from_file(splash))

    warm = settled(800)
    for n in RUNS:
        run_one(n, warm, pss)

    results = []
    for ps in sets:
        print(f"{ps.name}: {ps.n} particles ({ps.source})", flush=True)
        results.append(bench_set(ps, pss, reps, memory))
    print_table(results, memory)
    import numba

    meta = dict(machine=machine_info(), numba_threads=int(numba.get_num_threads()), reps=reps,
                statistic="median wall-clock seconds", memory=memory,
                memory_note=("peak resident set growth during the call over the resident set after loading and a JIT "
                              "warm-up (VmHWM reset by /proc/self/clear_refs, else ru_maxrss), one subprocess per run"
                              if memory == "rss" else
                             "tracemalloc peak (Python and numpy allocations only)" if memory == "tracemalloc"
                             else None),
                settings=dict(particle_radius="d/2", support_radius="h = 2d = 4r (pysplashsurf smoothing_length 2r)",
                              cube_size="d/4 = 0.5r", pysplashsurf_iso=PSS_ISO, ours_symmetric_iso="calibrated 0.58583",
                              pysplashsurf_positions="float32", smoothing="none"))
    out.parent.mkdir(parents=True, exist_ok=True)
    # (The whole-command record, ``--process``, is another run's: it stays.)
    kept = {k: v for k, v in (json.loads(out.read_text()) if out.exists() else {}).items() if k == "process"}
    out.write_text(json.dumps(dict(meta=meta, results=results, **kept), indent=2))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
