"""Smoothness of a reconstructed surface.

**Roughness**: RMS angle [deg] between the area-weighted vertex normals at the two ends of
every mesh edge (0 for a plane; grows with bumps), over all phase meshes.
"""

from __future__ import annotations

import numpy as np

from ..surface import Mesh

__all__ = ["normal_roughness", "combined_roughness"]


def normal_roughness(mesh: Mesh) -> tuple[float, int]:
    """RMS angle between the vertex normals at the ends of every edge, and the edge count.

    Vertex normals are area-weighted sums of the adjacent face normals.

    Parameters
    ----------
    mesh : mpfluids.surface.Mesh
        Vertices (m, 3) [m], faces (f, 3).

    Returns
    -------
    rms : float
        [deg]; NaN for a mesh without triangles.
    n_edges : int
        Half-edges / 2: the edge count of a closed mesh.
    """
    v = np.asarray(mesh.vertices, dtype=np.float64)
    f = np.asarray(mesh.faces, dtype=np.int64)
    if f.shape[0] == 0:
        return float("nan"), 0
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])  # 2 * area * unit normal
    vn = np.zeros_like(v)
    for c in range(3):
        np.add.at(vn, f[:, c], fn)
    norm = np.linalg.norm(vn, axis=1)
    norm[norm == 0] = 1.0
    vn /= norm[:, None]
    # Every half-edge once: an edge shared by two triangles counts twice, which weighs all
    # interior edges equally and needs no (slow) de-duplication.
    e0 = f.ravel()
    e1 = f[:, [1, 2, 0]].ravel()
    cos = np.clip(np.einsum("ij,ij->i", vn[e0], vn[e1]), -1.0, 1.0)
    ang = np.degrees(np.arccos(cos))
    return float(np.sqrt(np.mean(ang ** 2))), int(e0.shape[0] // 2)


def combined_roughness(per_mesh) -> float:
    """RMS over several meshes of their :func:`normal_roughness`, weighted by edge count.

    Parameters
    ----------
    per_mesh : iterable of (rms [deg], n_edges)

    Returns
    -------
    float
        [deg]; NaN when no mesh has an edge.
    """
    ok = [(r, ne) for r, ne in per_mesh if ne > 0]
    if not ok:
        return float("nan")
    return float(np.sqrt(sum(r * r * ne for r, ne in ok) / sum(ne for _, ne in ok)))
