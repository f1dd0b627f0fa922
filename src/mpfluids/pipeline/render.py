"""The render stage, file to file: extraction directories, cut-away labels, tables -> PNG figures.

Every output is written atomically.
"""

from __future__ import annotations

import collections
import json
import os
import subprocess
import tempfile
import threading
import time
from pathlib import Path

import h5py
import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import yaml

from ..io.atomic import atomic_dir, atomic_file
from ..io.h5part import frame_times, read_container, read_frame
from ..render.closeup import CLOSEUP_HALF_WIDTH, clip_to_box, closeup_patches
from ..io.usd import write_usd_sequence
from ..render.cycles import (ENGINES, CyclesError, RenderParams, blender_command, cycles_job, phase_arrays,
                             render_settings, require_bpy)
from ..render.paper import METHOD_LABELS, panel_grid
from ..render.plots import (compose_grid, plot_defects, plot_density_contrast, plot_health, plot_iso_sweep,
                            section_figure)
from ..render.scene import PanelRenderer, render_panel, scene_view
from .measure import read_phase_meshes

__all__ = ["save_figure", "save_image", "render_extraction", "render_scene_figure", "render_cycles_panels",
           "render_sections_figure", "render_settings", "require_bpy",
           "render_closeup_figure",
           "render_plots"]


def save_figure(fig, out_png) -> Path:
    """Write a matplotlib figure as a PNG (at the figure's dpi) and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    out_png : path-like

    Returns
    -------
    pathlib.Path
    """
    with atomic_file(out_png) as tmp:
        fig.savefig(tmp, format="png", dpi=fig.dpi)  # "figure" would mean the dpi it was created with
    plt.close(fig)
    return Path(out_png)


def save_image(image, out_png) -> Path:
    """Write an RGB image as a PNG.

    Parameters
    ----------
    image : uint8 ndarray, shape (height, width, 3)
    out_png : path-like

    Returns
    -------
    pathlib.Path
    """
    with atomic_file(out_png) as tmp:
        plt.imsave(tmp, np.asarray(image), format="png")
    return Path(out_png)


def _phase_colours(n_phases: int, colours=None) -> np.ndarray:
    """The frame's phase colours, or tab10's when it has none (or too few)."""
    if colours is not None and len(colours) >= n_phases:
        return np.asarray(colours, dtype=float)
    return np.array([matplotlib.colormaps["tab10"](k)[:3] for k in range(n_phases)])


def _emitter_points(h5path) -> np.ndarray:
    """Points (n, 3) [m] bounding the scene's emitters (a cube of the emitter's radius about
    its centre), so that a pour stays in view; none for a file without a stored scene."""
    with h5py.File(h5path, "r") as f:
        text = f.attrs.get("scene")
    if text is None:
        return np.zeros((0, 3))
    spec = yaml.safe_load(text.decode() if isinstance(text, bytes) else text) or {}
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    pts = [np.asarray(e["center"], float) + float(e.get("radius", 0.0)) * corners
           for e in spec.get("emitters") or []]
    return np.concatenate(pts) if pts else np.zeros((0, 3))


def render_extraction(extract_dir, out_png, *, frames=None, window_size=(640, 480), title: str | None = None) -> int:
    """Render the phase meshes of one extraction directory to a PNG.

    Parameters
    ----------
    extract_dir : path-like
        Directory with ``phase_<k>.ply``.
    out_png : path-like
    frames : path-like, optional
        The H5Part file the meshes came from: its phase colours and the scene's container
        (glass or floor, and the camera); without it, tab10 colours and the meshes' bounds.
    window_size : (int, int)
        Width and height [pixels].
    title : str, optional

    Returns
    -------
    int
        The number of phase meshes drawn.

    Raises
    ------
    ValueError
        No ``phase_<k>.ply`` in ``extract_dir``, or every mesh empty without a container.
    mpfluids.io.h5part.ParticleFileError
        ``frames`` cannot be read.
    """
    extract_dir = Path(extract_dir)
    n = len(list(extract_dir.glob("phase_*.ply")))
    if n == 0:
        raise ValueError(f"no phase_<k>.ply in {extract_dir}")
    meshes = read_phase_meshes(extract_dir, n)
    colours = container = None
    include = np.zeros((0, 3))
    if frames is not None:
        colours = read_frame(frames, 0).phase_colours
        container = read_container(frames)
        include = _emitter_points(frames)
    lower = upper = None
    if container is None:
        verts = [m.vertices for m in meshes if m.n_triangles]
        if not verts:
            raise ValueError(f"every mesh in {extract_dir} is empty")
        allv = np.concatenate(verts)
        lower, upper = allv.min(axis=0), allv.max(axis=0)
    image = render_panel(meshes, _phase_colours(n, colours), lower=lower, upper=upper, window_size=window_size,
                         title=title, container=container, include=include)
    save_image(image, out_png)
    return n


def render_scene_figure(h5path, extract_dirs: dict, *, methods, frames, rows: str, out_png, panels_dir,
                        title: str, engine: str = "pyvista", params: RenderParams | None = None, threads: int = 1,
                        log=None) -> Path:
    """All panels of one scene (one camera, the scene's phase colours) and their labelled grid.

    The layout is :func:`mpfluids.render.paper.panel_grid`'s: methods lettered in the order
    given, the frames' times as labels; a legend names each phase's colour and density. The
    panels are PyVista's (:class:`mpfluids.render.scene.PanelRenderer`) or ray-traced by
    Blender's Cycles (:func:`render_cycles_panels`, one Blender process
    for the figure), from the same :class:`~mpfluids.render.scene.SceneView`; the labels and
    the grid are the same either way.

    Parameters
    ----------
    h5path : path-like
        The scene's H5Part file (phase colours, names and densities, container, emitters,
        frame times).
    extract_dirs : dict
        (method, frame) -> directory with ``phase_<k>.ply``.
    methods, frames : sequence of str, sequence of int
        The panels' methods and frame indices.
    rows : str
        "methods" (a row per method, a column per frame) or "frames" (a row per frame, a
        column per method).
    out_png : path-like
        The labelled grid.
    panels_dir : path-like
        Directory for the panels, ``{method}_{frame}.png``, and ``render.json`` (engine,
        settings, seconds; Cycles: wall-clock and CPU seconds per panel) (replaced as a whole).
    title : str
    engine : {"pyvista", "cycles"}
        :data:`mpfluids.render.cycles.ENGINES`.
    params : mpfluids.render.cycles.RenderParams or mapping, optional
        Panel height [pixels] (the width follows the container's shape) and Cycles' settings
        (a mapping: its fields, checked).
    threads : int
        CPU threads for Cycles.
    log : file-like, optional
        Blender's output and the render times.

    Returns
    -------
    pathlib.Path
        ``out_png``.

    Raises
    ------
    ValueError
        An unknown engine.
    mpfluids.render.cycles.CyclesError
        Cycles asked for, and no Python with bpy found, or Blender failed.
    """
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
    if not isinstance(params, RenderParams):
        params = RenderParams.from_mapping(params, where="render")
    first = read_frame(h5path, 0)
    colours = _phase_colours(first.n_phases, first.phase_colours)
    names = first.phase_names or [f"phase {k}" for k in range(first.n_phases)]
    densities = first.rest_density
    times = frame_times(h5path)
    layout = panel_grid(methods, frames, [times[fr] for fr in frames], rows=rows)
    view = scene_view(read_container(h5path), include=_emitter_points(h5path), height=params.panel_height)
    t0 = time.perf_counter()
    record = dict(engine=engine, **params.as_dict(), window_size=list(view.window_size))
    if engine == "cycles":
        meshes = {(m, fr): read_phase_meshes(extract_dirs[(m, fr)], colours.shape[0]) for m in methods for fr in frames}
        out = render_cycles_panels(view, colours, names, meshes, params=params, threads=threads, log=log)
        img = out["images"]
        record.update(threads=threads, denoiser=out["denoiser"],
                      panel_seconds={f"{m}_{fr}": s for (m, fr), s in out["seconds"].items()},
                      panel_cpu_seconds={f"{m}_{fr}": s for (m, fr), s in out["cpu_seconds"].items()})
    else:
        img = {}
        with PanelRenderer(view, colours) as renderer:
            for m in methods:
                for fr in frames:
                    img[(m, fr)] = renderer.render(read_phase_meshes(extract_dirs[(m, fr)], colours.shape[0]))
    record["seconds"] = time.perf_counter() - t0
    if log is not None:
        print(f"{engine}: {len(img)} panels of {view.window_size[0]} x {view.window_size[1]} pixels in "
              f"{record['seconds']:.1f} s", file=log)
    with atomic_dir(panels_dir) as tmp:
        for (m, fr), image in img.items():
            save_image(image, Path(tmp) / f"{m}_{fr}.png")
        (Path(tmp) / "render.json").write_text(json.dumps(record, indent=1))
    grid = [[img[cell] for cell in row] for row in layout["cells"]]
    legend = [(c, f"{n} ({rho:g} kg/m³)") for c, n, rho in zip(colours, names, densities)]
    fig = compose_grid(grid, row_labels=layout["row_labels"], col_labels=layout["col_labels"], title=title,
                       legend=legend)
    return save_figure(fig, out_png)


def render_cycles_panels(view, colours, phase_names, meshes, *, params: RenderParams | None = None,
                         threads: int = 1, log=None, workdir=None, timeout: float = 7200.0) -> dict:
    """Every panel of one figure ray-traced by Cycles, in one Blender process.

    Writes one USD file per method holding its frames as time samples
    (:func:`mpfluids.io.usd.write_usd_sequence`), the job of
    :func:`mpfluids.render.cycles.cycles_job`, runs :mod:`mpfluids.render.blender_cycles` in
    Blender's Python and reads the panels back.

    Parameters
    ----------
    view : mpfluids.render.scene.SceneView
        Camera, field of view, panel size and container of every panel.
    colours : array_like, shape (n_phases, 3)
        Phase colours, sRGB in [0, 1].
    phase_names : sequence of str
        One per phase (the USD prims' names).
    meshes : dict
        (method, frame) -> sequence of :class:`mpfluids.surface.Mesh`, one per phase [m];
        one panel each. Frames are the USD time codes (integers).
    params : RenderParams, optional
        Samples, denoising, transmission (``panel_height`` is the view's business).
    threads : int
        CPU threads Cycles uses.
    log : file-like, optional
        Blender's output, line by line as it comes, with the time per panel.
    workdir : path-like, optional
        Where the USD files, the job and the PNGs go (default: a temporary directory, removed).
    timeout : float
        Seconds before Blender is stopped [s].

    Returns
    -------
    dict
        ``images``: (method, frame) -> uint8 ndarray (height, width, 3); ``seconds``:
        (method, frame) -> render time of that panel in Blender [s]; ``cpu_seconds``: the
        same in CPU time of all of Blender's threads [s] (what a busy machine does not
        stretch); ``denoiser``: the denoiser used (None: none); ``total_seconds``: the whole
        call, Blender's start and the USD files included [s].

    Raises
    ------
    mpfluids.render.cycles.CyclesError
        No Python with bpy (naming the config key and how to install it), or Blender failed
        (with the end of its output).
    ImportError
        Without usd-core (the USD files).
    """
    t0 = time.perf_counter()
    params = params or RenderParams()
    command = blender_command("job.json")   # first: no bpy stops here, before any file is written
    names = [str(n) for n in phase_names]
    with tempfile.TemporaryDirectory(prefix="mpfluids-cycles-") as tmp:
        work = Path(workdir) if workdir is not None else Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        usd = {}
        for method in sorted({m for m, _ in meshes}):
            frames = sorted(fr for m, fr in meshes if m == method)
            usd[method] = write_usd_sequence(work / f"{method}.usdc",
                                             ((fr, phase_arrays(meshes[(method, fr)], names)) for fr in frames),
                                             phase_names=names, comment=f"mpfluids Cycles panels, method {method}")
        out_png = {key: work / f"{key[0]}_{key[1]}.png" for key in meshes}
        job = cycles_job(view, np.asarray(colours, float), names, [(m, fr, out_png[(m, fr)]) for m, fr in meshes],
                         usd=usd, params=params, threads=threads)
        job_file = work / "job.json"
        job_file.write_text(json.dumps(job))
        command[-1] = str(job_file)
        # Blender's own Python environment: no PYTHONPATH of ours (a numpy 2 on it breaks bpy).
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
        try:
            proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
                                    cwd=work)
        except OSError as exc:
            raise CyclesError(f"Blender's Python {command[0]} did not run the panels: {exc}") from None
        timer = threading.Timer(timeout, proc.kill)
        timer.start()
        tail, done = collections.deque(maxlen=60), []
        try:
            for line in proc.stdout:   # to the log as it comes: a figure takes minutes
                tail.append(line)
                if log is not None:
                    log.write(line)
                    log.flush()
                if line.startswith("MPFLUIDS-DONE "):
                    done.append(json.loads(line.split(" ", 1)[1]))
            code = proc.wait()
        finally:
            timer.cancel()
        if code != 0 or not done:
            raise CyclesError(f"Blender ({command[0]}) failed rendering {job_file} (exit {code}"
                              f"{', stopped after %g s' % timeout if code < 0 else ''}):\n{''.join(tail)}")
        images = {}
        for key, path in out_png.items():
            img = plt.imread(path)
            images[key] = (np.round(255 * img[..., :3]) if img.dtype != np.uint8 else img[..., :3]).astype(np.uint8)
    panels = done[0]["panels"]
    return dict(images=images, seconds={(p["method"], p["frame"]): p["seconds"] for p in panels},
                cpu_seconds={(p["method"], p["frame"]): p["cpu_seconds"] for p in panels},
                denoiser=done[0]["denoiser"], total_seconds=time.perf_counter() - t0)


def render_sections_figure(sections: dict, *, methods, frames, out_png, title: str) -> Path:
    """Cut-aways of one scene: a row per method (:data:`mpfluids.render.paper.METHOD_LABELS`), a column per frame.

    Parameters
    ----------
    sections : dict
        (method, frame) -> ``*.section.npz`` of :func:`mpfluids.pipeline.measure.measure_frame_files`.
    methods, frames : sequence of str, sequence of int
    out_png : path-like
    title : str

    Returns
    -------
    pathlib.Path
    """
    data = {key: dict(np.load(path)) for key, path in sections.items()}
    times = [float(data[(methods[0], fr)]["time"]) for fr in frames]
    grid = [[data[(m, fr)] for fr in frames] for m in methods]
    rows = [METHOD_LABELS.get(m, m).replace(" (", "\n(") for m in methods]
    fig = section_figure(grid, row_labels=rows, col_labels=[f"t = {t:.2f} s" for t in times], title=title)
    return save_figure(fig, out_png)


def render_plots(surfaces_csv, health_csv, contrast_csv, sweep_csv, *, defects_png, health_png, contrast_png,
                 sweep_png) -> list:
    """The metric plots: gap and overlap over time, simulation health, density contrast (Figure 2), iso sweep.

    Parameters
    ----------
    surfaces_csv, health_csv, contrast_csv, sweep_csv : path-like
        ``surfaces.csv``, ``health.csv``, ``density_contrast.csv`` and ``iso_sweep.csv`` of the measure stage.
    defects_png, health_png, contrast_png, sweep_png : path-like

    Returns
    -------
    list of pathlib.Path
    """
    return [save_figure(plot(pd.read_csv(table)), out)
            for plot, table, out in ((plot_defects, surfaces_csv, defects_png), (plot_health, health_csv, health_png),
                                     (plot_density_contrast, contrast_csv, contrast_png), (plot_iso_sweep, sweep_csv, sweep_png))]


def render_closeup_figure(h5path, extract_dirs: dict, *, methods, frame: int, out_png, title: str,
                          engine: str = "pyvista", params: RenderParams | None = None, threads: int = 1,
                          log=None) -> Path:
    """Close-ups of one frame: a patch of free surface and one of interface, every method side by side.

    The patches are :func:`mpfluids.render.closeup.closeup_patches` of the frame's particles
    (the same place for every method); each panel shows the meshes' faces inside the patch's
    box, lit and seen as the scene's panels are, by the scene figure's engine (PyVista, or
    Cycles: one Blender process per patch, every method's panel in it).

    Parameters
    ----------
    h5path : path-like
        The scene's H5Part file (the frame's particles, phase colours and names).
    extract_dirs : dict
        method -> directory with that frame's ``phase_<k>.ply``.
    methods : sequence of str
    frame : int
        Frame index in ``h5path``.
    out_png : path-like
    title : str
    engine : {"pyvista", "cycles"}
        :data:`mpfluids.render.cycles.ENGINES`.
    params : mpfluids.render.cycles.RenderParams or mapping, optional
        ``panel_height``: width and height of each (square) panel [pixels]; Cycles' settings.
    threads : int
        CPU threads for Cycles.
    log : file-like, optional
        Blender's output.

    Returns
    -------
    pathlib.Path
        ``out_png``.
    """
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
    if not isinstance(params, RenderParams):
        params = RenderParams.from_mapping(params, where="render")
    side = params.panel_height
    fr = read_frame(h5path, frame)
    colours = _phase_colours(fr.n_phases, fr.phase_colours)
    names = fr.phase_names or [f"phase {k}" for k in range(fr.n_phases)]
    patches = closeup_patches(fr.positions, fr.phase, fr.rest_density, particle_diameter=fr.particle_diameter)
    meshes = {m: read_phase_meshes(extract_dirs[m], fr.n_phases) for m in methods}
    grid, row_labels = [], []
    for patch in patches:
        view = scene_view(lower=patch.lower, upper=patch.upper, window_size=(side, side))
        shown = {m: [clip_to_box(mesh, patch.lower, patch.upper) if k in patch.phases else mesh.empty()
                     for k, mesh in enumerate(meshes[m])] for m in methods}
        if engine == "cycles":
            out = render_cycles_panels(view, colours, names, {(m, 0): shown[m] for m in methods}, params=params,
                                       threads=threads, log=log)
            grid.append([out["images"][(m, 0)] for m in methods])
        else:
            with PanelRenderer(view, colours) as renderer:
                # Several phases cut open together: their shared faces coincide (see render's doc).
                grid.append([renderer.render(shown[m], cull_back_faces=len(patch.phases) > 1) for m in methods])
        what = ", ".join(names[k] for k in patch.phases) if patch.name == "interface" else "all phases"
        row_labels.append(f"{patch.name} ({what})")
    legend = [(c, n) for c, n in zip(colours, names)]
    fig = compose_grid(grid, row_labels=row_labels, col_labels=[METHOD_LABELS.get(m, m) for m in methods],
                       title=f"{title} (t = {fr.time:.2f} s, boxes {2 * CLOSEUP_HALF_WIDTH:g} d wide)", legend=legend)
    return save_figure(fig, out_png)
