"""Particle files of other tools: VTK legacy, VTU, PLY points and BGEO, and sequences of them.

Readers (no dependency beyond numpy and the standard library):

- VTK legacy (``.vtk``): ASCII or BINARY (big-endian), any dataset whose points come in a
  ``POINTS`` section (POLYDATA, UNSTRUCTURED_GRID, ...), point data as SCALARS, VECTORS,
  NORMALS, TENSORS, FIELD arrays, as SPlisHSPlasH's VTK exporter writes them (id as SCALARS,
  the other attributes in a FIELD) and VTK and ParaView write them.
- VTU / VTP (``.vtu``, ``.vtp``): VTK XML, every data mode VTK writes: ascii, inline binary
  (base64), appended raw or base64; header UInt32 or UInt64; uncompressed, zlib or lzma.
- PLY (``.ply``): the ``vertex`` element of an ascii, binary little- or big-endian file,
  x y z and any extra scalar properties (``nx ny nz``, ``vx vy vz``, ``velocity_x ...``).
- BGEO (``.bgeo``, ``.bgeo.gz``): Houdini's classic binary geometry, version 5, as partio
  (and so SPlisHSPlasH's partio exporter) writes it, gzipped or not: point attributes of
  type float, int, vector and indexed string.

Every reader returns a :class:`ParticleData` (positions and named per-particle arrays).
:func:`expand_pattern` turns ``dir/ParticleData_heavy_{}.vtk`` into the numbered files it
matches; :func:`build_frame` joins one file per phase into one multiphase
:class:`~mpfluids.io.frame.ParticleFrame`.

Axes: ``up="y"`` (SPlisHSPlasH, Blender's import default for y-up files) turns the input
into the z-up frame of the rest of the project by the rotation of +90 degrees about x,
``(x, y, z) -> (x, -z, y)`` (right-handed, determinant +1); :func:`from_z_up` is its
inverse ``(x, y, z) -> (x, z, -y)``, applied to meshes on output so that they overlay the
input files in the user's tool.
"""

from __future__ import annotations

import base64
import gzip
import lzma
import re
import xml.etree.ElementTree as ET
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .frame import ParticleFileError, ParticleFrame
from .ply import PLY_TYPES, ply_header

__all__ = ["ParticleData", "read_particles", "read_vtk_legacy", "read_vtk_xml", "read_ply_points", "read_bgeo",
           "expand_pattern", "parse_frames", "select_frames", "PhaseSource", "parse_phase_source",
           "common_frames", "build_frame", "to_z_up", "from_z_up", "support_radius_from",
           "PARTICLE_SUFFIXES"]

PARTICLE_SUFFIXES = (".vtk", ".vtu", ".vtp", ".ply", ".bgeo", ".bgeo.gz")


@dataclass
class ParticleData:
    """The particles of one file.

    Attributes
    ----------
    positions : ndarray, shape (n, 3), float64 [file units, usually m]
    attributes : dict of str -> ndarray, shape (n,) or (n, k)
        Per-particle arrays under the file's names (``velocity``, ``density``, ``id``, ...).
    path : Path
    """

    positions: np.ndarray
    attributes: dict = field(default_factory=dict)
    path: Path | None = None

    @property
    def n(self) -> int:
        return int(self.positions.shape[0])


def _finish(path, positions, attributes) -> ParticleData:
    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    n = pos.shape[0]
    for name, arr in attributes.items():
        if arr.shape[0] != n:
            raise ParticleFileError(f"{path}: attribute '{name}' has {arr.shape[0]} values for {n} points")
    if not np.all(np.isfinite(pos)):
        i = int(np.argmax(~np.isfinite(pos).all(axis=1)))
        raise ParticleFileError(f"{path}: non-finite particle position (first at index {i}: {pos[i].tolist()})")
    return ParticleData(pos, dict(attributes), Path(path))


# --------------------------------------------------------------------------- VTK legacy

_VTK_TYPES = {
    "bit": "u1", "unsigned_char": "u1", "char": "i1", "unsigned_short": "u2", "short": "i2",
    "unsigned_int": "u4", "int": "i4", "unsigned_long": "u8", "long": "i8", "float": "f4", "double": "f8",
    "vtktypeint64": "i8", "vtktypeuint64": "u8", "vtkidtype": "i8",
}


class _Cursor:
    """Sequential reader of a legacy VTK file: header lines and ASCII or big-endian binary arrays."""

    _TOKEN = re.compile(rb"\S+")

    def __init__(self, path, data: bytes, binary: bool, pos: int):
        self.path, self.data, self.binary, self.pos = path, data, binary, pos

    def line(self) -> list | None:
        """The next non-empty line's tokens (str), or None at the end."""
        while self.pos < len(self.data):
            end = self.data.find(b"\n", self.pos)
            end = len(self.data) if end < 0 else end
            text = self.data[self.pos:end].decode("ascii", "replace").strip()
            self.pos = end + 1
            if text.upper().startswith("METADATA"):
                self.skip_metadata()  # VTK 5 files: array information up to a blank line, anywhere
            elif text:
                return text.split()
        return None

    def skip_metadata(self):
        while self.pos < len(self.data):
            end = self.data.find(b"\n", self.pos)
            end = len(self.data) if end < 0 else end
            blank = not self.data[self.pos:end].strip()
            self.pos = end + 1
            if blank:
                return

    def array(self, count: int, vtk_type: str, what: str) -> np.ndarray:
        dt = _VTK_TYPES.get(vtk_type.lower())
        if dt is None:
            raise ParticleFileError(f"{self.path}: {what}: data type '{vtk_type}' is not one of {sorted(_VTK_TYPES)}")
        if self.binary:
            dtype = np.dtype(">" + dt)
            nbytes = count * dtype.itemsize
            if vtk_type.lower() == "bit":
                raise ParticleFileError(f"{self.path}: {what}: binary 'bit' arrays are not supported")
            if self.pos + nbytes > len(self.data):
                raise ParticleFileError(f"{self.path}: {what}: truncated, needs {nbytes} bytes at offset {self.pos}")
            out = np.frombuffer(self.data, dtype=dtype, count=count, offset=self.pos).astype(np.dtype(dt))
            self.pos += nbytes
            return out
        toks = []
        for m in self._TOKEN.finditer(self.data, self.pos):
            toks.append(m.group())
            if len(toks) == count:
                self.pos = m.end()
                break
        if len(toks) < count:
            raise ParticleFileError(f"{self.path}: {what}: expected {count} values, found {len(toks)}")
        try:
            return np.array(toks, dtype=np.float64 if dt[0] == "f" else np.int64).astype(np.dtype(dt))
        except ValueError as exc:
            raise ParticleFileError(f"{self.path}: {what}: not a number ({exc})") from None


def _int(path, tok, what) -> int:
    try:
        v = int(tok)
    except ValueError:
        raise ParticleFileError(f"{path}: {what}: expected an integer, got {tok!r}") from None
    if v < 0:
        raise ParticleFileError(f"{path}: {what}: expected a non-negative count, got {v}")
    return v


def _read_vtk_data(cur: _Cursor, n: int, section: str, out: dict | None):
    """Read the arrays of a POINT_DATA or CELL_DATA section until the next section keyword."""
    while True:
        start = cur.pos
        tok = cur.line()
        if tok is None:
            return None
        key = tok[0].upper()
        if key == "SCALARS":
            name, typ = tok[1], tok[2]
            ncomp = _int(cur.path, tok[3], f"SCALARS {name}") if len(tok) > 3 else 1
            lut = cur.line()
            if lut is None or lut[0].upper() != "LOOKUP_TABLE":
                raise ParticleFileError(f"{cur.path}: SCALARS {name}: the LOOKUP_TABLE line is missing")
            arr = cur.array(n * ncomp, typ, f"{section} SCALARS {name}")
            if out is not None:
                out[name] = arr.reshape(n, ncomp) if ncomp > 1 else arr
        elif key in ("VECTORS", "NORMALS"):
            name, typ = tok[1], tok[2]
            arr = cur.array(3 * n, typ, f"{section} {key} {name}")
            if out is not None:
                out[name] = arr.reshape(n, 3)
        elif key == "TENSORS" or key == "TENSORS6":
            k = 9 if key == "TENSORS" else 6
            arr = cur.array(k * n, tok[2], f"{section} {key} {tok[1]}")
            if out is not None:
                out[tok[1]] = arr.reshape(n, k)
        elif key == "TEXTURE_COORDINATES":
            dim = _int(cur.path, tok[2], f"TEXTURE_COORDINATES {tok[1]}")
            arr = cur.array(dim * n, tok[3], f"{section} TEXTURE_COORDINATES {tok[1]}")
            if out is not None:
                out[tok[1]] = arr.reshape(n, dim)
        elif key == "COLOR_SCALARS":
            ncomp = _int(cur.path, tok[2], f"COLOR_SCALARS {tok[1]}")
            arr = cur.array(n * ncomp, "unsigned_char" if cur.binary else "float", f"{section} COLOR_SCALARS")
            if out is not None:
                out[tok[1]] = arr.reshape(n, ncomp)
        elif key == "LOOKUP_TABLE":
            size = _int(cur.path, tok[2], f"LOOKUP_TABLE {tok[1]}")
            cur.array(4 * size, "unsigned_char" if cur.binary else "float", f"{section} LOOKUP_TABLE")
        elif key == "FIELD":
            narr = _int(cur.path, tok[2], f"FIELD {tok[1]}")
            for _ in range(narr):
                t = cur.line()
                if t is None or len(t) < 4:
                    raise ParticleFileError(f"{cur.path}: FIELD {tok[1]}: array header expected, got {t}")
                name = t[0]
                ncomp = _int(cur.path, t[1], f"FIELD array {name}")
                ntup = _int(cur.path, t[2], f"FIELD array {name}")
                arr = cur.array(ncomp * ntup, t[3], f"{section} FIELD array {name}")
                if out is not None and ntup == n:
                    out[name] = arr.reshape(n, ncomp) if ncomp > 1 else arr
        else:
            cur.pos = start
            return key


def read_vtk_legacy(path) -> ParticleData:
    """Read the points and point data of a legacy VTK file (ASCII or BINARY).

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    ParticleData
        ``positions`` from the POINTS section, ``attributes`` from POINT_DATA (SCALARS,
        VECTORS, NORMALS, TENSORS, TEXTURE_COORDINATES, COLOR_SCALARS, FIELD arrays with one
        tuple per point). Cells are skipped.

    Raises
    ------
    ParticleFileError
        Naming the file and the section that cannot be read.
    """
    path = Path(path)
    data = path.read_bytes()
    if not data.startswith(b"# vtk DataFile"):
        raise ParticleFileError(f"{path}: not a legacy VTK file (first line must start with '# vtk DataFile')")
    lines = data.split(b"\n", 3)
    if len(lines) < 4:
        raise ParticleFileError(f"{path}: truncated header")
    mode = lines[2].strip().upper()
    if mode not in (b"ASCII", b"BINARY"):
        raise ParticleFileError(f"{path}: third line must be ASCII or BINARY, got {lines[2][:40]!r}")
    cur = _Cursor(path, data, mode == b"BINARY", len(lines[0]) + len(lines[1]) + len(lines[2]) + 3)
    positions, attrs, n = None, {}, None
    tok = cur.line()
    while tok is not None:
        key = tok[0].upper()
        if key == "DATASET":
            if tok[1].upper() in ("STRUCTURED_POINTS", "RECTILINEAR_GRID"):
                raise ParticleFileError(f"{path}: DATASET {tok[1]} has no POINTS section; particles need "
                                        "POLYDATA or UNSTRUCTURED_GRID")
        elif key == "POINTS":
            n = _int(path, tok[1], "POINTS")
            positions = cur.array(3 * n, tok[2], "POINTS").reshape(n, 3)
        elif key in ("VERTICES", "LINES", "POLYGONS", "TRIANGLE_STRIPS", "CELLS"):
            if len(tok) >= 3 and tok[1].upper() != "OFFSETS":
                size = _int(path, tok[2], key)
                nxt = cur.pos
                peek = cur.line()
                if peek is not None and peek[0].upper() == "OFFSETS":  # VTK 5.1: offsets and connectivity
                    cur.array(_int(path, tok[1], key), peek[1], f"{key} OFFSETS")
                    conn = cur.line()
                    cur.array(size, conn[1], f"{key} CONNECTIVITY")
                else:
                    cur.pos = nxt
                    cur.array(size, "int", key)
        elif key == "CELL_TYPES":
            cur.array(_int(path, tok[1], "CELL_TYPES"), "int", "CELL_TYPES")
        elif key == "POINT_DATA":
            _read_vtk_data(cur, _int(path, tok[1], "POINT_DATA"), "POINT_DATA", attrs)
        elif key == "CELL_DATA":
            _read_vtk_data(cur, _int(path, tok[1], "CELL_DATA"), "CELL_DATA", None)
        elif key == "FIELD":  # dataset field data (not per point)
            narr = _int(path, tok[2], "FIELD")
            for _ in range(narr):
                t = cur.line()
                cur.array(_int(path, t[1], "FIELD") * _int(path, t[2], "FIELD"), t[3], f"FIELD {t[0]}")
        tok = cur.line()
    if positions is None:
        raise ParticleFileError(f"{path}: no POINTS section")
    return _finish(path, positions, attrs)


# --------------------------------------------------------------------------- VTK XML

_XML_TYPES = {"Int8": "i1", "UInt8": "u1", "Int16": "i2", "UInt16": "u2", "Int32": "i4", "UInt32": "u4",
              "Int64": "i8", "UInt64": "u8", "Float32": "f4", "Float64": "f8"}


def _decompress(path, compressor: str, raw: bytes) -> bytes:
    if compressor == "vtkZLibDataCompressor":
        return zlib.decompress(raw)
    if compressor == "vtkLZMADataCompressor":
        return lzma.decompress(raw)
    raise ParticleFileError(f"{path}: compressor '{compressor}' is not supported (zlib and lzma are)")


class _XmlArrays:
    def __init__(self, path, root, appended: bytes | None):
        self.path = path
        self.order = "<" if root.get("byte_order", "LittleEndian") == "LittleEndian" else ">"
        self.header = np.dtype(self.order + ("u8" if root.get("header_type", "UInt32") == "UInt64" else "u4"))
        self.compressor = root.get("compressor")
        self.appended = appended
        self.appended_base64 = False

    def _inflate(self, sizes, raw: bytes) -> bytes:
        """Concatenate the decompressed blocks of ``raw`` (compressed sizes ``sizes``)."""
        bounds = np.concatenate([[0], np.cumsum(sizes, dtype=np.int64)])
        return b"".join(_decompress(self.path, self.compressor, raw[a:b]) for a, b in zip(bounds[:-1], bounds[1:]))

    def _blocks(self, read_header, read_rest):
        """Header then payload, uncompressed or in compressed blocks; read_* take a byte count."""
        hs = self.header.itemsize
        if not self.compressor:
            (nbytes,) = np.frombuffer(read_header(hs), dtype=self.header)
            return read_rest(int(nbytes))
        nb, _, _ = np.frombuffer(read_header(3 * hs), dtype=self.header)
        sizes = np.frombuffer(read_header(int(nb) * hs), dtype=self.header)
        return self._inflate(sizes, read_rest(int(sizes.sum())))

    def _inline_binary(self, text: str) -> bytes:
        text = "".join(text.split())
        hs = self.header.itemsize
        if not self.compressor:
            buf = base64.b64decode(text)
            (nbytes,) = np.frombuffer(buf[:hs], dtype=self.header)
            return buf[hs:hs + int(nbytes)]
        # compressed: the header is base64-encoded on its own, then the blocks
        first = base64.b64decode(text[:4 * ((3 * hs + 2) // 3)])
        nb = int(np.frombuffer(first[:hs], dtype=self.header)[0])
        hlen = 4 * (((3 + nb) * hs + 2) // 3)
        head = base64.b64decode(text[:hlen])
        sizes = np.frombuffer(head[3 * hs:(3 + nb) * hs], dtype=self.header)
        return self._inflate(sizes, base64.b64decode(text[hlen:]))

    def _appended(self, offset: int) -> bytes:
        if self.appended is None:
            raise ParticleFileError(f"{self.path}: a DataArray has format 'appended' but there is no AppendedData")
        if not self.appended_base64:
            pos = [offset]

            def take(k):
                chunk = self.appended[pos[0]:pos[0] + k]
                if len(chunk) < k:
                    raise ParticleFileError(f"{self.path}: AppendedData truncated at offset {pos[0]}")
                pos[0] += k
                return chunk
            return self._blocks(take, take)
        return self._inline_binary(self.appended[offset:].split(b"_", 1)[0].decode("ascii"))

    def read(self, el, what: str) -> np.ndarray:
        typ = el.get("type")
        if typ not in _XML_TYPES:
            raise ParticleFileError(f"{self.path}: {what}: type {typ!r} is not one of {sorted(_XML_TYPES)}")
        fmt = el.get("format", "ascii")
        ncomp = int(el.get("NumberOfComponents", "1"))
        dt = np.dtype(self.order + _XML_TYPES[typ])
        if fmt == "ascii":
            arr = np.array((el.text or "").split(), dtype=np.float64 if dt.kind == "f" else np.int64)
        elif fmt == "binary":
            arr = np.frombuffer(self._inline_binary(el.text or ""), dtype=dt)
        elif fmt == "appended":
            arr = np.frombuffer(self._appended(int(el.get("offset", "0"))), dtype=dt)
        else:
            raise ParticleFileError(f"{self.path}: {what}: format {fmt!r} is not ascii, binary or appended")
        arr = arr.astype(dt.newbyteorder("="))
        return arr.reshape(-1, ncomp) if ncomp > 1 else arr


def read_vtk_xml(path) -> ParticleData:
    """Read the points and point data of a VTK XML UnstructuredGrid (.vtu) or PolyData (.vtp) file.

    Every data mode VTK's XML writers produce: ascii, inline binary (base64) and appended
    (raw or base64), header UInt32 or UInt64, uncompressed or compressed by zlib or lzma;
    the first piece only.

    Returns
    -------
    ParticleData
        ``positions`` from ``Points``, ``attributes`` from ``PointData``.

    Raises
    ------
    ParticleFileError
    """
    path = Path(path)
    data = path.read_bytes()
    appended = None
    i = data.find(b"<AppendedData")
    encoding_b64 = False
    if i >= 0:
        tag_end = data.index(b">", i)
        encoding_b64 = b'encoding="base64"' in data[i:tag_end]
        start = data.index(b"_", tag_end) + 1
        end = data.rfind(b"</AppendedData>")
        appended = data[start:end if end > start else len(data)]
        if encoding_b64:
            appended = appended.strip()
        data = data[:i] + b"<AppendedData/>" + (data[end + len(b"</AppendedData>"):] if end > 0 else b"</VTKFile>")
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise ParticleFileError(f"{path}: not a VTK XML file ({exc})") from None
    if root.tag != "VTKFile" or root.get("type") not in ("UnstructuredGrid", "PolyData"):
        raise ParticleFileError(f"{path}: expected a VTKFile of type UnstructuredGrid or PolyData, "
                                f"got <{root.tag} type={root.get('type')!r}>")
    arrays = _XmlArrays(path, root, appended)
    arrays.appended_base64 = encoding_b64
    piece = root.find(f"./{root.get('type')}/Piece")
    if piece is None:
        raise ParticleFileError(f"{path}: no Piece element")
    n = int(piece.get("NumberOfPoints", "0"))
    pts = piece.find("./Points/DataArray")
    if pts is None:
        raise ParticleFileError(f"{path}: no Points/DataArray")
    positions = arrays.read(pts, "Points")
    if positions.size != 3 * n:
        raise ParticleFileError(f"{path}: Points has {positions.size} values for NumberOfPoints={n}")
    attrs = {}
    for el in piece.findall("./PointData/DataArray"):
        name = el.get("Name", f"array_{len(attrs)}")
        arr = arrays.read(el, f"PointData/{name}")
        if arr.shape[0] == n:
            attrs[name] = arr
    return _finish(path, positions.reshape(n, 3), attrs)


# --------------------------------------------------------------------------- PLY


def _group_components(names: list) -> list:
    """[(attribute name, [property names])]: p_x p_y p_z / px py pz become one (n, 3) attribute."""
    alias = {"n": "normal", "v": "velocity"}
    out, used = [], set()
    for name in names:
        if name in used:
            continue
        group = (name, [name])
        for sep in ("_", ""):
            stem = name[: -1 - len(sep)] if name.endswith(sep + "x") else ""
            trio = [f"{stem}{sep}{c}" for c in "xyz"]
            if stem and all(t in names for t in trio):
                group = (alias.get(stem, stem), trio)
                break
        out.append(group)
        used.update(group[1])
    return out


def read_ply_points(path) -> ParticleData:
    """Read the ``vertex`` element of a PLY file (ascii, binary_little_endian or binary_big_endian).

    Returns
    -------
    ParticleData
        ``positions`` from x, y, z; every other scalar vertex property as an attribute,
        with ``px py pz`` or ``p_x p_y p_z`` joined into one (n, 3) attribute ``p``
        (``nx ny nz`` -> ``normal``, ``vx vy vz`` -> ``velocity``).

    Raises
    ------
    ParticleFileError
        For list properties in the vertex element, or an element with list properties
        before it in a binary file.
    """
    path = Path(path)
    data = path.read_bytes()
    fmt, elements, body = ply_header(path, data, ParticleFileError)
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise ParticleFileError(f"{path}: format {fmt!r} is not ascii, binary_little_endian or binary_big_endian")
    names = [e[0] for e in elements]
    if "vertex" not in names:
        raise ParticleFileError(f"{path}: no 'vertex' element (elements: {names})")
    k = names.index("vertex")
    _, n, props = elements[k]
    if any(p[0] == "list" for p in props):
        raise ParticleFileError(f"{path}: list properties in the vertex element are not supported")
    for p in props:
        if p[0] not in PLY_TYPES:
            raise ParticleFileError(f"{path}: vertex property {p[-1]!r} has type {p[0]!r}, not one of "
                                    f"{sorted(PLY_TYPES)}")
    pnames = [p[1] for p in props]
    if not all(c in pnames for c in "xyz"):
        raise ParticleFileError(f"{path}: vertex element needs properties x, y, z, has {pnames}")
    if fmt == "ascii":
        lines = data[body:].split(b"\n")
        skip = 0
        for name, count, _ in elements[:k]:
            skip += count
        rows = [ln for ln in lines[skip:skip + n + 8] if ln.strip()][:n]
        if len(rows) < n:
            raise ParticleFileError(f"{path}: {n} vertices announced, {len(rows)} found")
        table = np.array(b" ".join(rows).split(), dtype=np.float64)
        if table.size != n * len(props):
            raise ParticleFileError(f"{path}: vertex rows must have {len(props)} values each")
        table = table.reshape(n, len(props))
        cols = {p[1]: table[:, i].astype(PLY_TYPES[p[0]]) for i, p in enumerate(props)}
    else:
        order = "<" if fmt == "binary_little_endian" else ">"
        offset = body
        for name, count, eprops in elements[:k]:
            if any(p[0] == "list" for p in eprops):
                raise ParticleFileError(f"{path}: element '{name}' with list properties precedes 'vertex'")
            offset += count * sum(np.dtype(PLY_TYPES[p[0]]).itemsize for p in eprops)
        dt = np.dtype([(p[1], order + PLY_TYPES[p[0]]) for p in props])
        if offset + n * dt.itemsize > len(data):
            raise ParticleFileError(f"{path}: truncated vertex data")
        rec = np.frombuffer(data, dtype=dt, count=n, offset=offset)
        cols = {p[1]: rec[p[1]].astype(PLY_TYPES[p[0]]) for p in props}
    positions = np.stack([cols["x"], cols["y"], cols["z"]], axis=1)
    attrs = {}
    for name, members in _group_components([p for p in pnames if p not in ("x", "y", "z")]):
        attrs[name] = np.stack([cols[m] for m in members], axis=1) if len(members) > 1 else cols[members[0]]
    return _finish(path, positions, attrs)


# --------------------------------------------------------------------------- BGEO

def read_bgeo(path) -> ParticleData:
    """Read the points of a Houdini classic BGEO (version 5) file, gzipped or not.

    The layout partio writes: magic ``Bgeo``, ``V``, then big-endian int32 version, point,
    primitive, point-group, primitive-group, point-, vertex-, primitive- and detail-attribute
    counts; each point attribute as (uint16 name length, name, uint16 size, int32 type,
    default values; an indexed string (type 4) lists its strings instead of defaults);
    then per point x y z w (float32) and the attributes' 32-bit values.

    Returns
    -------
    ParticleData
        ``positions`` (the homogeneous w dropped), attributes of type float (0), int (1),
        vector (5) and indexed string (4, as int indices).

    Raises
    ------
    ParticleFileError
        For the new (JSON) BGEO, another version, string attributes or a truncated file.
    """
    path = Path(path)
    data = path.read_bytes()
    if data[:2] == b"\x1f\x8b":
        try:
            data = gzip.decompress(data)
        except (OSError, EOFError) as exc:
            raise ParticleFileError(f"{path}: corrupt gzip stream ({exc})") from None
    if data[:4] != b"Bgeo":
        hint = " (the new JSON BGEO; write .bhclassic from Houdini)" if data[:4] == b"\x7fNSJ" else ""
        raise ParticleFileError(f"{path}: not a classic BGEO file (magic {data[:4]!r}){hint}")
    if len(data) < 41:
        raise ParticleFileError(f"{path}: truncated header")
    head = np.frombuffer(data, dtype=">i4", count=9, offset=5)
    version, n, _n_prims, _, _, n_attr = (int(v) for v in head[:6])
    if version != 5:
        raise ParticleFileError(f"{path}: BGEO version {version}, only version 5 is supported")
    pos = 41
    layout = []  # (name, size, type)
    try:
        for _ in range(n_attr):
            (ln,) = np.frombuffer(data, dtype=">u2", count=1, offset=pos)
            name = data[pos + 2:pos + 2 + int(ln)].decode("utf-8", "replace")
            pos += 2 + int(ln)
            size = int(np.frombuffer(data, dtype=">u2", count=1, offset=pos)[0])
            typ = int(np.frombuffer(data, dtype=">i4", count=1, offset=pos + 2)[0])
            pos += 6
            if typ in (0, 1, 5):
                pos += 4 * size
            elif typ == 4:
                (n_str,) = np.frombuffer(data, dtype=">i4", count=1, offset=pos)
                pos += 4
                for _ in range(int(n_str)):
                    (sl,) = np.frombuffer(data, dtype=">u2", count=1, offset=pos)
                    pos += 2 + int(sl)
            else:
                raise ParticleFileError(f"{path}: point attribute '{name}' has type {typ}; supported are "
                                        "float (0), int (1), indexed string (4), vector (5)")
            layout.append((name, size, typ))
    except ValueError:
        raise ParticleFileError(f"{path}: truncated attribute table") from None
    width = 4 + sum(s for _, s, _ in layout)
    if pos + 4 * width * n > len(data):
        raise ParticleFileError(f"{path}: truncated point data: {n} points of {4 * width} bytes at offset {pos}")
    words = np.frombuffer(data, dtype=">u4", count=width * n, offset=pos).reshape(n, width)
    positions = words[:, :3].copy().view(">f4").astype(np.float64)
    attrs, col = {}, 4
    for name, size, typ in layout:
        block = words[:, col:col + size].copy()
        col += size
        arr = block.view(">i4").astype(np.int32) if typ in (1, 4) else block.view(">f4").astype(np.float32)
        attrs[name] = arr if size > 1 else arr[:, 0]
    return _finish(path, positions, attrs)


# --------------------------------------------------------------------------- dispatch, sequences

def read_particles(path) -> ParticleData:
    """Read a particle file, choosing the reader by suffix (:data:`PARTICLE_SUFFIXES`)."""
    path = Path(path)
    name = path.name.lower()
    if not path.exists():
        raise ParticleFileError(f"{path}: no such file")
    if name.endswith(".vtk"):
        return read_vtk_legacy(path)
    if name.endswith((".vtu", ".vtp")):
        return read_vtk_xml(path)
    if name.endswith(".ply"):
        return read_ply_points(path)
    if name.endswith((".bgeo", ".bgeo.gz", ".bhclassic")):
        return read_bgeo(path)
    raise ParticleFileError(f"{path}: unknown particle file suffix; supported: {', '.join(PARTICLE_SUFFIXES)}")


def expand_pattern(pattern) -> list:
    """Files matching a ``{}`` sequence pattern, sorted by their number.

    Parameters
    ----------
    pattern : str or Path
        A file name with one ``{}`` in its last component standing for a non-negative
        integer (zero-padded or not), e.g. ``export/vtk/ParticleData_heavy_{}.vtk``; a
        pattern without ``{}`` names one file, numbered 0.

    Returns
    -------
    list of (int, Path)
        (frame number, file) in increasing frame number.

    Raises
    ------
    ParticleFileError
        If no file matches, or two files have the same number (``_1`` and ``_01``).
    """
    pattern = str(pattern)
    if "{}" not in pattern:
        p = Path(pattern)
        if not p.exists():
            raise ParticleFileError(f"{p}: no such file")
        return [(0, p)]
    p = Path(pattern)
    if "{}" in str(p.parent):
        raise ParticleFileError(f"{pattern}: '{{}}' must be in the file name, not in a directory")
    if p.name.count("{}") != 1:
        raise ParticleFileError(f"{pattern}: the file name must hold exactly one '{{}}'")
    head, tail = p.name.split("{}")
    rx = re.compile(re.escape(head) + r"(\d+)" + re.escape(tail) + r"\Z")
    found = {}
    parent = p.parent
    if parent.is_dir():
        for q in parent.iterdir():
            m = rx.match(q.name)
            if m:
                k = int(m.group(1))
                if k in found:
                    raise ParticleFileError(f"{pattern}: frame {k} matches both {found[k].name} and {q.name}")
                found[k] = q
    if not found:
        raise ParticleFileError(f"{pattern}: no file matches (looked in {parent})")
    return sorted(found.items())


def parse_frames(text: str) -> tuple:
    """Parse a ``--frames`` selection ``A:B[:S]`` (or ``A``) into (start, stop, step).

    ``A`` and ``B`` are frame numbers (as in the file names), both included; either may be
    empty (open end); ``S`` >= 1 keeps every S-th frame counted from the first kept one.

    Raises
    ------
    ValueError
        For anything else, naming the text and the expected form.
    """
    parts = str(text).strip().split(":")
    form = f"--frames must be A:B[:S] or A (frame numbers, B included, S >= 1), got {text!r}"
    if not 1 <= len(parts) <= 3:
        raise ValueError(form)
    try:
        vals = [int(p) if p.strip() else None for p in parts]
    except ValueError:
        raise ValueError(form) from None
    if len(vals) == 1:
        if vals[0] is None:
            raise ValueError(form)
        return vals[0], vals[0], 1
    start, stop = vals[0], vals[1]
    step = vals[2] if len(vals) == 3 and vals[2] is not None else 1
    if step < 1 or (start is not None and stop is not None and stop < start):
        raise ValueError(form)
    return start, stop, step


def select_frames(numbers, selection=None) -> list:
    """The frame numbers (sorted) that a :func:`parse_frames` selection keeps; None keeps all.

    The step counts within the available frames: ``::2`` keeps every other file present.
    """
    nums = sorted(int(k) for k in numbers)
    if selection is None:
        return nums
    if isinstance(selection, str):
        selection = parse_frames(selection)
    start, stop, step = selection
    kept = [k for k in nums if (start is None or k >= start) and (stop is None or k <= stop)]
    return kept[::step]


@dataclass
class PhaseSource:
    """One phase of a multiphase frame sequence: its name and the files of its particles.

    Attributes
    ----------
    name : str
    pattern : str
        A file, or a ``{}`` sequence pattern (see :func:`expand_pattern`).
    files : dict of int -> Path
        Frame number -> file.
    """

    name: str
    pattern: str
    files: dict

    @classmethod
    def from_pattern(cls, name: str, pattern) -> "PhaseSource":
        return cls(str(name), str(pattern), dict(expand_pattern(pattern)))


def parse_phase_source(text: str) -> PhaseSource:
    """Parse one ``NAME=PATTERN`` argument (e.g. ``heavy=export/vtk/ParticleData_heavy_{}.vtk``)."""
    name, sep, pattern = str(text).partition("=")
    if not sep or not name.strip() or not pattern.strip():
        raise ValueError(f"a phase must be given as NAME=PATTERN (e.g. heavy='vtk/ParticleData_heavy_{{}}.vtk'), "
                         f"got {text!r}")
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", name.strip()):
        raise ValueError(f"phase name {name!r} must consist of letters, digits, '_', '.', '-' (it names files)")
    return PhaseSource.from_pattern(name.strip(), pattern.strip())


def common_frames(sources) -> list:
    """Frame numbers present for every phase, sorted.

    Raises
    ------
    ParticleFileError
        If no frame number is common to all phases.
    """
    sets = [set(s.files) for s in sources]
    common = sorted(set.intersection(*sets)) if sets else []
    if not common:
        raise ParticleFileError("no frame number is present for every phase: "
                                + "; ".join(f"{s.name}: {s.pattern} has {min(s.files)}..{max(s.files)}"
                                            for s in sources))
    return common


#: Per up axis: for each output component, (input component, sign). A signed permutation, so
#: the axes are swapped exactly (no 3x3 product: its zero terms could flip the sign of a zero,
#: and a small matmul over many rows is slow).
_TO_Z_UP = {"z": ((0, 1.0), (1, 1.0), (2, 1.0)), "y": ((0, 1.0), (2, -1.0), (1, 1.0))}
_FROM_Z_UP = {"z": ((0, 1.0), (1, 1.0), (2, 1.0)), "y": ((0, 1.0), (2, 1.0), (1, -1.0))}


def _permute_axes(vectors, table: dict, up: str) -> np.ndarray:
    if up not in table:
        raise ValueError(f"up must be 'z' or 'y', got {up!r}")
    v = np.asarray(vectors)
    if v.shape[-1:] != (3,):
        raise ValueError(f"vectors must have shape (..., 3), got {v.shape}")
    out = np.empty(v.shape, dtype=np.result_type(v.dtype, np.float32))
    for k, (src, sign) in enumerate(table[up]):
        out[..., k] = v[..., src] if sign > 0 else -v[..., src]
    return out


def to_z_up(vectors, up: str = "z") -> np.ndarray:
    """Vectors (positions, velocities, normals; shape (..., 3)) of a ``up``-axis file in our z-up frame.

    ``up="y"``: (x, y, z) -> (x, -z, y), a rotation of +90 degrees about x. ``up="z"``: an
    unchanged copy. Exact (components are moved, not multiplied); a new floating-point array.
    """
    return _permute_axes(vectors, _TO_Z_UP, up)


def from_z_up(vectors, up: str = "z") -> np.ndarray:
    """Inverse of :func:`to_z_up`: our z-up vectors back in the input's frame ((x, y, z) -> (x, z, -y) for y)."""
    return _permute_axes(vectors, _FROM_Z_UP, up)


def support_radius_from(particle_diameter: float, *, support_radius: float | None = None,
                        smoothing_length: float | None = None) -> float:
    """Kernel support radius [m] from the user's options.

    Parameters
    ----------
    particle_diameter : float
        [m], positive.
    support_radius : float, optional
        Given directly [m]; must exceed ``particle_diameter``.
    smoothing_length : float, optional
        splashsurf's ``--smoothing-length``: a multiple of the particle *radius* whose double
        is the compact support, so ``support_radius = 2 * smoothing_length * radius =
        smoothing_length * particle_diameter``. splashsurf's default 2 gives our default.

    Returns
    -------
    float
        ``support_radius``, else from ``smoothing_length``, else ``2 * particle_diameter``.
    """
    if not particle_diameter > 0:
        raise ValueError(f"particle_diameter must be positive [m], got {particle_diameter!r}")
    if support_radius is not None and smoothing_length is not None:
        raise ValueError("give support_radius or smoothing_length, not both")
    if smoothing_length is not None:
        if not smoothing_length > 1.0:
            raise ValueError(f"smoothing_length (multiples of the particle radius) must exceed 1, "
                             f"got {smoothing_length!r}")
        support_radius = float(smoothing_length) * float(particle_diameter)
    if support_radius is None:
        support_radius = 2.0 * float(particle_diameter)
    if not support_radius > particle_diameter:
        raise ValueError(f"support_radius ({support_radius:g} m) must exceed particle_diameter "
                         f"({particle_diameter:g} m)")
    return float(support_radius)


_VELOCITY_NAMES = ("velocity", "velocities", "v", "vel")
_DENSITY_NAMES = ("density", "rho")


def _pick(attrs: dict, names, ncomp: int):
    for k in names:
        if k in attrs:
            a = np.asarray(attrs[k])
            if (ncomp == 1 and a.ndim == 1) or (ncomp > 1 and a.ndim == 2 and a.shape[1] == ncomp):
                return a.astype(np.float64)
    return None


def build_frame(sources, frame_number: int, *, particle_radius: float | None = None,
                particle_diameter: float | None = None, support_radius: float | None = None,
                smoothing_length: float | None = None, rest_density: dict | None = None, up: str = "z",
                frame_interval: float | None = None) -> ParticleFrame:
    """One multiphase :class:`~mpfluids.io.frame.ParticleFrame` from one file per phase.

    Parameters
    ----------
    sources : sequence of PhaseSource
        One per phase, in the order given by the user (phase k is ``sources[k]``).
    frame_number : int
        The number in the files' names; every phase must have it.
    particle_radius, particle_diameter : float
        Particle size [m]; exactly one (splashsurf's ``--particle-radius`` or ours).
    support_radius, smoothing_length : float, optional
        See :func:`support_radius_from` (default ``2 * particle_diameter``).
    rest_density : dict of str -> float, optional
        Rest density per phase name [kg/m^3], for every phase or none. Used only to order
        the binary tree (ascending rest density). Without it, phase k gets ``k + 1``: a
        placeholder that keeps the binary tree in the order given.
    up : {"z", "y"}
        The input's up axis; ``"y"`` rotates (x, y, z) -> (x, -z, y) (see :func:`to_z_up`).
    frame_interval : float, optional
        Seconds between frame numbers; ``time = frame_number * frame_interval`` (else 0).

    Returns
    -------
    ParticleFrame
        Positions and velocities in the z-up frame, ``phase`` by source order,
        ``phase_names`` the source names, ``density`` where every file has one.

    Raises
    ------
    ParticleFileError
        For a missing frame or an unreadable file (naming it).
    ValueError
        For inconsistent options.
    """
    sources = list(sources)
    if not sources:
        raise ValueError("at least one phase (NAME=PATTERN) is needed")
    names = [s.name for s in sources]
    if len(set(names)) != len(names):
        raise ValueError(f"phase names must be distinct, got {names}")
    if (particle_radius is None) == (particle_diameter is None):
        raise ValueError("give exactly one of particle_radius and particle_diameter [m]")
    d = 2.0 * float(particle_radius) if particle_radius is not None else float(particle_diameter)
    h = support_radius_from(d, support_radius=support_radius, smoothing_length=smoothing_length)
    if rest_density:
        missing = [n for n in names if n not in rest_density]
        unknown = [n for n in rest_density if n not in names]
        if missing or unknown:
            raise ValueError(f"rest_density must name every phase {names} or none; missing {missing}, "
                             f"unknown {unknown}")
        rest = np.array([float(rest_density[n]) for n in names])
        if not np.all(np.isfinite(rest) & (rest > 0)):
            raise ValueError(f"rest densities must be positive [kg/m^3], got {dict(zip(names, rest.tolist()))}")
    else:
        rest = np.arange(1.0, len(names) + 1.0)
    parts = []
    for s in sources:
        if frame_number not in s.files:
            raise ParticleFileError(f"{s.pattern}: phase '{s.name}' has no file for frame {frame_number}")
        parts.append(read_particles(s.files[frame_number]))
    counts = [p.n for p in parts]
    positions = to_z_up(np.concatenate([p.positions for p in parts]), up)
    phase = np.repeat(np.arange(len(parts), dtype=np.int32), counts)
    vel = [_pick(p.attributes, _VELOCITY_NAMES, 3) for p in parts]
    velocities = to_z_up(np.concatenate(vel), up) if all(v is not None for v in vel) else None
    dens = [_pick(p.attributes, _DENSITY_NAMES, 1) for p in parts]
    density = np.concatenate(dens) if all(v is not None for v in dens) else None
    time = float(frame_number) * float(frame_interval) if frame_interval is not None else 0.0
    return ParticleFrame(positions=np.ascontiguousarray(positions), phase=phase, rest_density=rest,
                         particle_diameter=d, support_radius=h, time=time, phase_names=names,
                         velocities=None if velocities is None else np.ascontiguousarray(velocities),
                         density=density)
