"""Test-only references for the surface stage, written independently of the fast code.

- :func:`march_skimage`: scikit-image's marching cubes, the reference :func:`mpfluids.surface.march`
  is tested against.
- :func:`naive_w`, :func:`naive_kernels`, :func:`naive_field`: the cubic spline, the
  anisotropic kernels (Eqs. 24 to 32) and the kernel sum by dense O(N^2) numpy, the twins
  of :mod:`mpfluids.surface.methods.yu_turk2013` and :mod:`mpfluids.surface.splat`.
"""

import numpy as np
from skimage.measure import marching_cubes

from mpfluids.surface import Grid, Mesh


def _border_negative(f) -> bool:
    return bool(all(np.all(np.take(f, [0, -1], axis=a) < 0) for a in range(3)))


def march_skimage(inside: np.ndarray, grid: Grid) -> Mesh:
    """The surface ``inside = 0`` by scikit-image's ``marching_cubes`` (Lewiner): the reference
    :func:`march` is tested against (same geometry; the triangles differ where a cube face is
    ambiguous and in how each cube's polygon is cut into triangles).

    Where the phase touches the grid's border the field is padded by one sample of
    "outside" on every side, so the mesh is closed (watertight) there too.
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
    # "ascent": values grow towards the inside, which makes skimage's triangles face outwards.
    verts, faces, _, _ = marching_cubes(f, level=0.0, spacing=(grid.spacing,) * 3,
                                        gradient_direction="ascent", allow_degenerate=False)
    verts = verts.astype(np.float64) + offset
    return Mesh(verts, faces.astype(np.int64))


def naive_w(r, h):
    """Cubic spline, support h (docs/method.md, "Kernel"), written out independently."""
    q = np.asarray(r, dtype=np.float64) / h
    k = 8.0 / (np.pi * h**3)
    return np.where(q <= 0.5, k * (6 * q**3 - 6 * q**2 + 1), np.where(q <= 1.0, 2 * k * (1 - q) ** 3, 0.0))


def naive_kernels(x, phase, *, same_phase, h, lam=0.9, k_r=4.0, k_s, k_n=0.5, n_eps=25):
    """Eqs. 24 to 32 by dense matrices over all pairs."""
    dx = x[None, :, :] - x[:, None, :]
    r = np.linalg.norm(dx, axis=2)
    l = 2 * h
    mask = r < l
    if same_phase:
        mask &= phase[None, :] == phase[:, None]
    w = np.where(mask, 1 - (r / l) ** 3, 0.0)
    sw = w.sum(1)
    xw = (w[..., None] * x[None]).sum(1) / sw[:, None]
    e = x[None, :, :] - xw[:, None, :]
    c = np.einsum("ij,ija,ijb->iab", w, e, e) / sw[:, None, None]
    ev, rot = np.linalg.eigh(c)
    ev, rot = ev[:, ::-1], rot[:, :, ::-1]
    s1 = ev[:, 0]
    sig = k_s * np.stack([s1, np.maximum(ev[:, 1], s1 / k_r), np.maximum(ev[:, 2], s1 / k_r)], axis=1)
    sig[mask.sum(1) <= n_eps] = k_n
    g = np.einsum("iak,ik,ibk->iab", rot, 1 / sig, rot) / h
    return (1 - lam) * x + lam * xw, g


def naive_field(points, centres, g, weights):
    r = points[:, None, :] - centres[None]
    q = np.linalg.norm(np.einsum("jab,pjb->pja", g, r), axis=2)
    return (np.linalg.det(g)[None] * naive_w(q, 1.0) * weights[None]).sum(1)
