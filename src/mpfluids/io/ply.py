"""PLY headers, read in one place for the mesh files (:mod:`.mesh`) and the particle files (:mod:`.particles`)."""

from __future__ import annotations

__all__ = ["PLY_TYPES", "ply_header"]

#: PLY scalar types -> numpy type codes (without the byte order).
PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
             "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
             "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}


def ply_header(path, data: bytes, error=ValueError) -> tuple:
    """The header of a PLY file's bytes.

    Parameters
    ----------
    path : path-like
        For the error messages.
    data : bytes
        The whole file.
    error : type
        The exception raised for a file that is not PLY (the caller's file error).

    Returns
    -------
    fmt : str
        "ascii", "binary_little_endian" or "binary_big_endian" as written (not checked).
    elements : list of (name, count, properties)
        In file order; each property the list of its header tokens after ``property``
        (``["float", "x"]``, ``["list", "uchar", "int", "vertex_indices"]``).
    body : int
        Offset of the first byte after the header.
    """
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise error(f"{path}: not a PLY file (no 'ply' magic or 'end_header')")
    body = data.index(b"\n", end) + 1
    fmt, elements = None, []
    for ln in data[:end].decode("ascii", "replace").splitlines()[1:]:
        tok = ln.split()
        if not tok or tok[0] in ("comment", "obj_info"):
            continue
        if tok[0] == "format":
            fmt = tok[1] if len(tok) > 1 else None
        elif tok[0] == "element":
            try:
                elements.append((tok[1], int(tok[2]), []))
            except (IndexError, ValueError):
                raise error(f"{path}: malformed element line {ln.strip()!r}") from None
        elif tok[0] == "property" and elements:
            elements[-1][2].append(tok[1:])
    return fmt, elements, body
