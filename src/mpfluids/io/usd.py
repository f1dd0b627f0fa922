"""One USD file holding a mesh sequence: each phase a time-sampled ``UsdGeom.Mesh``.

Blender, Houdini and Omniverse open it as one animated scene. Needs the optional extra
``usd`` (PyPI ``usd-core``, module ``pxr``); :func:`usd_available` says whether it is there.

Layout: ``/<root>/<phase>`` meshes (``subdivisionScheme = none``, ``orientation =
rightHanded``: triangles counter-clockwise seen from outside), with ``points``,
``faceVertexCounts``, ``faceVertexIndices``, ``extent`` and, if given, vertex
``normals`` sampled at every time code; time code = frame number; the stage's start and
end time codes are the first and last frame, ``timeCodesPerSecond`` (and
``framesPerSecond``) the frame rate; ``upAxis`` and ``metersPerUnit = 1`` as given.
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import numpy as np

from .atomic import atomic_file

__all__ = ["usd_available", "write_usd_sequence"]


def usd_available() -> bool:
    """True if ``pxr`` (usd-core) can be imported."""
    return importlib.util.find_spec("pxr") is not None


def _prim_name(name: str) -> str:
    clean = re.sub(r"[^A-Za-z0-9_]", "_", str(name))
    return clean if clean and not clean[0].isdigit() else "_" + clean


def write_usd_sequence(path, frames, *, phase_names, frames_per_second: float = 24.0, up_axis: str = "Z",
                       root: str = "Fluid", comment: str | None = None) -> Path:
    """Write a mesh sequence to one USD file (``.usd``, ``.usdc`` or ``.usda``), atomically.

    Parameters
    ----------
    path : str or Path
    frames : iterable of (int, dict)
        ``(frame_number, {phase_name: (vertices (m, 3), faces (f, 3), normals (m, 3) or None)})``
        in increasing frame number; consumed one frame at a time (the meshes need not all fit
        in memory). A phase missing from a frame gets an empty mesh at that time code.
    phase_names : sequence of str
        One mesh prim per name (non-identifier characters become ``_``).
    frames_per_second : float
        Time codes per second [1/s], positive: 1 / (seconds between frame numbers).
    up_axis : {"Z", "Y"}
        The stage's up axis (that of the coordinates given).
    root : str
        Name of the root Xform.
    comment : str, optional
        The layer's comment.

    Returns
    -------
    Path

    Raises
    ------
    ImportError
        Without usd-core (``pip install 'mpfluids[usd]'``).
    ValueError
        For a non-increasing frame number or bad arrays.
    """
    try:
        from pxr import Gf, Sdf, Usd, UsdGeom, Vt
    except ImportError as exc:
        raise ImportError("USD output needs usd-core: pip install usd-core (the 'usd' extra)") from exc
    if not frames_per_second > 0:
        raise ValueError(f"frames_per_second must be positive, got {frames_per_second!r}")
    if up_axis not in ("Y", "Z"):
        raise ValueError(f"up_axis must be 'Y' or 'Z', got {up_axis!r}")
    path = Path(path)
    if path.suffix.lower() not in (".usd", ".usdc", ".usda"):
        raise ValueError(f"{path}: a USD file must end in .usd, .usdc or .usda")
    names = [str(n) for n in phase_names]
    with atomic_file(path) as tmp:
        stage = Usd.Stage.CreateNew(str(tmp))
        UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y if up_axis == "Y" else UsdGeom.Tokens.z)
        UsdGeom.SetStageMetersPerUnit(stage, 1.0)
        top = UsdGeom.Xform.Define(stage, Sdf.Path("/" + _prim_name(root)))
        stage.SetDefaultPrim(top.GetPrim())
        if comment:
            stage.GetRootLayer().comment = str(comment)
        meshes = {}
        for n in names:
            mesh = UsdGeom.Mesh.Define(stage, top.GetPath().AppendChild(_prim_name(n)))
            mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
            mesh.CreateOrientationAttr(UsdGeom.Tokens.rightHanded)
            mesh.GetPrim().SetCustomDataByKey("mpfluids:phase", n)
            meshes[n] = mesh
        first = last = None
        for number, phases in frames:
            t = float(number)
            if last is not None and t <= last:
                raise ValueError(f"frame numbers must increase, got {number} after {last:g}")
            first = t if first is None else first
            last = t
            for n in names:
                v, f, nrm = phases.get(n, (np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), None))
                v = np.ascontiguousarray(v, dtype=np.float32).reshape(-1, 3)
                f = np.ascontiguousarray(f, dtype=np.int32).reshape(-1, 3)
                mesh = meshes[n]
                mesh.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(v), t)
                mesh.GetFaceVertexCountsAttr().Set(Vt.IntArray.FromNumpy(np.full(f.shape[0], 3, np.int32)), t)
                mesh.GetFaceVertexIndicesAttr().Set(Vt.IntArray.FromNumpy(f.ravel()), t)
                lo, hi = (v.min(axis=0), v.max(axis=0)) if v.shape[0] else (np.zeros(3), np.zeros(3))
                mesh.GetExtentAttr().Set(Vt.Vec3fArray([Gf.Vec3f(*map(float, lo)), Gf.Vec3f(*map(float, hi))]), t)
                if nrm is not None:
                    nrm = np.ascontiguousarray(nrm, dtype=np.float32).reshape(-1, 3)
                    if nrm.shape != v.shape:
                        raise ValueError(f"phase {n!r} frame {number}: normals {nrm.shape} do not match vertices "
                                         f"{v.shape}")
                    mesh.GetNormalsAttr().Set(Vt.Vec3fArray.FromNumpy(nrm), t)
                    mesh.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
        if first is None:
            raise ValueError("no frames to write")
        stage.SetStartTimeCode(first)
        stage.SetEndTimeCode(last)
        stage.SetTimeCodesPerSecond(float(frames_per_second))
        stage.SetFramesPerSecond(float(frames_per_second))
        stage.GetRootLayer().Save()
        del stage
    return path
