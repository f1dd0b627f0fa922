"""Stage ``extract`` over a sequence: particle frames in, one mesh file per phase and frame out.

:func:`extract_sequence` is what ``mpfluids extract`` runs over many frames: for each
selected frame number it builds the :class:`~mpfluids.io.frame.ParticleFrame` (from an
H5Part file, :class:`H5PartFrames`, or from one file per phase, :class:`PatternFrames`),
extracts every phase's surface with :func:`mpfluids.pipeline.extract.surfaces_of_frame`,
optionally smooths, decimates, computes normals and interpolates particle attributes, and
writes ``<out>/<phase>_<frame:04d>.<fmt>`` per phase (names Blender and ParaView import
as sequences), each file atomically. A frame whose files all exist is skipped, so a killed
run continues where it stopped. Frames run one after the other, each with all of numba's
threads, or (``jobs=N``) N at a time in worker processes. An optional USD file holding
every phase as a time-sampled mesh is written at the end from the mesh files.

Meshes are written in the input's axes: with ``up="y"`` the z-up meshes (and their
normals and vector attributes) are rotated back by :func:`mpfluids.io.particles.from_z_up`,
so that they overlay the particle files in the user's tool.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numba
import numpy as np

from ..io.frame import ParticleFileError
from ..io.formats import MESH_FORMATS, PARTICLE_ATTRIBUTES
from ..io.mesh import read_mesh
from ..io.particles import build_frame, common_frames, parse_phase_source, select_frames
from ..io.usd import write_usd_sequence
from ..startup import Helpers, is_cached, mark_cached, start as start_compiling
from ..parallel import set_threads
from .extract import extract_frame

__all__ = ["H5PartFrames", "PatternFrames", "open_frames", "parse_rest_densities", "SequenceSummary",
           "extract_sequence", "mesh_path", "fields_path", "sequence_frames", "frame_as_extraction_dir", "kernels_cached"]


class H5PartFrames:
    """The frames of an H5Part file; frame number = step index.

    Parameters
    ----------
    path : path of the H5Part file
    particle_diameter, support_radius : float, optional
        Override the file's values [m].
    """

    up = "z"

    def __init__(self, path, *, particle_diameter: float | None = None, support_radius: float | None = None):
        # h5py is imported only for H5Part inputs: the other formats start faster without it.
        from ..io.h5part import frame_times

        self.path = Path(path)
        t = frame_times(self.path)
        self.numbers = list(range(len(t)))
        if not self.numbers:
            raise ParticleFileError(f"{self.path}: no frames")
        self._d, self._h = particle_diameter, support_radius
        dt = np.diff(t)
        self.frame_interval = float(np.median(dt)) if dt.size and np.median(dt) > 0 else None

    def read(self, number: int):
        from ..io.h5part import read_frame

        fr = read_frame(self.path, number)
        if self._d is not None:
            fr.particle_diameter = float(self._d)
        if self._h is not None:
            fr.support_radius = float(self._h)
        return fr

    def describe(self) -> str:
        return str(self.path)


class PatternFrames:
    """Frames built from one file (or ``{}`` sequence) per phase; see :func:`mpfluids.io.particles.build_frame`.

    Parameters
    ----------
    sources : sequence of PhaseSource
    up : {"z", "y"}
    frame_interval : float, optional
        Seconds between consecutive frame numbers (times and the USD frame rate).
    **options
        ``particle_radius`` or ``particle_diameter``, ``support_radius`` or ``smoothing_length``,
        ``rest_density`` (passed to ``build_frame``).
    """

    def __init__(self, sources, *, up: str = "z", frame_interval: float | None = None, **options):
        self.sources = list(sources)
        self.numbers = common_frames(self.sources)
        self.up = up
        self.frame_interval = frame_interval
        self._options = options
        # Fail early on bad options or a bad first file; the frame is kept for the first read
        # of that number (a frame of a large export takes a while to read).
        self._kept = (self.numbers[0], self._build(self.numbers[0]))

    def __getstate__(self):
        return {**self.__dict__, "_kept": None}  # worker processes read their own frames

    def _build(self, number: int):
        return build_frame(self.sources, number, up=self.up, frame_interval=self.frame_interval, **self._options)

    def read(self, number: int):
        kept, self._kept = self._kept, None
        if kept is not None and kept[0] == number:
            return kept[1]
        return self._build(number)

    def describe(self) -> str:
        return ", ".join(f"{s.name}={s.pattern}" for s in self.sources)


def parse_rest_densities(items) -> dict | None:
    """``["heavy=1000", "light=500"]`` (``--rest-density NAME=VALUE``, repeated) -> {name: kg/m^3}; None if empty."""
    out = {}
    for item in items or ():
        name, sep, value = str(item).partition("=")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep or not name.strip():
            raise ValueError(f"--rest-density must be NAME=VALUE (kg/m^3), got {item!r}")
    return out or None


def open_frames(inputs, *, particle_radius: float | None = None, particle_diameter: float | None = None,
                support_radius: float | None = None, smoothing_length: float | None = None, rest_density=None,
                up: str = "z", frame_interval: float | None = None):
    """The frame source the command line names: one H5Part file, or ``NAME=PATTERN`` per phase.

    Parameters
    ----------
    inputs : sequence of str
        ``["run.h5"]`` (an H5Part file; its own sizes unless overridden, z up), or
        ``["heavy=export/vtk/ParticleData_heavy_{}.vtk", "light=..."]``.
    particle_radius, particle_diameter, support_radius, smoothing_length, rest_density, up, frame_interval
        As :func:`mpfluids.io.particles.build_frame` (``rest_density`` a dict or NAME=VALUE strings).

    Returns
    -------
    H5PartFrames or PatternFrames
    """
    inputs = [str(i) for i in inputs]
    if len(inputs) == 1 and "=" not in inputs[0]:
        if smoothing_length is not None or rest_density or up != "z" or particle_radius is not None:
            raise ValueError("--particle-radius, --smoothing-length, --rest-density and --up are for NAME=PATTERN "
                             "inputs; an H5Part file carries its own (override with --particle-diameter and "
                             "--support-radius)")
        return H5PartFrames(inputs[0], particle_diameter=particle_diameter, support_radius=support_radius)
    if not isinstance(rest_density, dict):
        rest_density = parse_rest_densities(rest_density)
    sources = [parse_phase_source(i) for i in inputs]
    return PatternFrames(sources, up=up, frame_interval=frame_interval, particle_radius=particle_radius,
                         particle_diameter=particle_diameter, support_radius=support_radius,
                         smoothing_length=smoothing_length, rest_density=rest_density)


def mesh_path(out_dir, phase_name: str, number: int, fmt: str) -> Path:
    """``<out_dir>/<phase>_<number:04d>.<fmt>``."""
    return Path(out_dir) / f"{phase_name}_{int(number):04d}.{fmt}"


def fields_path(out_dir, number: int) -> Path:
    """``<out_dir>/fields_<number:04d>.npz``: the per-phase implicit functions of frame ``number``."""
    return Path(out_dir) / f"fields_{int(number):04d}.npz"


def sequence_frames(out_dir, fmt: str = "ply") -> dict:
    """The frames of an ``mpfluids extract`` output directory: {frame number: [phase names]} (sorted names).

    Files ``<phase>_<frame:04d>.<fmt>``; an empty dict if there are none.
    """
    found = {}
    for p in Path(out_dir).glob(f"*_[0-9]*.{fmt}"):
        m = re.fullmatch(rf"(.+)_(\d{{4,}})\.{re.escape(fmt)}", p.name)
        if m and not p.name.startswith("."):
            found.setdefault(int(m.group(2)), []).append(m.group(1))
    return {k: sorted(v) for k, v in sorted(found.items())}


@contextlib.contextmanager
def frame_as_extraction_dir(out_dir, number: int, phase_names):
    """Frame ``number`` of an ``mpfluids extract`` output directory seen as the workflow's extraction directory.

    Yields a temporary directory with ``phase_<k>.ply`` -> ``<out_dir>/<phase_names[k]>_<number:04d>.ply``
    and, if :func:`fields_path` exists, ``fields.npz`` -> it (symbolic links), which
    :mod:`mpfluids.pipeline.measure` and :mod:`mpfluids.pipeline.render` read; removed afterwards.

    Raises
    ------
    ValueError
        If a phase's mesh is missing, naming the file.
    """
    out_dir = Path(out_dir)
    with tempfile.TemporaryDirectory(prefix="mpfluids-frame-") as tmp:
        tmp = Path(tmp)
        for k, name in enumerate(phase_names):
            src = mesh_path(out_dir, name, number, "ply")
            if not src.exists():
                raise ValueError(f"{src} not found (phase {k} of frame {number}; run `mpfluids extract`)")
            os.symlink(src.resolve(), tmp / f"phase_{k}.ply")
        if fields_path(out_dir, number).exists():
            os.symlink(fields_path(out_dir, number).resolve(), tmp / "fields.npz")
        yield tmp


def _stamp_name(method: str, vertex_data: bool) -> str:
    return f"extract-{method}" + ("-vertex-data" if vertex_data else "")


def kernels_cached(*, method: str, vertex_data: bool = False) -> bool:
    """Whether an extraction like this one has run since the kernels' sources last changed
    (:func:`mpfluids.startup.is_cached`; :func:`extract_sequence` leaves the stamp after
    its first frame). Cheap (no compile, no import of the kernels): it decides the "compiling
    kernels, first run only" notice and the compile helpers before the first extraction.

    Parameters
    ----------
    method : str
    vertex_data : bool
        Normals or attributes requested (they use kernels of their own).
    """
    return is_cached(_stamp_name(method, vertex_data), _kernel_sources())


def _kernel_sources() -> list:
    root = Path(__file__).resolve().parents[1]
    return [root / "kernels.py", root / "neighbours.py", root / "grid.py", *sorted((root / "surface").rglob("*.py"))]


@dataclass
class SequenceSummary:
    """What :func:`extract_sequence` did.

    Attributes
    ----------
    frames : list of int
        The selected frame numbers.
    computed, skipped : list of int
        Frames extracted by this call, and frames whose files all existed already.
    files : dict of int -> list of Path
        Mesh files per frame (one per phase, in phase order).
    phase_names : list of str
    triangles : dict of int -> list of int
        Triangles per phase of the computed frames.
    volume_changes : dict of int -> list of float
        Relative volume change per phase of smoothing and decimation together (computed frames).
    lost : dict of int -> int
        Particles left out per computed frame.
    usd : Path or None
    compiled : bool
        True if the kernels were not cached when the run started.
    seconds : float
        Wall-clock time of the whole call [s].
    """

    frames: list
    computed: list = field(default_factory=list)
    skipped: list = field(default_factory=list)
    files: dict = field(default_factory=dict)
    phase_names: list = field(default_factory=list)
    triangles: dict = field(default_factory=dict)
    volume_changes: dict = field(default_factory=dict)
    lost: dict = field(default_factory=dict)
    usd: Path | None = None
    compiled: bool = False
    seconds: float = 0.0


class _NoBar:
    """The progress bar of a quiet run: counts nothing, shows nothing."""

    def update(self, n=1):
        pass

    def close(self):
        pass


def extract_sequence(frames, out_dir, *, method: str, params=None, container=None, selection=None,
                     fmt: str = "ply", normals: bool = False, attributes=(), smooth_iterations: int = 0,
                     decimate: float | None = None, usd=None, fields: bool = False, progress: bool = True,
                     on_frame=None, log=None, jobs: int = 1) -> SequenceSummary:
    """Extract every selected frame of a sequence into one mesh file per phase.

    Parameters
    ----------
    frames : H5PartFrames or PatternFrames
        Where the particles come from (``numbers``, ``read(number)``, ``up``, ``frame_interval``).
    out_dir : path
        Output directory (created).
    method : str
        A name of :data:`mpfluids.surface.METHODS`.
    params : ExtractParams, optional
        Passed to :func:`~mpfluids.pipeline.extract.surfaces_of_frame`.
    container : Container, optional
        Particles lost from it are left out (H5Part runs of our simulator).
    selection : str or (start, stop, step), optional
        ``--frames A:B[:S]`` on the frame numbers (:func:`mpfluids.io.particles.parse_frames`);
        default every frame.
    fmt : {"ply", "vtk", "vtp", "obj"}
    normals : bool
        Write vertex normals from the field's gradient.
    attributes : sequence of str
        Names of :data:`~mpfluids.io.formats.PARTICLE_ATTRIBUTES` to interpolate onto the vertices (SPH, Shepard-normalised).
    smooth_iterations : int
        Taubin smoothing with volume restoration (:func:`~mpfluids.surface.postprocess.smooth_mesh`),
        0 = off (default).
    decimate : float in (0, 1), optional
        Fraction of triangles to remove by quadric decimation; default off.
    usd : path, optional
        Also write this USD file with every phase as a time-sampled mesh (needs usd-core).
    fields : bool
        Also write :func:`fields_path` per frame (the per-phase implicit functions, for ``mpfluids measure``).
    progress : bool
        Show a progress bar (frames per second, ETA) on stderr.
    on_frame : callable, optional
        Called as ``on_frame(number, paths)`` after each computed frame's files are written.
    log : callable, optional
        Receives one line (str) per message; default print to stderr.
    jobs : int
        Frames extracted at once, >= 1 (default 1: one after the other, each with all of
        numba's threads). With N > 1 the first frame to do runs here (compiling the kernels if
        they are not cached yet), the others in N worker processes with 1/N of the threads
        each; every frame takes its own memory, so N frames must fit at once. The files
        are the same bits either way.

    Returns
    -------
    SequenceSummary

    Raises
    ------
    ValueError
        For an unknown format or attribute, or a selection keeping no frame.
    ParticleFileError
        For unreadable input (naming the file).
    """
    t_start = time.perf_counter()
    log = log or (lambda line: print(line, file=sys.stderr))
    if fmt not in MESH_FORMATS:
        raise ValueError(f"format must be one of {', '.join(MESH_FORMATS)}, got {fmt!r}")
    attributes = [a.strip() for a in attributes if a.strip()]
    unknown = [a for a in attributes if a not in PARTICLE_ATTRIBUTES]
    if unknown:
        raise ValueError(f"unknown attribute(s) {unknown}; choose from {', '.join(PARTICLE_ATTRIBUTES)}")
    if decimate is not None and not 0.0 < decimate < 1.0:
        raise ValueError(f"decimate must lie in (0, 1) (the fraction of triangles removed), got {decimate!r}")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs (--jobs) must be a positive integer (frames extracted at once), got {jobs!r}")
    numbers = select_frames(frames.numbers, selection)
    if not numbers:
        raise ValueError(f"--frames {selection!r} keeps none of the frames {frames.numbers[0]}..{frames.numbers[-1]}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    first = frames.read(numbers[0])
    names = list(first.phase_names or [f"phase_{k}" for k in range(first.n_phases)])
    for name in attributes:
        if getattr(first, PARTICLE_ATTRIBUTES[name]) is None:
            raise ValueError(f"attribute {name!r} is not in the particle files of {frames.describe()}")
    summary = SequenceSummary(frames=numbers, phase_names=names)
    todo = []
    for k in numbers:
        paths = [mesh_path(out_dir, n, k, fmt) for n in names]
        summary.files[k] = paths
        needed = paths + [fields_path(out_dir, k)] if fields else paths
        (summary.skipped if all(p.exists() for p in needed) else todo).append(k)
    if summary.skipped:
        log(f"{len(summary.skipped)} of {len(numbers)} frames already written in {out_dir}, skipped")
    vertex_data = bool(normals or attributes)
    helpers = Helpers([])
    if todo and not kernels_cached(method=method, vertex_data=vertex_data):
        summary.compiled = True
        helpers = start_compiling(f"extract-{method}")
        log("compiling kernels, first run only (they are cached for the next runs)"
            + (f", {len(helpers) + 1} processes" if len(helpers) else ""))
    options = dict(method=method, params=params, container=container, normals=normals, attributes=attributes,
                   smooth_iterations=smooth_iterations, decimate=decimate, up=frames.up)
    files = {k: (summary.files[k], fields_path(out_dir, k) if fields else None) for k in todo}

    def record(number, n_lost, triangles, changes):
        summary.lost[number] = n_lost
        summary.triangles[number] = triangles
        summary.volume_changes[number] = changes
        summary.computed.append(number)
        if summary.compiled and len(summary.computed) == 1:
            helpers.stop()
            mark_cached(_stamp_name(method, vertex_data))
        if smooth_iterations or decimate:
            log(f"frame {number}: volume change " + ", ".join(f"{n} {c:+.3%}" for n, c in zip(names, changes)))
        bar.update(1)
        if on_frame is not None:
            on_frame(number, summary.files[number])

    if progress:
        from tqdm import tqdm  # only where a bar is shown: its import is about 30 ms of a quiet run

        bar = tqdm(total=len(todo), unit="frame", desc="extract", file=sys.stderr)
    else:
        bar = _NoBar()
    try:
        # With jobs, the first frame here: it compiles what is not cached yet, once, for the workers.
        here, rest = (todo[:1], todo[1:]) if jobs > 1 else (todo, [])
        for number in here:
            frame = first if number == numbers[0] else frames.read(number)
            record(number, *_extract_one(frame, *files[number], options))
        if rest:
            _extract_in_workers(frames, rest, files, options, jobs=min(jobs, len(rest)), record=record)
    finally:
        helpers.stop()
        bar.close()
    summary.computed.sort()
    if usd is not None:
        fps = 1.0 / frames.frame_interval if frames.frame_interval else 24.0
        summary.usd = write_usd_sequence(usd, _mesh_frames(summary, numbers, names), phase_names=names,
                                         frames_per_second=fps, up_axis="Y" if frames.up == "y" else "Z",
                                         comment=f"mpfluids extract method={method} from {frames.describe()}")
    summary.seconds = time.perf_counter() - t_start
    return summary


def _extract_one(frame, mesh_files, fields_file, options):
    """One frame's files; (lost particles, triangles per phase, volume change per phase)."""
    out = extract_frame(frame, mesh_files, fields_path=fields_file, **options)
    return out.n_lost, out.triangles, out.volume_changes


def _worker_frame(frames, number, mesh_files, fields_file, options):
    return number, _extract_one(frames.read(number), mesh_files, fields_file, options)


def _extract_in_workers(frames, numbers, files, options, *, jobs: int, record):
    """Frames ``numbers`` in ``jobs`` processes, each with 1/jobs of the threads; ``record`` them as they finish."""
    import multiprocessing  # only with --jobs: a one-process run does without both imports
    from concurrent.futures import ProcessPoolExecutor, as_completed

    threads = max(1, numba.get_num_threads() // jobs)
    # Fresh interpreters ("spawn"): forking a process whose numba threads are running is unsafe.
    with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"),
                             initializer=set_threads, initargs=(threads,)) as pool:
        futures = [pool.submit(_worker_frame, frames, k, *files[k], options) for k in numbers]
        try:
            for fut in as_completed(futures):
                number, result = fut.result()
                record(number, *result)
        except BaseException:
            pool.shutdown(wait=True, cancel_futures=True)  # files already written stay: a rerun skips them
            raise


def _mesh_frames(summary, numbers, names):
    """(number, {phase: (vertices, faces, normals)}) read back from the written files, one frame at a time."""
    for k in numbers:
        phases = {}
        for name, path in zip(names, summary.files[k]):
            m = read_mesh(path)
            phases[name] = (m.vertices, m.faces, m.normals)
        yield k, phases
