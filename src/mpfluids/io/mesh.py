"""Triangle meshes in the formats Blender, ParaView and Houdini import: PLY, VTK, VTP, OBJ.

Every writer takes float vertices (m, 3), int triangles (f, 3), optional per-vertex
``normals`` (m, 3) and named per-vertex ``attributes`` (float arrays (m,) or (m, 3)), and
writes through :func:`mpfluids.io.atomic.atomic_file` (a reader never sees half a mesh).
:func:`write_mesh` chooses the format by suffix.

- PLY (binary little-endian)::

      element vertex M: float x y z [nx ny nz] [name | name_x name_y name_z ...]
      element face F: list uchar int vertex_indices

- VTK legacy (``.vtk``, version 4.2, BINARY big-endian POLYDATA): POINTS float,
  POLYGONS, POINT_DATA with NORMALS ``Normals`` and SCALARS / VECTORS per attribute.
- VTP (VTK XML PolyData, inline base64 binary, UInt64 headers, little-endian): Points,
  Polys (connectivity, offsets as Int64), PointData with ``Normals`` and the attributes.
- OBJ (ASCII): ``v``, ``vn`` (if normals) and ``f a//a b//b c//c``; OBJ has no place for
  other attributes, so they are not written.

:func:`read_ply` (vertices and triangles) and :func:`read_mesh` (also normals and
attributes; PLY and OBJ) read what these writers write.
"""

from __future__ import annotations

import base64
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .atomic import atomic_file
from .formats import MESH_FORMATS
from .ply import ply_header

__all__ = ["write_ply", "read_ply", "write_vtk", "write_vtp", "write_obj", "write_mesh", "read_mesh", "MeshData",
           "MESH_FORMATS", "MeshFileError"]


_FACE = np.dtype([("n", "u1"), ("v", "<i4", (3,))])
_FLOAT = {"float", "float32"}
_INT = {"int", "int32", "uint", "uint32"}
_UCHAR = {"uchar", "uint8", "char", "int8"}


class MeshFileError(ValueError):
    """A mesh file this module cannot read; the message names the file and the problem."""


@dataclass
class MeshData:
    """A mesh as read back: vertices (m, 3) float32, faces (f, 3) int32, optional normals and attributes."""

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None = None
    attributes: dict = field(default_factory=dict)


def _check(vertices, faces, normals, attributes, *, int32_faces: bool = True):
    v = np.ascontiguousarray(vertices, dtype=np.float32)
    f = np.asarray(faces)
    if v.ndim != 2 or v.shape[1] != 3:
        raise ValueError(f"vertices must have shape (m, 3), got {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3 or (f.size and not np.issubdtype(f.dtype, np.integer)):
        raise ValueError(f"faces must be an integer array of shape (f, 3), got {f.dtype} {f.shape}")
    if f.size and (f.min() < 0 or f.max() >= v.shape[0]):
        raise ValueError(f"faces index vertices outside 0..{v.shape[0] - 1}")
    if v.shape[0] > np.iinfo(np.int32).max:
        raise ValueError("too many vertices for int32 indices")
    m = v.shape[0]
    n = None
    if normals is not None:
        n = np.ascontiguousarray(normals, dtype=np.float32)
        if n.shape != (m, 3):
            raise ValueError(f"normals must have shape ({m}, 3) like the vertices, got {n.shape}")
    attrs = {}
    for name, a in (attributes or {}).items():
        a = np.ascontiguousarray(a, dtype=np.float32)
        if a.shape not in ((m,), (m, 3)):
            raise ValueError(f"attribute {name!r} must have shape ({m},) or ({m}, 3), got {a.shape}")
        if not str(name).isidentifier():
            raise ValueError(f"attribute name {name!r} must be an identifier (letters, digits, '_')")
        attrs[str(name)] = a
    return v, (f.astype(np.int32, copy=False) if int32_faces else f), n, attrs


def _one_line(comment) -> str:
    return " ".join(str(comment).split())


def write_ply(path, vertices, faces, *, comment: str | None = None, normals=None, attributes=None) -> Path:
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
    normals : array_like, shape (m, 3), optional
        Unit vertex normals, stored as ``nx ny nz``.
    attributes : dict of str -> array_like (m,) or (m, 3), optional
        Per-vertex float values; a vector ``velocity`` is stored as ``velocity_x`` ... ``_z``.

    Returns
    -------
    Path of the written file.
    """
    v, f, n, attrs = _check(vertices, faces, normals, attributes, int32_faces=False)
    path = Path(path)
    m, nf = v.shape[0], f.shape[0]
    names = ["x", "y", "z"] + (["nx", "ny", "nz"] if n is not None else [])
    for name, a in attrs.items():
        names += [name] if a.ndim == 1 else [f"{name}_{c}" for c in "xyz"]
    header = ["ply", "format binary_little_endian 1.0"]
    if comment:
        header.append("comment " + _one_line(comment))
    header.append(f"element vertex {m}")
    header += [f"property float {name}" for name in names]
    header += [f"element face {nf}", "property list uchar int vertex_indices", "end_header"]
    # A vertex record is its float32 properties back to back: the rows of one (m, k) array.
    columns = [v] + ([n] if n is not None else []) + [a.reshape(m, -1) for a in attrs.values()]
    vblock = np.ascontiguousarray(v if len(columns) == 1 else np.concatenate(columns, axis=1), dtype="<f4")
    # A face record is 13 packed bytes: the count 3 (uchar), then three little-endian int32
    # (cast on assignment, checked to fit by _check).
    fblock = np.empty(nf, dtype=np.dtype([("count", "u1"), ("index", "<i4", (3,))]))
    fblock["count"] = 3
    fblock["index"] = f
    with atomic_file(path) as tmp, open(tmp, "wb") as fh:
        fh.write(("\n".join(header) + "\n").encode("ascii"))
        fh.write(vblock.data)  # the arrays' own memory, no copy into bytes
        fh.write(fblock.data)
    return path


def write_vtk(path, vertices, faces, *, normals=None, attributes=None, comment: str | None = None) -> Path:
    """Write a triangle mesh as legacy VTK (version 4.2, BINARY, POLYDATA).

    Parameters as :func:`write_ply`; ``comment`` is the file's title line (at most 255 characters).
    """
    v, f, n, attrs = _check(vertices, faces, normals, attributes)
    path = Path(path)
    m, nf = v.shape[0], f.shape[0]
    title = _one_line(comment)[:255] if comment else "mpfluids mesh"
    cells = np.empty((nf, 4), dtype=">i4")
    cells[:, 0] = 3
    cells[:, 1:] = f
    with atomic_file(path) as tmp, open(tmp, "wb") as fh:
        fh.write(f"# vtk DataFile Version 4.2\n{title}\nBINARY\nDATASET POLYDATA\nPOINTS {m} float\n".encode())
        fh.write(v.astype(">f4").tobytes())
        fh.write(f"\nPOLYGONS {nf} {4 * nf}\n".encode())
        fh.write(cells.tobytes())
        fh.write(b"\n")
        if n is not None or attrs:
            fh.write(f"POINT_DATA {m}\n".encode())
        if n is not None:
            fh.write(b"NORMALS Normals float\n")
            fh.write(n.astype(">f4").tobytes())
            fh.write(b"\n")
        for name, a in attrs.items():
            if a.ndim == 1:
                fh.write(f"SCALARS {name} float 1\nLOOKUP_TABLE default\n".encode())
            else:
                fh.write(f"VECTORS {name} float\n".encode())
            fh.write(a.astype(">f4").tobytes())
            fh.write(b"\n")
    return path


def _b64_array(a: np.ndarray) -> str:
    raw = np.ascontiguousarray(a).astype(a.dtype.newbyteorder("<")).tobytes()
    # uncompressed inline binary: one UInt64 byte count, then the data, encoded together
    return base64.b64encode(np.array([len(raw)], dtype="<u8").tobytes() + raw).decode("ascii")


def _xml_array(name: str, a: np.ndarray, vtk_type: str, ncomp: int) -> str:
    return (f'<DataArray type="{vtk_type}" Name="{name}" NumberOfComponents="{ncomp}" format="binary">'
            f"{_b64_array(a)}</DataArray>\n")


def write_vtp(path, vertices, faces, *, normals=None, attributes=None, comment: str | None = None) -> Path:
    """Write a triangle mesh as VTK XML PolyData (inline base64 binary, uncompressed).

    Parameters as :func:`write_ply`; ``comment`` goes into an XML comment.
    """
    v, f, n, attrs = _check(vertices, faces, normals, attributes)
    path = Path(path)
    m, nf = v.shape[0], f.shape[0]
    note = f"<!-- {_one_line(comment).replace('--', '- -')} -->\n" if comment else ""
    parts = ['<?xml version="1.0"?>\n', note,
             '<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">\n<PolyData>\n',
             f'<Piece NumberOfPoints="{m}" NumberOfVerts="0" NumberOfLines="0" NumberOfStrips="0" '
             f'NumberOfPolys="{nf}">\n']
    if n is not None or attrs:
        parts.append('<PointData' + (' Normals="Normals"' if n is not None else "") + ">\n")
        if n is not None:
            parts.append(_xml_array("Normals", n, "Float32", 3))
        for name, a in attrs.items():
            parts.append(_xml_array(name, a, "Float32", 1 if a.ndim == 1 else 3))
        parts.append("</PointData>\n")
    parts.append("<Points>\n" + _xml_array("Points", v, "Float32", 3) + "</Points>\n")
    parts.append("<Polys>\n" + _xml_array("connectivity", f.astype(np.int64).ravel(), "Int64", 1)
                 + _xml_array("offsets", 3 * np.arange(1, nf + 1, dtype=np.int64), "Int64", 1) + "</Polys>\n")
    parts.append("</Piece>\n</PolyData>\n</VTKFile>\n")
    with atomic_file(path) as tmp:
        Path(tmp).write_text("".join(parts), encoding="ascii")
    return path


def write_obj(path, vertices, faces, *, normals=None, attributes=None, comment: str | None = None) -> Path:
    """Write a triangle mesh as Wavefront OBJ (ASCII; ``vn`` normals if given; ``attributes`` ignored).

    Parameters as :func:`write_ply`.
    """
    v, f, n, _ = _check(vertices, faces, normals, attributes)
    path = Path(path)
    with atomic_file(path) as tmp, open(tmp, "w", encoding="ascii") as fh:
        if comment:
            fh.write(f"# {_one_line(comment)}\n")
        np.savetxt(fh, v, fmt="v %.9g %.9g %.9g")
        idx = f.astype(np.int64) + 1
        if n is not None:
            np.savetxt(fh, n, fmt="vn %.7g %.7g %.7g")
            np.savetxt(fh, np.repeat(idx, 2, axis=1), fmt="f %d//%d %d//%d %d//%d")
        else:
            np.savetxt(fh, idx, fmt="f %d %d %d")
    return path


_WRITERS = {"ply": write_ply, "vtk": write_vtk, "vtp": write_vtp, "obj": write_obj}


def write_mesh(path, vertices, faces, *, normals=None, attributes=None, comment: str | None = None) -> Path:
    """Write a triangle mesh in the format of ``path``'s suffix (one of :data:`MESH_FORMATS`).

    Parameters as :func:`write_ply`.

    Raises
    ------
    ValueError
        For an unknown suffix, naming the allowed ones.
    """
    fmt = Path(path).suffix.lower().lstrip(".")
    if fmt not in _WRITERS:
        raise ValueError(f"{path}: mesh format {fmt!r} unknown; use one of {', '.join(MESH_FORMATS)}")
    return _WRITERS[fmt](path, vertices, faces, normals=normals, attributes=attributes, comment=comment)


def _read_ply_full(path: Path) -> MeshData:
    data = path.read_bytes()
    fmt, elements, body = ply_header(path, data, MeshFileError)
    if fmt != "binary_little_endian":
        raise MeshFileError(f"{path}: format {fmt!r} is not supported, only binary_little_endian")
    names = [e[0] for e in elements]
    if names != ["vertex", "face"]:
        raise MeshFileError(f"{path}: expected elements ['vertex', 'face'], got {names}")
    (_, m, vprops), (_, nf, fprops) = elements
    pnames = [p[-1] for p in vprops]
    if pnames[:3] != ["x", "y", "z"] or any(len(p) != 2 or p[0] not in _FLOAT for p in vprops):
        raise MeshFileError(f"{path}: vertex properties must be float x, y, z, then float extras, got {vprops}")
    if (len(fprops) != 1 or fprops[0][0] != "list" or fprops[0][1] not in _UCHAR or fprops[0][2] not in _INT
            or fprops[0][3] not in ("vertex_indices", "vertex_index")):
        raise MeshFileError(f"{path}: face property must be 'list uchar int vertex_indices', got {fprops}")
    vdt = np.dtype([(name, "<f4") for name in pnames])
    need = body + vdt.itemsize * m + _FACE.itemsize * nf
    if len(data) < need:
        raise MeshFileError(f"{path}: truncated, {len(data)} bytes, expected {need}")
    vrec = np.frombuffer(data, dtype=vdt, count=m, offset=body)
    rec = np.frombuffer(data, dtype=_FACE, count=nf, offset=body + vdt.itemsize * m)
    if nf and np.any(rec["n"] != 3):
        raise MeshFileError(f"{path}: only triangles are supported")
    cols = {name: vrec[name].astype(np.float32) for name in pnames}
    vertices = np.stack([cols.pop("x"), cols.pop("y"), cols.pop("z")], axis=1)
    normals = np.stack([cols.pop(c) for c in ("nx", "ny", "nz")], axis=1) if "nx" in cols else None
    attrs = {}
    for name in list(cols):
        if name not in cols:
            continue
        if name.endswith("_x") and name[:-1] + "y" in cols and name[:-1] + "z" in cols:
            stem = name[:-2]
            attrs[stem] = np.stack([cols.pop(f"{stem}_{c}") for c in "xyz"], axis=1)
        else:
            attrs[name] = cols.pop(name)
    return MeshData(vertices, rec["v"].astype(np.int32), normals, attrs)


def read_ply(path):
    """Read a binary little-endian triangle PLY written by :func:`write_ply` (or alike).

    Extra float vertex properties (normals, attributes) are allowed and skipped; see
    :func:`read_mesh` to get them.

    Returns
    -------
    vertices : ndarray, shape (m, 3), float32 [m]
    faces : ndarray, shape (f, 3), int32

    Raises
    ------
    MeshFileError
        For another format or non-triangle faces.
    """
    mesh = _read_ply_full(Path(path))
    return mesh.vertices, mesh.faces


def _read_obj(path: Path) -> MeshData:
    v, vn, faces, nidx = [], [], [], []
    for ln in path.read_text(encoding="ascii", errors="replace").splitlines():
        tok = ln.split()
        if not tok:
            continue
        if tok[0] == "v":
            v.append([float(t) for t in tok[1:4]])
        elif tok[0] == "vn":
            vn.append([float(t) for t in tok[1:4]])
        elif tok[0] == "f":
            if len(tok) != 4:
                raise MeshFileError(f"{path}: only triangles are supported, got a face of {len(tok) - 1} vertices")
            ref = [t.split("/") for t in tok[1:]]
            faces.append([int(r[0]) - 1 for r in ref])
            if all(len(r) == 3 and r[2] for r in ref):
                nidx.append([int(r[2]) - 1 for r in ref])
    vertices = np.array(v, dtype=np.float32).reshape(-1, 3)
    f = np.array(faces, dtype=np.int32).reshape(-1, 3)
    normals = None
    if vn and len(nidx) == len(faces):
        normals = np.zeros_like(vertices)
        normals[f.ravel()] = np.array(vn, dtype=np.float32)[np.array(nidx).ravel()]
    return MeshData(vertices, f, normals, {})


def _read_vtk_any(path: Path) -> MeshData:
    import pyvista as pv  # VTK's own readers for its formats; heavy, so only when needed

    try:
        m = pv.read(path)
    except Exception as exc:  # VTK raises assorted types for unreadable files
        raise MeshFileError(f"{path}: VTK cannot read it ({exc})") from None
    faces = np.asarray(m.faces).reshape(-1, 4) if m.n_cells else np.zeros((0, 4), dtype=np.int64)
    if faces.size and np.any(faces[:, 0] != 3):
        raise MeshFileError(f"{path}: only triangles are supported")
    pd = m.point_data
    normals = np.asarray(pd["Normals"], dtype=np.float32) if "Normals" in pd else None
    attrs = {k: np.asarray(pd[k], dtype=np.float32) for k in pd.keys() if k != "Normals"}
    return MeshData(np.asarray(m.points, dtype=np.float32).reshape(-1, 3), faces[:, 1:].astype(np.int32), normals,
                    attrs)


def read_mesh(path) -> MeshData:
    """Read a triangle mesh written by :func:`write_mesh` (normals and attributes included).

    PLY and OBJ by this module's readers, VTK and VTP by VTK's (through PyVista).

    Raises
    ------
    MeshFileError
        For another suffix or layout.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".ply":
        return _read_ply_full(path)
    if suffix == ".obj":
        return _read_obj(path)
    if suffix in (".vtk", ".vtp"):
        return _read_vtk_any(path)
    raise MeshFileError(f"{path}: read_mesh reads {', '.join(MESH_FORMATS)}, got {suffix!r}")
