"""The ``mpfluids extract`` subcommand: particle frame in, one PLY mesh per phase out.

The lead wires :func:`add_parser` into ``mpfluids.cli``; :func:`main` runs the
subcommand on its own (tests, ``python -m mpfluids.surface.command``).
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

__all__ = ["add_parser", "run_extract", "main"]


def _phase_order(text: str):
    try:
        return [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--phase-order must be comma-separated phase indices, got {text!r}") from None


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``extract FRAMES.h5 --method M [--frame K] --out DIR [options]`` on ``subparsers``."""
    from .extract import METHODS

    p = subparsers.add_parser(
        "extract", help="extract one closed surface mesh per phase from a particle frame",
        description="Extract one closed surface per phase (PLY, binary little-endian) from an H5Part frame; "
                    "a foreign file needs only Step#0 x, y, z, phase and the root attributes particle_diameter, "
                    "support_radius, rest_density. Lengths in metres.")
    p.add_argument("frames", metavar="FRAMES.h5", type=Path, help="H5Part particle file")
    p.add_argument("--method", required=True, choices=sorted(METHODS), help="reconstruction method")
    p.add_argument("--frame", type=int, default=None, metavar="K",
                   help="frame index, negative counts from the end (default: the last frame)")
    p.add_argument("--out", required=True, type=Path, metavar="DIR", help="output directory for phase_<k>.ply")
    p.add_argument("--support-radius", type=float, default=None, metavar="H",
                   help="kernel support radius h [m] (default: the file's support_radius)")
    p.add_argument("--particle-diameter", type=float, default=None, metavar="D",
                   help="particle diameter d [m] (default: the file's particle_diameter)")
    p.add_argument("--cell-size", type=float, default=None, help="marching-cubes cell size [m] (default d/4)")
    p.add_argument("--iso", type=float, default=None,
                   help="iso value of symmetric/anisotropic colour fields [1] (default: calibrated per method)")
    p.add_argument("--lambda", dest="lambda_", type=float, default=0.9,
                   help="kernel-centre smoothing weight, Eq. 24 [1] (default 0.9)")
    p.add_argument("--k-r", type=float, default=4.0, help="max kernel axis ratio, Eq. 31 [1] (default 4)")
    p.add_argument("--k-s", type=float, default=None,
                   help="covariance scale, Eq. 31 [1/m^2] (default: G = I/h in the bulk)")
    p.add_argument("--k-n", type=float, default=0.5, help="Sigma~ = k_n I for sparse particles, Eq. 31 [1] (default 0.5)")
    p.add_argument("--n-eps", type=int, default=25, help="neighbour threshold N_eps, Eq. 31 (default 25)")
    p.add_argument("--eps", type=float, default=0.01, help="signed-field level of multiphase, section 6.2 [1] (default 0.01)")
    p.add_argument("--phase-order", type=_phase_order, default=None, metavar="K0,K1,...",
                   help="binary-tree order of multiphase (default: ascending rest density)")
    p.add_argument("--fields", action="store_true",
                   help="also write fields.npz (the per-phase implicit functions on the grid), which "
                        "`mpfluids measure` needs")
    p.add_argument("--memory-budget-gib", type=float, default=8.0,
                   help="refuse a grid needing more memory [GiB] before allocating it (default 8)")
    p.set_defaults(func=run_extract)
    return p


def run_extract(args) -> int:
    """Handler of ``mpfluids extract``; returns the exit status."""
    from ..io.h5part import ParticleFileError, read_frame
    from ..io.mesh import write_ply
    from .extract import extract_surfaces

    try:
        frame = read_frame(args.frames, args.frame)
    except ParticleFileError as exc:
        print(f"mpfluids extract: {exc}", file=sys.stderr)
        return 2
    d = args.particle_diameter or frame.particle_diameter
    h = args.support_radius or frame.support_radius
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            res = extract_surfaces(frame.positions, frame.phase, frame.rest_density, method=args.method,
                                   particle_diameter=d, support_radius=h, cell_size=args.cell_size, iso=args.iso,
                                   lambda_=args.lambda_, k_r=args.k_r, k_s=args.k_s, k_n=args.k_n, n_eps=args.n_eps,
                                   eps=args.eps, phase_order=args.phase_order,
                                   memory_budget_gib=args.memory_budget_gib)
        for w in caught:
            print(f"mpfluids extract: warning: {w.message}", file=sys.stderr)
    except ValueError as exc:
        print(f"mpfluids extract: {exc}", file=sys.stderr)
        return 2
    elapsed = time.perf_counter() - t0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    names = frame.phase_names or [f"phase_{k}" for k in range(res.n_phases)]
    print(f"{args.frames}: {len(frame.positions)} particles, {res.n_phases} phases, method {args.method}, "
          f"grid {res.grid.shape[0]}x{res.grid.shape[1]}x{res.grid.shape[2]} cells of {res.grid.spacing:g} m")
    for k, mesh in enumerate(res.meshes):
        path = write_ply(out / f"phase_{k}.ply", mesh.vertices, mesh.faces,
                         comment=f"mpfluids extract method={args.method} phase={k} ({names[k]}) t={frame.time:g}")
        print(f"  phase {k} ({names[k]}): {mesh.n_triangles} triangles -> {path}")
    if args.fields:
        from ..io.fields import save_fields

        path = save_fields(out / "fields.npz", res.inside, res.grid, method=args.method, time=frame.time)
        print(f"  fields: {path}")
    t = res.timings
    print(f"  time: {elapsed:.2f} s (kernels {t['kernels']:.2f}, fields {t['fields']:.2f}, "
          f"marching {t['marching']:.2f})")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="mpfluids")
    add_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
