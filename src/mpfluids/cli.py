"""Command line: ``mpfluids simulate | extract``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["main"]


def _cmd_simulate(args) -> int:
    import numba

    from .scene import SceneError, load_scene
    from .sph.simulate import SimulationError, simulate_to_file

    if args.threads:
        numba.set_num_threads(args.threads)
    overrides = {}
    if args.scale is not None:
        overrides["scale"] = args.scale
    try:
        scene = load_scene(args.scene, overrides=overrides or None)
        if args.end is not None:
            if not args.end > 0:
                raise SceneError(f"--end: {args.end} must be positive")
            from dataclasses import replace
            scene = replace(scene, end_time=float(args.end))
    except SceneError as exc:
        print(f"mpfluids simulate: error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    print(f"{scene.name}: d = {scene.particle_diameter:.4g} m, h = {scene.support_radius:.4g} m, "
          f"{numba.get_num_threads()} threads{', resuming' if args.resume else ''}", file=sys.stderr)
    try:
        sim, stats = simulate_to_file(scene, out, density_model=args.density_model, resume=args.resume,
                                      progress=not args.quiet)
    except SimulationError as exc:
        print(f"mpfluids simulate: error: {exc}; every frame completed before it is kept in {out}", file=sys.stderr)
        return 3
    print(f"{scene.name}: {sim.next_frame} frames in {out}, t = {sim.t:.4g} s, {stats.steps} steps this run, "
          f"{sim.n} particles, {len(sim.boundary)} boundary particles, {sim.density_model} density, "
          f"{stats.wall_seconds:.1f} s wall, {stats.particle_steps_per_second / 1e6:.3f} M particle-steps/s")
    return 0


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    p = argparse.ArgumentParser(prog="mpfluids", description=__doc__)
    p.add_argument("--version", action="version", version=f"mpfluids {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("simulate", help="run a scene file, write H5Part frames")
    s.add_argument("scene", help="scene YAML file")
    s.add_argument("--out", required=True, help="output H5Part file (.h5)")
    s.add_argument("--scale", type=float, help="particle-count factor (overrides the scene's scale)")
    s.add_argument("--end", type=float, help="end time [s] (overrides the scene's time.end)")
    s.add_argument("--density-model", choices=["modified", "standard"], help="override physics.density_model")
    s.add_argument("--threads", type=int, default=0, help="numba threads (default: all cores)")
    s.add_argument("--resume", action="store_true",
                   help="continue an interrupted run of the same scene from its last complete frame")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=_cmd_simulate)

    try:
        from .surface.command import add_parser as add_extract
    except ImportError:  # surface stage not installed in this build
        add_extract = None
    if add_extract is not None:
        add_extract(sub)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
