"""Command line: ``mpfluids simulate | extract | measure | render``."""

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


def _cmd_measure(args) -> int:
    import numpy as np

    from .io.fields import load_fields
    from .io.h5part import ParticleFileError, frame_times
    from .metrics.params import MeasureParams
    from .pipeline.measure import measure_frame_files

    fields = Path(args.meshes) / "fields.npz"
    if not fields.exists():
        print(f"mpfluids measure: error: {fields} not found (run `mpfluids extract ... --fields`)", file=sys.stderr)
        return 2
    try:
        times = frame_times(args.frames)
    except (OSError, ParticleFileError) as exc:
        print(f"mpfluids measure: error: {args.frames}: {exc}", file=sys.stderr)
        return 2
    _, _, meta = load_fields(fields)
    frame = args.frame
    if frame is None:  # the frame the meshes were extracted from
        frame = int(np.argmin(np.abs(times - meta["time"]))) if len(times) else 0
    elif frame < 0:
        frame += len(times)
    if not 0 <= frame < len(times):
        print(f"mpfluids measure: error: --frame {args.frame}: {args.frames} has frames 0 to {len(times) - 1}",
              file=sys.stderr)
        return 2
    out = Path(args.out)
    section = Path(args.section) if args.section else out.with_suffix(".section.npz")
    try:
        doc = measure_frame_files(args.frames, args.meshes, out, section, scene=args.scene or Path(args.frames).stem,
                                  method=meta["method"], frame=frame,
                                  params=MeasureParams(free_surface_margin=args.margin_factor))
    except (ParticleFileError, ValueError) as exc:
        print(f"mpfluids measure: error: {exc}", file=sys.stderr)
        return 2
    s = doc["surface"]
    print(f"{args.frames} frame {frame}, method {meta['method']}: gap {s['gap_thickness_d']:.3g} d, overlap "
          f"{s['overlap_thickness_d']:.3g} d, free surface {s['free_surface_median_d']:+.3g} d, roughness "
          f"{s['roughness_deg']:.3g} deg -> {out} (per pair and per phase inside), {section}")
    return 0


def _cmd_render(args) -> int:
    from .io.h5part import ParticleFileError
    from .pipeline.render import render_extraction

    try:
        n = render_extraction(args.meshes, args.out, frames=args.frames, window_size=tuple(args.size),
                              title=args.title)
    except (ParticleFileError, ValueError) as exc:
        print(f"mpfluids render: error: {exc}", file=sys.stderr)
        return 2
    print(f"{n} phase meshes -> {args.out}")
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

    m = sub.add_parser("measure", help="interface gaps and overlaps, free surface, volumes of one extraction",
                       description="Measure an extraction directory (phase_<k>.ply + fields.npz from "
                                   "`mpfluids extract --fields`) against its particle frame: gap and overlap "
                                   "thickness per phase pair [d], free-surface offset [d], phase volumes, roughness. "
                                   "Writes JSON and a cut-away section (labels on the y mid-plane, .npz).")
    m.add_argument("frames", metavar="FRAMES.h5", help="the H5Part particle file the meshes came from")
    m.add_argument("meshes", metavar="DIR", help="extraction directory (phase_<k>.ply, fields.npz)")
    m.add_argument("--out", required=True, help="measures JSON")
    m.add_argument("--section", help="cut-away labels .npz (default: beside --out)")
    m.add_argument("--frame", type=int, default=None, metavar="K",
                   help="frame index (default: the frame at the time stored in fields.npz)")
    m.add_argument("--margin-factor", type=float, default=1.0,
                   help="gap counted deeper than this many h below the free surface (default 1)")
    m.add_argument("--scene", help="name stored in the JSON (default: the file's stem)")
    m.set_defaults(func=_cmd_measure)

    r = sub.add_parser("render", help="render an extraction's phase meshes off-screen to a PNG",
                       description="Render phase_<k>.ply of an extraction directory off-screen (PyVista) to a PNG; "
                                   "with the particle file, in the scene's phase colours inside its container.")
    r.add_argument("meshes", metavar="DIR", help="extraction directory (phase_<k>.ply)")
    r.add_argument("--out", required=True, help="PNG file")
    r.add_argument("--frames", metavar="FRAMES.h5", help="the particle file: phase colours and container")
    r.add_argument("--size", type=int, nargs=2, default=[960, 720], metavar=("W", "H"), help="pixels")
    r.add_argument("--title", help="text in the image's corner")
    r.set_defaults(func=_cmd_render)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
