"""Command line: ``mpfluids simulate | extract | measure | render``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["main"]


def _cmd_simulate(args) -> int:
    from .pipeline.simulate import simulate_to_file
    from .scene import SceneError, load_scene
    from .parallel import set_threads
    from .sph.simulate import SimulationError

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


def _extraction_dir(meshes, *, particles=None, frame=None):
    """``DIR`` as measure and render read it: the workflow's (``phase_<k>.ply``) as it is, or frame K
    of an ``mpfluids extract`` output (``<phase>_<K:04d>.ply``; default its last frame).

    Returns (context manager yielding the directory, frame number or the ``frame`` given).
    """
    import contextlib

    from .io.h5part import frame_count, read_frame
    from .pipeline.sequence import frame_as_extraction_dir, sequence_frames

    d = Path(meshes)
    found = {} if (d / "phase_0.ply").exists() else sequence_frames(d)
    if not found:
        return contextlib.nullcontext(d), frame
    names = None
    n = frame_count(particles) if particles is not None else None
    if frame is None:
        number = max(found)
    elif n is not None:
        number = frame + n if frame < 0 else frame
        if not 0 <= number < n:
            raise ValueError(f"--frame {frame}: {particles} has frames 0 to {n - 1}")
    else:
        number = frame if frame >= 0 else sorted(found)[frame]
    if number not in found:
        raise ValueError(f"{d}: no <phase>_{number:04d}.ply (frames there: {', '.join(map(str, found))})")
    if particles is not None:
        fr = read_frame(particles, 0)
        names = list(fr.phase_names or [f"phase_{k}" for k in range(fr.n_phases)])
    return frame_as_extraction_dir(d, number, names or found[number]), number


def _check_measure(args) -> None:
    """The flags alone: ``args.params`` from them (ValueError naming the flag's key and range)."""
    from .metrics.params import MeasureParams

    args.params = MeasureParams.from_args(args)


def _cmd_measure(args) -> int:
    from .io.frame import ParticleFileError

    try:
        view, frame = _extraction_dir(args.meshes, particles=args.particles, frame=args.frame)
        with view as d:
            return _measure_dir(args, d, frame, args.params)
    except (OSError, ParticleFileError, ValueError) as exc:
        print(f"mpfluids measure: error: {exc}", file=sys.stderr)
        return 2


def _measure_dir(args, meshes, frame, params) -> int:
    import numpy as np

    from .io.fields import load_fields
    from .io.frame import ParticleFileError
    from .io.h5part import frame_times
    from .pipeline.measure import measure_frame_files

    fields = Path(meshes) / "fields.npz"
    if not fields.exists():
        print(f"mpfluids measure: error: {fields} not found (run `mpfluids extract ... --fields`)", file=sys.stderr)
        return 2
    try:
        times = frame_times(args.particles)
    except (OSError, ParticleFileError) as exc:
        print(f"mpfluids measure: error: {args.particles}: {exc}", file=sys.stderr)
        return 2
    _, _, meta = load_fields(fields)
    if frame is None:  # the frame the meshes were extracted from
        frame = int(np.argmin(np.abs(times - meta["time"]))) if len(times) else 0
    elif frame < 0:
        frame += len(times)
    if not 0 <= frame < len(times):
        print(f"mpfluids measure: error: --frame {args.frame}: {args.particles} has frames 0 to {len(times) - 1}",
              file=sys.stderr)
        return 2
    out = Path(args.out)
    section = Path(args.section) if args.section else out.with_suffix(".section.npz")
    try:
        doc = measure_frame_files(args.particles, meshes, out, section, scene=args.scene or Path(args.particles).stem,
                                  method=meta["method"], frame=frame,
                                  params=params)
    except (ParticleFileError, ValueError) as exc:
        print(f"mpfluids measure: error: {exc}", file=sys.stderr)
        return 2
    s = doc["surface"]
    print(f"{args.particles} frame {frame}, method {meta['method']}: gap {s['gap_thickness_d']:.3g} d, overlap "
          f"{s['overlap_thickness_d']:.3g} d, free surface {s['free_surface_median_d']:+.3g} d, normal noise "
          f"{s['normal_noise_deg']:.3g} deg -> {out} (per pair and per phase inside), {section}")
    return 0


def _cmd_render(args) -> int:
    from .io.frame import ParticleFileError
    from .pipeline.render import render_extraction

    try:
        view, _ = _extraction_dir(args.meshes, particles=args.particles, frame=args.frame)
        with view as d:
            n = render_extraction(d, args.out, frames=args.particles, window_size=tuple(args.size), title=args.title)
    except (OSError, ParticleFileError, ValueError) as exc:
        print(f"mpfluids render: error: {exc}", file=sys.stderr)
        return 2
    print(f"{n} phase meshes -> {args.out}")
    return 0


def _check_extract(args) -> None:
    """The flags alone: exclusive pairs, and ``args.params`` from them (ValueError naming what is wrong)."""
    from .surface.params import ExtractParams

    if args.frame is not None and args.frames is not None:
        raise ValueError("give --frame K or --frames A:B[:S], not both")
    if args.particle_radius is not None and args.particle_diameter is not None:
        raise ValueError("give --particle-radius or --particle-diameter, not both")
    if args.support_radius is not None and args.smoothing_length is not None:
        raise ValueError("give --support-radius or --smoothing-length, not both")
    args.params = ExtractParams.from_args(args)


def _cmd_extract(args) -> int:
    import warnings

    from .io.frame import ParticleFileError
    from .io.mesh import MeshFileError
    from .io.usd import usd_available
    from .pipeline.sequence import H5PartFrames, extract_sequence, open_frames

    def fail(msg) -> int:
        print(f"mpfluids extract: error: {msg}", file=sys.stderr)
        return 2

    params = args.params
    if args.usd is not None and not usd_available():
        return fail("--usd needs usd-core (pip install 'mpfluids[usd]')")
    try:
        frames = open_frames(args.inputs, particle_radius=args.particle_radius,
                             particle_diameter=args.particle_diameter, support_radius=args.support_radius,
                             smoothing_length=args.smoothing_length, rest_density=args.rest_density, up=args.up,
                             frame_interval=args.frame_interval)
        container = None
        selection = args.frames
        if isinstance(frames, H5PartFrames):
            from .io.h5part import read_container  # h5py: for H5Part inputs only

            container = read_container(frames.path)  # lost particles are left out, as the workflow does
            if args.frame is not None:
                k = args.frame + len(frames.numbers) if args.frame < 0 else args.frame
                if k not in frames.numbers:
                    return fail(f"--frame {args.frame}: {frames.path} has frames 0 to {len(frames.numbers) - 1}")
                selection = str(k)
        elif args.frame is not None:
            selection = str(args.frame)
        attributes = [a for a in (args.attributes or "").split(",") if a.strip()]
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            summary = extract_sequence(frames, args.out, method=args.method, params=params, container=container,
                                       selection=selection, fmt=args.format, normals=args.normals,
                                       attributes=attributes, smooth_iterations=args.taubin,
                                       decimate=args.decimate, usd=args.usd, fields=args.fields,
                                       progress=not args.quiet, jobs=args.jobs)
        for w in caught:
            print(f"mpfluids extract: warning: {w.message}", file=sys.stderr)
    except (ParticleFileError, MeshFileError, ValueError, OSError) as exc:
        return fail(exc)
    for k in summary.computed:
        tri = ", ".join(f"{n} {t}" for n, t in zip(summary.phase_names, summary.triangles[k]))
        lost = f", {summary.lost[k]} lost particles left out" if summary.lost.get(k) else ""
        print(f"frame {k}: {tri} triangles{lost}")
    print(f"{frames.describe()}: {len(summary.computed)} frames extracted, {len(summary.skipped)} already there, "
          f"method {args.method} -> {args.out}/<phase>_<frame:04d>.{args.format}"
          + (f", {summary.usd}" if summary.usd else "") + f" ({summary.seconds:.1f} s)")
    return 0


def _add_extract(sub):
    from .io.formats import MESH_FORMATS, PARTICLE_ATTRIBUTES
    from .surface.params import METHODS, ExtractParams

    p = sub.add_parser(
        "extract", help=_COMMANDS["extract"],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Extract one closed surface per phase and frame, gap-free between phases, into "
                    "OUT/<phase>_<frame:04d>.<format> (sequences Blender and ParaView import as such).\n\n"
                    "INPUT is either one H5Part file (`mpfluids simulate` output, or any file with Step#K groups "
                    "x, y, z, phase and root attributes particle_diameter, support_radius, rest_density; frame "
                    "= step index; particles lost from a stored scene's container are left out), or one "
                    "NAME=PATTERN per phase, PATTERN a VTK legacy, VTU/VTP, PLY (points) or BGEO file or a {} "
                    "sequence of them (frame = the number in the file name), e.g.\n"
                    "  mpfluids extract heavy='export/vtk/ParticleData_heavy_{}.vtk' "
                    "light='export/vtk/ParticleData_light_{}.vtk' \\\n"
                    "      --particle-radius 0.05 --up y --method multiphase --out meshes/\n\n"
                    "Frames whose files all exist are skipped (a killed run continues). Lengths in metres. "
                    "`mpfluids measure FRAMES.h5 OUT --frame K` and `mpfluids render OUT --frame K` read frame K "
                    "of this output (with --fields for measure); the workflow's per-frame directories hold the "
                    "same bits as phase_<k>.ply + fields.npz, phase k being the k-th NAME (or the H5Part file's "
                    "k-th phase name).")
    p.add_argument("inputs", nargs="+", metavar="INPUT", help="FRAMES.h5, or NAME=PATTERN per phase (in order)")
    p.add_argument("--out", required=True, type=Path, metavar="DIR", help="output directory")
    p.add_argument("--method", default="partition", choices=list(METHODS),
                   help="reconstruction method (default: partition): "
                        + "; ".join(f"{k}: {v.description}" for k, v in METHODS.items()))
    sel = p.add_argument_group("frames")
    sel.add_argument("--frames", default=None, metavar="A:B[:S]",
                     help="frame numbers A to B (both included; either may be empty), every S-th (default: all)")
    sel.add_argument("--frame", type=int, default=None, metavar="K",
                     help="one frame (for an H5Part file negative counts from the end)")
    sel.add_argument("--jobs", type=int, default=1, metavar="N",
                     help="extract N frames at once in worker processes, each with 1/N of the threads (default: 1, "
                          "one frame at a time with all threads; N frames' grids must fit in memory)")
    sel.add_argument("--frame-interval", type=float, default=None, metavar="SECONDS",
                     help="time between consecutive frame numbers of NAME=PATTERN inputs [s] (frame times and "
                          "the USD frame rate; default: 24 frames per second in USD)")
    size = p.add_argument_group("particles")
    size.add_argument("--particle-radius", type=float, default=None, metavar="R",
                      help="particle radius [m] (splashsurf's flag; diameter d = 2R)")
    size.add_argument("--particle-diameter", type=float, default=None, metavar="D",
                      help="particle diameter d [m] (default for H5Part: the file's particle_diameter)")
    size.add_argument("--support-radius", type=float, default=None, metavar="H",
                      help="kernel support radius h [m] (default: the file's, or 2 d for NAME=PATTERN inputs)")
    size.add_argument("--smoothing-length", type=float, default=None, metavar="L",
                      help="splashsurf's smoothing length, in multiples of the particle radius: h = 2 L R")
    size.add_argument("--rest-density", action="append", default=None, metavar="NAME=VALUE",
                      help="rest density of phase NAME [kg/m^3], repeatable; only orders the phases "
                           "(default: the order given)")
    size.add_argument("--up", choices=["z", "y"], default="z",
                      help="up axis of NAME=PATTERN inputs (y for SPlisHSPlasH); meshes are written in the input's "
                           "axes (default: z)")
    out = p.add_argument_group("output")
    out.add_argument("--format", default="ply", choices=list(MESH_FORMATS), help="mesh format (default: ply)")
    out.add_argument("--normals", action="store_true", help="vertex normals from the field's gradient")
    out.add_argument("--attributes", default=None, metavar="NAMES",
                     help=f"comma-separated particle quantities interpolated onto the vertices (SPH): "
                          f"{', '.join(PARTICLE_ATTRIBUTES)} (not in OBJ)")
    out.add_argument("--taubin", type=int, default=0, metavar="N",
                     help="N iterations of volume-preserving Taubin smoothing of every mesh (default: 0, off)")
    out.add_argument("--decimate", type=float, default=None, metavar="R",
                     help="remove the fraction R in (0, 1) of the triangles (default: off)")
    out.add_argument("--usd", type=Path, default=None, metavar="FILE",
                     help="also write FILE (.usd/.usda/.usdc): every phase as a time-sampled mesh (needs usd-core)")
    out.add_argument("--fields", action="store_true",
                     help="also write OUT/fields_<frame:04d>.npz (the per-phase implicit functions on the grid)")
    out.add_argument("--quiet", action="store_true", help="no progress bar")
    ExtractParams.add_arguments(p, title="extraction parameters (ExtractParams)")
    p.set_defaults(func=_cmd_extract, check=_check_extract)
    return p


#: The sub-commands and their one-line help, in the order ``mpfluids --help`` lists them.
_COMMANDS = {
    "simulate": "run a scene file, write H5Part frames",
    "extract": "extract one closed surface mesh per phase and frame from particle files",
    "measure": "interface gaps and overlaps, free surface, volumes of one extraction",
    "render": "render an extraction's phase meshes off-screen to a PNG",
}


def _add_simulate(sub):
    s = sub.add_parser("simulate", help=_COMMANDS["simulate"])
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
    return s


def _add_measure(sub):
    from .metrics.params import MeasureParams

    m = sub.add_parser("measure", help=_COMMANDS["measure"],
                       description="Measure an extraction directory (phase_<k>.ply + fields.npz from "
                                   "`mpfluids extract --fields`) against its particle frame: gap and overlap "
                                   "thickness per phase pair [d], free-surface offset [d], phase volumes, normal noise. "
                                   "Writes JSON and a cut-away section (labels on the y mid-plane, .npz).")
    m.add_argument("particles", metavar="FRAMES.h5", help="the H5Part particle file the meshes came from")
    m.add_argument("meshes", metavar="DIR", help="extraction directory: the workflow's (phase_<k>.ply, fields.npz) or "
                                                 "`mpfluids extract --fields` output (<phase>_<K:04d>.ply, "
                                                 "fields_<K:04d>.npz; frame K = --frame, default its last frame)")
    m.add_argument("--out", required=True, help="measures JSON")
    m.add_argument("--section", help="cut-away labels .npz (default: beside --out)")
    m.add_argument("--frame", type=int, default=None, metavar="K",
                   help="frame index (default: the frame at the time stored in fields.npz, or the last frame of "
                        "an `mpfluids extract` output)")
    m.add_argument("--scene", help="name stored in the JSON (default: the file's stem)")
    MeasureParams.add_arguments(m, title="measure parameters (MeasureParams)")
    m.set_defaults(func=_cmd_measure, check=_check_measure)
    return m


def _add_render(sub):
    r = sub.add_parser("render", help=_COMMANDS["render"],
                       description="Render phase_<k>.ply of an extraction directory off-screen (PyVista) to a PNG; "
                                   "with the particle file, in the scene's phase colours inside its container.")
    r.add_argument("meshes", metavar="DIR", help="extraction directory (phase_<k>.ply), or `mpfluids extract` output "
                                                 "(<phase>_<K:04d>.ply)")
    r.add_argument("--frame", type=int, default=None, metavar="K",
                   help="frame K of an `mpfluids extract` output (default: its last frame)")
    r.add_argument("--out", required=True, help="PNG file")
    r.add_argument("--particles", metavar="FRAMES.h5", help="the particle file: phase colours and container")
    r.add_argument("--size", type=int, nargs=2, default=[960, 720], metavar=("W", "H"), help="pixels")
    r.add_argument("--title", help="text in the image's corner")
    r.set_defaults(func=_cmd_render)
    return r


_BUILDERS = {"simulate": _add_simulate, "extract": _add_extract, "measure": _add_measure, "render": _add_render}


class _VersionAction(argparse.Action):
    """``--version``: the installed version, looked up only when asked for."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        from . import __version__

        print(f"mpfluids {__version__}")  # on stdout, as argparse's own version action
        parser.exit()


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The ``mpfluids`` argument parser.

    Parameters
    ----------
    command : str, optional
        Build only this sub-command's options (the others are listed with their help, and
        parse no option); "" builds none. Default: all. The options come from the parameter
        specs, so no command's parser imports the numerics.
    """
    p = argparse.ArgumentParser(prog="mpfluids", description=__doc__)
    p.add_argument("--version", action=_VersionAction, help="show the version and exit")
    sub = p.add_subparsers(dest="command", required=True)
    for name, add in _BUILDERS.items():
        if command is None or name == command:
            add(sub)
        else:
            sub.add_parser(name, help=_COMMANDS[name])
    return p


def main(argv=None, *, own_process: bool = False) -> int:
    """Parse ``argv`` (default ``sys.argv[1:]``) and run the command; returns its exit code.

    ``own_process``: the interpreter runs nothing but this command (the ``mpfluids``
    script), so numba's CPU target may be set up as
    :func:`mpfluids.startup.start_numba_target` does.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    # The command is the first word that is not an option (the top level has only flags).
    # Only its options are built (from the parameter specs: no numerics are imported).
    command = next((a for a in argv if not a.startswith("-")), None)
    args = build_parser(command if command in _BUILDERS else "").parse_args(argv)
    check = getattr(args, "check", None)
    if check is not None:  # flags that parse but are refused: answered before any kernel is set up
        try:
            check(args)
        except ValueError as exc:
            print(f"mpfluids {args.command}: error: {exc}", file=sys.stderr)
            return 2
    if own_process and args.command in _KERNEL_COMMANDS:
        from .startup import start_numba_target

        start_numba_target()
    return int(args.func(args) or 0)


# The commands that call numba kernels (render draws with VTK only).
_KERNEL_COMMANDS = ("simulate", "extract", "measure")


def run() -> None:
    """The ``mpfluids`` command: :func:`main`, then exit without the interpreter's teardown
    (:func:`mpfluids.startup.exit_without_teardown`). Errors, ``--help`` and Ctrl-C leave as
    usual."""
    from .startup import exit_without_teardown

    exit_without_teardown(main(own_process=True))


if __name__ == "__main__":
    run()
