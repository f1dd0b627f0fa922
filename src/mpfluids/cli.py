"""Command line: ``mpfluids simulate | extract | measure | render``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["main"]


def _cmd_simulate(args) -> int:
    from .pipeline.simulate import simulate_to_file
    from .scene import SceneError, load_scene
    from .sph.simulate import SimulationError, set_threads

    threads = set_threads(args.threads or None)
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
          f"{threads} threads{', resuming if a checkpoint exists' if args.resume else ''}", file=sys.stderr)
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

    try:
        params = _params_from_args(args, MeasureParams, where="mpfluids measure")
    except ValueError as exc:
        print(f"mpfluids measure: error: {exc}", file=sys.stderr)
        return 2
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
                                  params=params)
    except (ParticleFileError, ValueError) as exc:
        print(f"mpfluids measure: error: {exc}", file=sys.stderr)
        return 2
    s = doc["surface"]
    print(f"{args.frames} frame {frame}, method {meta['method']}: gap {s['gap_thickness_d']:.3g} d, overlap "
          f"{s['overlap_thickness_d']:.3g} d, free surface {s['free_surface_median_d']:+.3g} d, normal noise "
          f"{s['normal_noise_deg']:.3g} deg -> {out} (per pair and per phase inside), {section}")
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


def _param_flag(f) -> str:
    return f.metadata.get("cli") or "--" + f.name.rstrip("_").replace("_", "-")


def _param_help(f) -> str:
    md = f.metadata
    text = md.get("help", "")
    unit = md.get("unit")
    rng = []
    if md.get("exclusive_minimum") is not None:
        rng.append(f"> {md['exclusive_minimum']:g}")
    elif md.get("minimum") is not None:
        rng.append(f">= {md['minimum']:g}")
    if md.get("maximum") is not None:
        rng.append(f"<= {md['maximum']:g}")
    if md.get("exclusive_maximum") is not None:
        rng.append(f"< {md['exclusive_maximum']:g}")
    parts = [text]
    if unit and unit != "1":
        parts.append(f"[{unit}]")
    if rng:
        parts.append("(" + ", ".join(rng) + ")")
    default = f.default
    parts.append(f"(default: {'method default' if default is None else default})")
    methods = md.get("methods")
    if methods:
        parts.append(f"(methods: {', '.join(methods)})")
    return " ".join(p for p in parts if p)


def _add_params(parser, params_cls, *, group_title: str):
    """One flag per field of a parameter dataclass: name, type, unit, range and default from its metadata."""
    import dataclasses

    group = parser.add_argument_group(group_title)
    for f in dataclasses.fields(params_cls):
        kind = str(f.type)
        flag = _param_flag(f)
        if "bool" in kind:
            group.add_argument(flag, dest=f.name, action=argparse.BooleanOptionalAction, default=None,
                               help=_param_help(f))
        elif "tuple" in kind:
            group.add_argument(flag, dest=f.name, type=_int_list(flag), default=None, metavar="K0,K1,...",
                               help=_param_help(f))
        else:
            typ = int if kind.startswith("int") else float
            group.add_argument(flag, dest=f.name, type=typ, default=None, help=_param_help(f))


def _int_list(flag):
    def parse(text: str):
        try:
            return tuple(int(t) for t in text.split(",") if t.strip())
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} takes comma-separated integers, got {text!r}") from None
    return parse


def _params_from_args(args, params_cls, *, where: str):
    """The dataclass from the flags given (the others keep their defaults); range errors name the flag."""
    import dataclasses

    given = {f.name: getattr(args, f.name) for f in dataclasses.fields(params_cls)
             if getattr(args, f.name, None) is not None}
    return params_cls.from_mapping(given, where=where)


def _cmd_extract(args) -> int:
    import warnings

    from .io.h5part import ParticleFileError
    from .pipeline.extract import extract_frame_files
    from .surface import ExtractParams

    try:
        params = _params_from_args(args, ExtractParams, where="mpfluids extract")
    except ValueError as exc:
        print(f"mpfluids extract: error: {exc}", file=sys.stderr)
        return 2
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            summary = extract_frame_files(args.frames, args.out, frame=args.frame, method=args.method, params=params,
                                          write_fields=args.fields, particle_diameter=args.particle_diameter,
                                          support_radius=args.support_radius)
        for w in caught:
            print(f"mpfluids extract: warning: {w.message}", file=sys.stderr)
    except (ParticleFileError, ValueError) as exc:
        print(f"mpfluids extract: error: {exc}", file=sys.stderr)
        return 2
    print("\n".join(summary.lines()))
    return 0


def _add_extract(sub):
    from .surface import METHODS, ExtractParams

    p = sub.add_parser(
        "extract", help="extract one closed surface mesh per phase from a particle frame",
        description="Extract one closed surface per phase (PLY, binary little-endian) from an H5Part frame; "
                    "a foreign file needs only Step#0 x, y, z, phase and the root attributes particle_diameter, "
                    "support_radius, rest_density. Lengths in metres.")
    p.add_argument("frames", metavar="FRAMES.h5", type=Path, help="H5Part particle file")
    p.add_argument("--method", default="multiphase", choices=list(METHODS),
                   help="reconstruction method: " + "; ".join(f"{k}: {v.description}" for k, v in METHODS.items()))
    p.add_argument("--frame", type=int, default=None, metavar="K",
                   help="frame index, negative counts from the end (default: the last frame)")
    p.add_argument("--out", required=True, type=Path, metavar="DIR", help="output directory for phase_<k>.ply")
    p.add_argument("--support-radius", type=float, default=None, metavar="H",
                   help="kernel support radius h [m] (default: the file's support_radius)")
    p.add_argument("--particle-diameter", type=float, default=None, metavar="D",
                   help="particle diameter d [m] (default: the file's particle_diameter)")
    p.add_argument("--fields", action="store_true",
                   help="also write fields.npz (the per-phase implicit functions on the grid), which "
                        "`mpfluids measure` needs")
    _add_params(p, ExtractParams, group_title="extraction parameters (ExtractParams)")
    p.set_defaults(func=_cmd_extract)
    return p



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

    _add_extract(sub)

    m = sub.add_parser("measure", help="interface gaps and overlaps, free surface, volumes of one extraction",
                       description="Measure an extraction directory (phase_<k>.ply + fields.npz from "
                                   "`mpfluids extract --fields`) against its particle frame: gap and overlap "
                                   "thickness per phase pair [d], free-surface offset [d], phase volumes, normal noise. "
                                   "Writes JSON and a cut-away section (labels on the y mid-plane, .npz).")
    m.add_argument("frames", metavar="FRAMES.h5", help="the H5Part particle file the meshes came from")
    m.add_argument("meshes", metavar="DIR", help="extraction directory (phase_<k>.ply, fields.npz)")
    m.add_argument("--out", required=True, help="measures JSON")
    m.add_argument("--section", help="cut-away labels .npz (default: beside --out)")
    m.add_argument("--frame", type=int, default=None, metavar="K",
                   help="frame index (default: the frame at the time stored in fields.npz)")
    m.add_argument("--scene", help="name stored in the JSON (default: the file's stem)")
    from .metrics.params import MeasureParams

    _add_params(m, MeasureParams, group_title="measure parameters (MeasureParams)")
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
