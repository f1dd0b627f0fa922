"""Marching cubes on the shared grid (scikit-image), and the mesh measures the tests use."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from skimage.measure import marching_cubes

from .grid import Grid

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


def march(inside: np.ndarray, grid: Grid) -> Mesh:
    """Surface ``inside = 0`` of an implicit function that is positive inside the phase.

    The field is padded by one sample of "outside" on every side, so the mesh is closed
    (watertight) even where the phase touches the grid's border.

    Parameters
    ----------
    inside : ndarray, shape ``grid.shape``
        Implicit function, positive inside [any unit].
    grid : Grid

    Returns
    -------
    Mesh, vertices in world coordinates, triangles facing out of the phase.
    """
    inside = np.asarray(inside)
    if inside.shape != grid.shape:
        raise ValueError(f"inside must have the grid's shape {grid.shape}, got {inside.shape}")
    if not np.any(inside > 0):
        return Mesh.empty()
    padded = np.pad(inside.astype(np.float32, copy=False), 1, mode="constant", constant_values=-1.0)
    # "ascent": values grow towards the inside, which makes skimage's triangles face outwards.
    verts, faces, _, _ = marching_cubes(padded, level=0.0, spacing=(grid.spacing,) * 3,
                                        gradient_direction="ascent", allow_degenerate=False)
    verts = verts.astype(np.float64) + (grid.origin - grid.spacing)  # undo the padding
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
