"""Panels ray-traced by Blender's Cycles on the CPU: the host side (settings, finding Blender, the job).

The same panels as :class:`mpfluids.render.scene.PanelRenderer` draws (one
:class:`~mpfluids.render.scene.SceneView`: camera, field of view, panel size; one image per
method and frame), each ray-traced in Blender: the liquids in the phase colours, the
container (box, cylinder or goblet) as glass, a ground plane with soft shadows, denoised.
The labels, the legend and the grid stay with the host's matplotlib code
(:func:`mpfluids.pipeline.render.render_scene_figure`).

Blender's Python module ``bpy`` (the ``blender`` extra) pins numpy < 2 and one Python minor
version, so it usually lives in a venv of its own; :func:`bpy_python` finds it. The meshes
go to Blender as USD (:func:`mpfluids.io.usd.write_usd_sequence`, the writer of
``mpfluids extract --usd``): one file per method with the figure's frames as time samples.
One Blender process renders every panel of a figure, running
:mod:`mpfluids.render.blender_cycles` (standard library, ``bpy`` and ``numpy`` only) on the
JSON job of :func:`cycles_job`; :func:`mpfluids.pipeline.render.render_cycles_panels` writes
the files and runs it (only ``io`` and ``pipeline`` touch files).
"""

from __future__ import annotations

import importlib.util
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..params import Params, spec
from ..surface.attributes import mesh_vertex_normals

__all__ = ["ENGINES", "RenderParams", "render_settings", "bpy_python", "require_bpy", "BPY_INSTALL", "CyclesError",
           "box_glass", "phase_arrays", "cycles_job", "blender_command"]

#: The render engines of the workflow's ``render.engine``; the first is the default.
ENGINES = ("pyvista", "cycles")

#: How to make the venv with bpy that :func:`bpy_python` finds (as ``.ci/run`` does).
BPY_INSTALL = ("python3.11 -m venv ~/.cache/mpfluids/bpy-venv && ~/.cache/mpfluids/bpy-venv/bin/pip install "
               "'bpy>=4.2' 'numpy<2' (the 'blender' extra's bpy, in a venv of its own: it pins numpy<2 and "
               "Python 3.11), or set MPFLUIDS_BPY_PYTHON to a Python that has bpy")

_DEFAULT_VENV = Path.home() / ".cache" / "mpfluids" / "bpy-venv"
_SCRIPT = Path(__file__).with_name("blender_cycles.py")
#: Wall thickness of the glass [fraction of the container's size] and its gap below the ground.
_GLASS_THICKNESS = 0.004
_BOX_CLEARANCE = 0.015     # the box's glass this fraction of its size outside its walls, as container_mesh's


@dataclass(frozen=True, kw_only=True)
class RenderParams(Params):
    """The figures' render settings: the workflow config's ``render:`` keys other than ``engine``.

    ``panel_height`` sets both engines' panels; the others only Cycles'.
    """

    panel_height: int = spec(
        360, unit="pixels", ge=16, le=4096,
        help="height of each panel of a scene's figure; the width follows the container's shape on screen")
    samples: int = spec(
        16, unit="samples per pixel", ge=1, le=4096,
        help="Cycles' path-tracing samples per pixel (at most: adaptive sampling stops earlier where the "
             "image has converged); denoised, 16 look as 32 do at half the time")
    denoise: bool = spec(
        True, unit="", help="denoise each Cycles panel with OpenImageDenoise (if Blender's build has it)")
    transmission: float = spec(
        0.25, unit="1", ge=0.0, le=1.0,
        help="transmission weight of the liquids' Principled BSDF in Cycles: 0 opaque glossy liquid, 1 clear "
             "coloured liquid")


def render_settings(mapping, *, where: str) -> tuple:
    """The engine and the checked settings of a config's ``render:`` section.

    Parameters
    ----------
    mapping : mapping or None
        ``engine`` (one of :data:`ENGINES`, default ``"pyvista"``) and :class:`RenderParams` fields.
    where : str
        What the mapping is, named in errors (e.g. ``"config/paper.yaml: render"``).

    Returns
    -------
    (str, RenderParams)

    Raises
    ------
    ValueError
        An unknown engine, or a key or value :meth:`RenderParams.from_mapping` refuses.
    """
    mapping = dict(mapping or {})
    engine = mapping.pop("engine", ENGINES[0])
    if engine not in ENGINES:
        raise ValueError(f"{where}: engine = {engine!r}: allowed {', '.join(ENGINES)}")
    return engine, RenderParams.from_mapping(mapping, where=where)


def bpy_python() -> str | None:
    """The Python interpreter that has Blender's ``bpy``, or None.

    The first of: ``$MPFLUIDS_BPY_PYTHON``; this interpreter, if it has ``bpy``;
    ``$MPFLUIDS_BPY_VENV/bin/python`` (default ``~/.cache/mpfluids/bpy-venv``) if it exists.

    Returns
    -------
    str or None
        Its path (not checked further: running it says whether ``bpy`` imports).
    """
    given = os.environ.get("MPFLUIDS_BPY_PYTHON")
    if given:
        return given
    if importlib.util.find_spec("bpy") is not None:
        return sys.executable
    python = Path(os.environ.get("MPFLUIDS_BPY_VENV") or _DEFAULT_VENV) / "bin" / "python"
    return str(python) if python.exists() else None


class CyclesError(RuntimeError):
    """Blender could not be found or did not render."""


def require_bpy() -> str:
    """:func:`bpy_python`, or an error that names the config key and how to install bpy.

    Raises
    ------
    CyclesError
        No Python with bpy found.
    """
    python = bpy_python()
    if python is None:
        raise CyclesError("render.engine: cycles needs Blender's Python module bpy, and none was found "
                          f"(MPFLUIDS_BPY_PYTHON, this Python, {_DEFAULT_VENV}); make it with: {BPY_INSTALL}; "
                          "or set render.engine: pyvista")
    return python


def box_glass(lower, upper) -> tuple:
    """The glass of a box container: its four walls and floor (open at the top), slightly outside it.

    Parameters
    ----------
    lower, upper : array_like, shape (3,)
        The box's bounds [m].

    Returns
    -------
    (vertices float64 (8, 3) [m], faces int64 (10, 3))
        Triangles counter-clockwise seen from outside.
    """
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    pad = _BOX_CLEARANCE * (hi - lo)
    lo, hi = lo - pad, hi + pad
    v = np.array([[x, y, z] for z in (lo[2], hi[2]) for y in (lo[1], hi[1]) for x in (lo[0], hi[0])])
    # Corner k = x + 2 y + 4 z (bits of lower/upper); the floor, then the walls -y, +x, +y, -x.
    quads = [(0, 2, 3, 1), (0, 1, 5, 4), (1, 3, 7, 5), (3, 2, 6, 7), (2, 0, 4, 6)]
    faces = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))], dtype=np.int64)
    return v, faces


def _glass_surfaces(view) -> list:
    """The view's container glass as (vertices, faces) pairs: the cylinder's or goblet's, or a box's."""
    if view.kind == "box":
        return [box_glass(view.lower, view.upper)]
    out = []
    for g in view.glass:
        tri = g.triangulate()
        out.append((np.asarray(tri.points, float), tri.faces.reshape(-1, 4)[:, 1:].astype(np.int64)))
    return out


def phase_arrays(meshes, phase_names) -> dict:
    """One frame's phase meshes as :func:`mpfluids.io.usd.write_usd_sequence` takes them.

    Parameters
    ----------
    meshes : sequence of mpfluids.surface.Mesh
        One per phase [m].
    phase_names : sequence of str

    Returns
    -------
    dict
        name -> (vertices (m, 3) [m], faces (f, 3), area-weighted unit vertex normals (m, 3)
        or None for an empty mesh): Blender shades them smooth with these normals.
    """
    out = {}
    for name, mesh in zip(phase_names, meshes):
        if mesh.n_triangles == 0:
            out[str(name)] = (np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), None)
        else:
            out[str(name)] = (np.asarray(mesh.vertices), np.asarray(mesh.faces),
                              mesh_vertex_normals(mesh.vertices, mesh.faces))
    return out


def cycles_job(view, colours, phase_names, panels, *, usd: dict, params: RenderParams, threads: int) -> dict:
    """The job :mod:`mpfluids.render.blender_cycles` runs: every setting in its units.

    Parameters
    ----------
    view, colours, phase_names
        The panels' SceneView, the phase colours (n_phases, 3) in sRGB [0, 1] and names.
    panels : sequence of (method, frame, out_png)
        The panels, in order: frame = the USD time code.
    usd : dict
        method -> path of its USD file.
    params : RenderParams
    threads : int
        CPU threads for Cycles.

    Returns
    -------
    dict (JSON-ready)
    """
    glass = _glass_surfaces(view)
    points = np.concatenate([v for v, _ in glass]) if glass else np.array([view.lower, view.upper])
    size = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    thickness = _GLASS_THICKNESS * size
    return dict(resolution=list(view.window_size), samples=params.samples, denoise=params.denoise,
                threads=int(threads), transmission=params.transmission, size=size,
                camera=dict(position=list(view.camera[0]), focal=list(view.camera[1]), up=list(view.camera[2]),
                            view_angle=view.view_angle),
                phases=[dict(name=str(n), colour=[float(x) for x in c]) for n, c in zip(phase_names, colours)],
                glass=[dict(vertices=v.tolist(), faces=f.tolist()) for v, f in glass], glass_thickness=thickness,
                ground=float(min(points[:, 2].min(), view.lower[2]) - thickness),
                methods={m: str(p) for m, p in usd.items()},
                panels=[dict(method=m, frame=int(fr), out=str(out)) for m, fr, out in panels])


def blender_command(job_file) -> list:
    """The command that runs a job in Blender's Python (:func:`require_bpy`).

    ``-I``: not the script's directory first on ``sys.path``, where this module would hide
    Blender's own ``cycles`` add-on.
    """
    return [require_bpy(), "-I", str(_SCRIPT), str(job_file)]
