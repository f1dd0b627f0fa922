"""Binary little-endian PLY meshes (float32 vertices, int32 triangles), no dependency.

Layout written::

    ply
    format binary_little_endian 1.0
    comment <free text>
    element vertex M
    property float x / y / z
    element face F
    property list uchar int vertex_indices
    end_header
    M x (3 float32), then F x (uint8 3, 3 int32)

The reader accepts that layout (and the type aliases float32, int32, uint8,
``vertex_index``), which is what ParaView, Blender and trimesh write for triangle meshes
without extra properties.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

__all__ = ["write_ply", "read_ply", "MeshFileError"]

_FACE = np.dtype([("n", "u1"), ("v", "<i4", (3,))])
_FLOAT = {"float", "float32"}
_INT = {"int", "int32", "uint", "uint32"}
_UCHAR = {"uchar", "uint8", "char", "int8"}


class MeshFileError(ValueError):
    """A PLY file this module cannot read; the message names the file and the problem."""


def write_ply(path, vertices, faces, *, comment: str | None = None) -> Path:
    """Write a triangle mesh as binary little-endian PLY.

    Parameters
    ----------
    path : str or Path
        Output file (parent directories are created).
    vertices : array_like, shape (m, 3)
        Vertex positions [m]; stored as float32.
    faces : array_like of int, shape (f, 3)
        Vertex indices of each triangle, in ``0 .. m - 1``; stored as int32.
    comment : str, optional
        One line of free text for the header.

    Returns
    -------
    Path of the written file.
    """
    v = np.ascontiguousarray(vertices, dtype="<f4")
    f = np.asarray(faces)
    if v.ndim != 2 or v.shape[1] != 3:
        raise ValueError(f"vertices must have shape (m, 3), got {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3 or (f.size and not np.issubdtype(f.dtype, np.integer)):
        raise ValueError(f"faces must be an integer array of shape (f, 3), got {f.dtype} {f.shape}")
    if f.size and (f.min() < 0 or f.max() >= v.shape[0]):
        raise ValueError(f"faces index vertices outside 0..{v.shape[0] - 1}")
    if v.shape[0] > np.iinfo(np.int32).max:
        raise ValueError("too many vertices for int32 indices")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    header = ["ply", "format binary_little_endian 1.0"]
    if comment:
        header.append("comment " + " ".join(str(comment).split()))
    header += [f"element vertex {v.shape[0]}", "property float x", "property float y", "property float z",
               f"element face {f.shape[0]}", "property list uchar int vertex_indices", "end_header"]
    rec = np.empty(f.shape[0], dtype=_FACE)
    rec["n"] = 3
    rec["v"] = f
    # Written under a temporary name and renamed: a reader never sees half a mesh.
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        fh.write(("\n".join(header) + "\n").encode("ascii"))
        fh.write(v.tobytes())
        fh.write(rec.tobytes())
    os.replace(tmp, path)
    return path


def read_ply(path):
    """Read a binary little-endian triangle PLY written by :func:`write_ply` (or alike).

    Returns
    -------
    vertices : ndarray, shape (m, 3), float32 [m]
    faces : ndarray, shape (f, 3), int32

    Raises
    ------
    MeshFileError
        For another format, extra properties or non-triangle faces.
    """
    path = Path(path)
    data = path.read_bytes()
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise MeshFileError(f"{path}: not a PLY file (no 'ply' magic or 'end_header')")
    body = data.index(b"\n", end) + 1
    lines = [ln.strip() for ln in data[:end].decode("ascii", "replace").splitlines()]
    elements, current = [], None
    for ln in lines[1:]:
        tok = ln.split()
        if not tok or tok[0] in ("comment", "obj_info"):
            continue
        if tok[0] == "format":
            if tok[1:2] != ["binary_little_endian"]:
                raise MeshFileError(f"{path}: format {' '.join(tok[1:])!r} is not supported, only binary_little_endian")
        elif tok[0] == "element":
            current = (tok[1], int(tok[2]), [])
            elements.append(current)
        elif tok[0] == "property" and current is not None:
            current[2].append(tok[1:])
    names = [e[0] for e in elements]
    if names != ["vertex", "face"]:
        raise MeshFileError(f"{path}: expected elements ['vertex', 'face'], got {names}")
    (_, m, vprops), (_, nf, fprops) = elements
    if [p[-1] for p in vprops] != ["x", "y", "z"] or any(p[0] not in _FLOAT for p in vprops):
        raise MeshFileError(f"{path}: vertex properties must be float x, y, z, got {vprops}")
    if (len(fprops) != 1 or fprops[0][0] != "list" or fprops[0][1] not in _UCHAR or fprops[0][2] not in _INT
            or fprops[0][3] not in ("vertex_indices", "vertex_index")):
        raise MeshFileError(f"{path}: face property must be 'list uchar int vertex_indices', got {fprops}")
    need = body + 12 * m + _FACE.itemsize * nf
    if len(data) < need:
        raise MeshFileError(f"{path}: truncated, {len(data)} bytes, expected {need}")
    v = np.frombuffer(data, dtype="<f4", count=3 * m, offset=body).reshape(m, 3).astype(np.float32)
    rec = np.frombuffer(data, dtype=_FACE, count=nf, offset=body + 12 * m)
    if nf and np.any(rec["n"] != 3):
        raise MeshFileError(f"{path}: only triangles are supported")
    return v, rec["v"].astype(np.int32)
