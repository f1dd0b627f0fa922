"""Extraction time of the three methods and of pysplashsurf on a settled two-phase block.

    python benchmarks/bench_extract.py            # 50k and 250k particles
    python benchmarks/bench_extract.py --smoke    # a few thousand, seconds

Same particles and the same cell size for everyone: d = 0.1 m, h = 2d, cells of d/4.
pysplashsurf (single phase) runs once per phase on that phase's particles, with
particle_radius = d/2, smoothing_length = 2 radii (compact support 4 radii = h),
cube_size = 0.5 radii (= d/4), iso 0.6; its time is the sum over phases. The first call
of every method is made on a small block beforehand so JIT compilation is not timed.
Prints a table and writes ``benchmarks/results/extract.json`` (or ``--out``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))  # the jittered-lattice cases live beside the tests

import surface_cases as sc  # noqa: E402

from mpfluids.surface import extract_surfaces  # noqa: E402

METHODS = ("symmetric", "anisotropic", "multiphase")


def _splashsurf():
    try:
        import pysplashsurf
    except ImportError:
        return None
    return pysplashsurf


def _version(dist):
    from importlib.metadata import version

    return version(dist)


def run_ours(case, method):
    t = time.perf_counter()
    res = extract_surfaces(case.positions, case.phase, case.rest_density, method=method,
                           particle_diameter=case.d, support_radius=case.h, cell_size=case.d / 4)
    wall = time.perf_counter() - t
    return dict(seconds=wall, stages={k: round(v, 4) for k, v in res.timings.items()},
                triangles=res.triangle_counts(), grid=list(res.grid.shape))


def run_splashsurf(pss, case):
    r = case.d / 2
    total, tris = 0.0, []
    for k in range(case.n_phases):
        pts = np.ascontiguousarray(case.positions[case.phase == k], dtype=np.float32)
        t = time.perf_counter()
        out = pss.reconstruction_pipeline(pts, particle_radius=r, rest_density=1000.0, smoothing_length=2.0,
                                          cube_size=0.5, iso_surface_threshold=0.6)
        total += time.perf_counter() - t
        mesh = out[0] if isinstance(out, tuple) else out
        tris.append(int(mesh.ncells))
    return dict(seconds=total, triangles=tris)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--smoke", action="store_true", help="tiny sizes, runs in seconds")
    ap.add_argument("--sizes", type=int, nargs="*", default=None, help="particle counts (default 50000 250000)")
    ap.add_argument("--no-splashsurf", action="store_true", help="skip pysplashsurf")
    ap.add_argument("--out", type=Path, default=None, help="JSON output (default benchmarks/results/extract.json)")
    args = ap.parse_args(argv)
    sizes = args.sizes or ([3000] if args.smoke else [50_000, 250_000])
    out = args.out or HERE / "results" / ("extract_smoke.json" if args.smoke else "extract.json")
    pss = None if args.no_splashsurf else _splashsurf()

    warm = sc.settled_block(800)
    for m in METHODS:
        run_ours(warm, m)
    if pss is not None:
        run_splashsurf(pss, warm)

    rows = []
    for n in sizes:
        case = sc.settled_block(n)
        row = dict(n_particles=int(len(case.positions)))
        for m in METHODS:
            row[m] = run_ours(case, m)
        row["pysplashsurf"] = run_splashsurf(pss, case) if pss is not None else None
        rows.append(row)

    names = list(METHODS) + ["pysplashsurf"]
    print(f"{'particles':>10} " + " ".join(f"{n:>14}" for n in names) + "   [s, wall clock]")
    for row in rows:
        cells = [f"{row[n]['seconds']:14.2f}" if row[n] else f"{'n/a':>14}" for n in names]
        print(f"{row['n_particles']:>10} " + " ".join(cells))
    meta = dict(cpu_count=os.cpu_count(), python=platform.python_version(), machine=platform.machine(),
                numba_threads=int(__import__("numba").get_num_threads()), d=sc.D, h=sc.H, cell_size=sc.D / 4,
                pysplashsurf=_version("pysplashsurf") if pss is not None else None)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(dict(meta=meta, results=rows), indent=2))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
