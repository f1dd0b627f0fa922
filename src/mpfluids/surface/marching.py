"""Marching cubes on the shared grid (scikit-image), and the mesh measures the tests use."""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np
from skimage.measure import marching_cubes

from .grid import Grid

try:  # what marching_cubes(allow_degenerate=False) calls; see march()
    from skimage.measure._marching_cubes_lewiner_cy import remove_degenerate_faces as _remove_degenerate
except ImportError:  # pragma: no cover
    _remove_degenerate = None

__all__ = ["Mesh", "march", "mesh_volume", "mesh_area", "is_watertight"]


@dataclass
class Mesh:
    """Triangle mesh.

    Attributes
    ----------
    vertices : ndarray, shape (m, 3), float64 [m], world coordinates
    faces : ndarray, shape (f, 3), int64; counter-clockwise seen from outside
        (normals ``cross(v1 - v0, v2 - v0)`` point out of the phase)
    """

    vertices: np.ndarray
    faces: np.ndarray

    @property
    def n_triangles(self) -> int:
        return int(self.faces.shape[0])

    @classmethod
    def empty(cls) -> "Mesh":
        return cls(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64))


MASK_BLOCK = 8  # samples per block edge of the marching mask


@nb.njit(cache=True, parallel=True)
def _crossing_blocks(f, B, flags):
    """flags[b] = 1 if the cells whose lower corner lies in block b can hold the level 0.

    The cells of block b span samples b B .. b B + B (one past the block) per axis; they
    hold no triangle when all those samples lie on one side of 0.
    """
    nx, ny, nz = f.shape
    nbx, nby, nbz = flags.shape
    for bx in nb.prange(nbx):
        for by in range(nby):
            for bz in range(nbz):
                neg = False
                pos = False
                for i in range(bx * B, min(nx, bx * B + B + 1)):
                    for j in range(by * B, min(ny, by * B + B + 1)):
                        for k in range(bz * B, min(nz, bz * B + B + 1)):
                            v = f[i, j, k]
                            if v < 0.0:
                                neg = True
                            elif v > 0.0:
                                pos = True
                            else:  # exactly on the level: march, whichever side skimage counts it on
                                neg = True
                                pos = True
                    if neg and pos:
                        break
                flags[bx, by, bz] = 1 if (neg and pos) else 0


@nb.njit(cache=True, parallel=True)
def _sample_mask(flags, B, mask):
    """mask[i, j, k] = True if a flagged block's cells use sample (i, j, k) (its own or the one past it).

    ``mask`` must come in all False. Parallel over x-slabs; each thread writes only its own slab.
    """
    nx, ny, nz = mask.shape
    nbx, nby, nbz = flags.shape
    for i in nb.prange(nx):
        b0 = i // B
        b1 = (i - 1) // B if (i % B == 0 and i > 0) else b0
        fl2 = np.zeros((nby, nbz), dtype=np.uint8)
        for by in range(nby):
            for bz in range(nbz):
                if (b0 < nbx and flags[b0, by, bz]) or flags[b1, by, bz]:
                    fl2[by, bz] = 1
        for j in range(ny):
            c0 = j // B
            c1 = (j - 1) // B if (j % B == 0 and j > 0) else c0
            for bz in range(nbz):
                if (c0 < nby and fl2[c0, bz]) or fl2[c1, bz]:
                    for k in range(bz * B, min(nz, bz * B + B + 1)):
                        mask[i, j, k] = True


def _border_negative(f) -> bool:
    return bool(all(np.all(np.take(f, [0, -1], axis=a) < 0) for a in range(3)))


def march(inside: np.ndarray, grid: Grid, *, use_mask: bool = True) -> Mesh:
    """Surface ``inside = 0`` of an implicit function that is positive inside the phase.

    Where the phase touches the grid's border the field is padded by one sample of
    "outside" on every side, so the mesh is closed (watertight) there too; a field that is
    negative on the whole border is marched as it is (the same triangles, no copy).

    With ``use_mask`` (default) marching cubes visits only the cells of the blocks of
    :data:`MASK_BLOCK`^3 cells whose samples are not all on one side of 0 (scikit-image's
    ``mask``, on the sub-grid cropped to those blocks); the other cells hold no triangle,
    so the mesh is the same (the same faces; the vertices up to rounding of the offset).

    Parameters
    ----------
    inside : ndarray, shape ``grid.shape``
        Implicit function, positive inside [any unit].
    grid : Grid
    use_mask : bool

    Returns
    -------
    Mesh, vertices in world coordinates, triangles facing out of the phase.
    """
    inside = np.asarray(inside)
    if inside.shape != grid.shape:
        raise ValueError(f"inside must have the grid's shape {grid.shape}, got {inside.shape}")
    f = np.ascontiguousarray(inside, dtype=np.float32)
    if not np.any(f > 0):
        return Mesh.empty()
    if _border_negative(f) and min(f.shape) >= 2:
        offset = grid.origin
    else:
        f = np.pad(f, 1, mode="constant", constant_values=-1.0)
        offset = grid.origin - grid.spacing  # undo the padding
    mask = None
    if use_mask:
        B = MASK_BLOCK
        flags = np.empty(tuple((n + B - 1) // B for n in f.shape), dtype=np.uint8)
        _crossing_blocks(f, B, flags)
        hit = np.nonzero(flags)
        if hit[0].size == 0:
            return Mesh.empty()
        # Crop to the flagged blocks (block-aligned, plus the one sample past the last
        # block that its cells use): the same cells in the same order, fewer to visit.
        lo = [int(h.min()) for h in hit]
        hi = [int(h.max()) for h in hit]
        sl = tuple(slice(lo[a] * B, min(f.shape[a], (hi[a] + 1) * B + 1)) for a in range(3))
        f = np.ascontiguousarray(f[sl])
        offset = offset + np.array([lo[a] * B for a in range(3)], dtype=np.float64) * grid.spacing
        sub = np.ascontiguousarray(flags[lo[0]:hi[0] + 1, lo[1]:hi[1] + 1, lo[2]:hi[2] + 1])
        mask = np.zeros(f.shape, dtype=np.bool_)
        _sample_mask(sub, B, mask)
        if min(f.shape) < 2:
            return Mesh.empty()
    # "ascent": values grow towards the inside, which makes skimage's triangles face outwards.
    if use_mask and _remove_degenerate is not None:
        # skimage's own removal of degenerate faces, only when one can exist: a vertex lies
        # on a grid sample (where the field is 0 or interpolates to it). Otherwise every
        # vertex is interior to its own edge and no face can collapse; same result, faster.
        verts, faces, normals, values = marching_cubes(f, level=0.0, gradient_direction="ascent",
                                                       allow_degenerate=True, mask=mask)
        if np.any(np.all(verts == np.round(verts), axis=1)):
            verts, faces, normals, values = _remove_degenerate(verts.astype(np.float32), faces, normals, values)
        verts = (verts * np.r_[(grid.spacing,) * 3]).astype(np.float32)
    else:
        verts, faces, _, _ = marching_cubes(f, level=0.0, spacing=(grid.spacing,) * 3,
                                            gradient_direction="ascent", allow_degenerate=False, mask=mask)
    verts = verts.astype(np.float64) + offset
    return Mesh(verts, faces.astype(np.int64))


def mesh_volume(mesh: Mesh) -> float:
    """Enclosed volume by the divergence theorem [m^3]; positive for outward-facing triangles."""
    v = mesh.vertices
    if mesh.faces.shape[0] == 0:
        return 0.0
    c = v.mean(axis=0)  # about the centroid, for accuracy far from the origin
    a, b, d = (v[mesh.faces[:, i]] - c for i in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, d)).sum() / 6.0)


def mesh_area(mesh: Mesh) -> float:
    """Surface area [m^2]."""
    v = mesh.vertices
    if mesh.faces.shape[0] == 0:
        return 0.0
    a, b, d = (v[mesh.faces[:, i]] for i in range(3))
    return float(0.5 * np.linalg.norm(np.cross(b - a, d - a), axis=1).sum())


def is_watertight(mesh: Mesh) -> bool:
    """True if every edge is shared by exactly two triangles, once in each direction."""
    f = mesh.faces
    if f.shape[0] == 0:
        return True
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    n = int(mesh.vertices.shape[0])
    key = directed[:, 0] * n + directed[:, 1]
    if np.unique(key).shape[0] != key.shape[0]:
        return False  # an edge used twice in the same direction: non-manifold or flipped
    rev = directed[:, 1] * n + directed[:, 0]
    return bool(np.all(np.isin(rev, key)))
