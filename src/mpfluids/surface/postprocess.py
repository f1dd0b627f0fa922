"""Optional mesh post-processing: volume-preserving smoothing and decimation.

Both are off by default in the extraction tool; each returns the new mesh and the relative
change of enclosed volume, ``(V_after - V_before) / V_before``, for the user to judge.

- :func:`smooth_mesh`: Taubin's lambda/mu smoothing (1995) with the uniform (umbrella)
  Laplacian, which removes the marching-cubes staircase without the shrinking of plain
  Laplacian smoothing; then the enclosed volume is restored by moving every vertex along
  its normal by the same distance ``(V0 - V) / A`` (a first-order correction, applied
  twice), so that the remaining change is of second order in that distance.
- :func:`decimate_mesh`: VTK's quadric decimation (through PyVista) with its volume
  preservation on, to a target fraction of the triangles.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .attributes import mesh_vertex_normals
from .marching import Mesh, mesh_area, mesh_volume

__all__ = ["smooth_mesh", "decimate_mesh"]


def _relative_change(v0: float, v1: float) -> float:
    return float((v1 - v0) / v0) if v0 != 0 else 0.0


def _umbrella(n: int, faces: np.ndarray):
    """Row-normalised vertex adjacency W (sparse, n x n): (W x)_i is the mean of i's neighbours."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    e = np.concatenate([e, e[:, ::-1]])
    a = sp.csr_matrix((np.ones(e.shape[0]), (e[:, 0], e[:, 1])), shape=(n, n))
    a.data[:] = 1.0  # each edge once, however many triangles share it
    deg = np.asarray(a.sum(axis=1)).ravel()
    inv = np.divide(1.0, deg, out=np.zeros_like(deg), where=deg > 0)
    return sp.diags(inv) @ a, deg > 0


def smooth_mesh(vertices, faces, *, iterations: int = 10, lambda_: float = 0.5, mu: float = -0.53,
                preserve_volume: bool = True):
    """Taubin smoothing of a closed triangle mesh, optionally restoring its volume.

    Parameters
    ----------
    vertices : array_like, shape (m, 3) [m]
    faces : array_like of int, shape (f, 3), counter-clockwise seen from outside
    iterations : int >= 0
        Number of lambda/mu pairs.
    lambda_ : float in (0, 1)
        Shrinking step [dimensionless], default 0.5.
    mu : float < -lambda_
        Inflating step [dimensionless], default -0.53 (pass band 1/lambda + 1/mu ~ 0.1).
    preserve_volume : bool
        Restore the enclosed volume by a uniform normal offset (default).

    Returns
    -------
    vertices : ndarray, shape (m, 3), float64 (faces are unchanged)
    relative_volume_change : float
    """
    v = np.array(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
        raise ValueError(f"vertices must be (m, 3) and faces (f, 3), got {v.shape} and {f.shape}")
    if not (0 < lambda_ < 1 and mu < -lambda_):
        raise ValueError(f"need 0 < lambda_ < 1 and mu < -lambda_, got lambda_={lambda_!r}, mu={mu!r}")
    if int(iterations) < 0:
        raise ValueError(f"iterations must be >= 0, got {iterations!r}")
    if f.shape[0] == 0:
        return v, 0.0
    v0 = mesh_volume(Mesh(v, f))
    w, used = _umbrella(v.shape[0], f)
    for _ in range(int(iterations)):
        for step in (lambda_, mu):
            v[used] += step * ((w @ v) - v)[used]
    if preserve_volume and v0 != 0:
        for _ in range(2):
            area = mesh_area(Mesh(v, f))
            if area <= 0:
                break
            v += ((v0 - mesh_volume(Mesh(v, f))) / area) * mesh_vertex_normals(v, f)
    return v, _relative_change(v0, mesh_volume(Mesh(v, f)))


def decimate_mesh(vertices, faces, *, target_reduction: float = 0.5):
    """Quadric decimation (VTK, volume preservation on) to about ``1 - target_reduction`` of the triangles.

    Parameters
    ----------
    vertices : array_like, shape (m, 3) [m]
    faces : array_like of int, shape (f, 3)
    target_reduction : float in (0, 1)
        Fraction of triangles to remove.

    Returns
    -------
    vertices : ndarray, shape (m', 3), float64
    faces : ndarray, shape (f', 3), int64
    relative_volume_change : float
    """
    import pyvista as pv  # heavy import, only for those who decimate

    if not 0.0 < target_reduction < 1.0:
        raise ValueError(f"target_reduction must lie in (0, 1), got {target_reduction!r}")
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if f.shape[0] == 0:
        return v, f, 0.0
    v0 = mesh_volume(Mesh(v, f))
    cells = np.hstack([np.full((f.shape[0], 1), 3, dtype=np.int64), f]).ravel()
    out = pv.PolyData(v, cells).decimate(target_reduction, volume_preservation=True)
    nv = np.asarray(out.points, dtype=np.float64)
    nf = np.asarray(out.faces, dtype=np.int64).reshape(-1, 4)[:, 1:]
    return nv, nf, _relative_change(v0, mesh_volume(Mesh(nv, nf)))
