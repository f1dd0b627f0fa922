"""Feature-preserving Taubin smoothing of a partition's union mesh.

All phases' interface triangles form one mesh with shared vertices; moving each vertex
once keeps every interface shared. Each vertex carries the set of labels it touches (two
on an interface or the free surface, three on a triple line, four at a quadruple point)
and averages only over its neighbours whose label set contains its own: an interface
vertex slides within its interface (and may use the triple-line vertices bordering it),
a triple-line vertex moves along the line, a quadruple point stays.

Taubin's lambda/mu steps (a positive step lambda, then a negative step mu with
|mu| > lambda) damp the particle-scale noise and leave the long waves, so a closed
surface does not shrink as under plain Laplacian smoothing (Taubin 1995). Each step reads
the old positions and writes new ones, in parallel over vertices: deterministic.
"""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["label_masks", "taubin_smooth"]


@nb.njit(cache=True)
def _masks(faces, pairs, n_vertices, out):
    for t in range(faces.shape[0]):
        m = (np.int64(1) << pairs[t, 0]) | (np.int64(1) << pairs[t, 1])
        for r in range(3):
            out[faces[t, r]] |= m


def label_masks(faces, pairs, n_vertices: int) -> np.ndarray:
    """Bit mask of the labels every vertex touches (bit l for label l), int64, shape (n_vertices,).

    Parameters
    ----------
    faces : ndarray int64, shape (T, 3); pairs : ndarray int64, shape (T, 2), labels < 63
    """
    if pairs.size and pairs.max() >= 63:
        raise ValueError(f"at most 62 phases plus air, got label {int(pairs.max())}")
    out = np.zeros(int(n_vertices), dtype=np.int64)
    _masks(np.ascontiguousarray(faces, dtype=np.int64), np.ascontiguousarray(pairs, dtype=np.int64),
           int(n_vertices), out)
    return out


@nb.njit(cache=True, parallel=True)
def _step(x, start, nbr, w, out):
    for v in nb.prange(x.shape[0]):
        a = start[v]
        b = start[v + 1]
        if b == a:
            for c in range(3):
                out[v, c] = x[v, c]
            continue
        inv = 1.0 / (b - a)
        for c in range(3):
            m = 0.0
            for q in range(a, b):
                m += x[nbr[q], c]
            out[v, c] = x[v, c] + w * (m * inv - x[v, c])


def taubin_smooth(vertices, faces, masks, *, iterations: int, lambda_: float = 0.5, mu: float = -0.53):
    """Smoothed vertex positions of a mesh whose vertices carry label masks.

    Parameters
    ----------
    vertices : ndarray float64, shape (m, 3) [m]
    faces : ndarray int64, shape (T, 3)
    masks : ndarray int64, shape (m,)
        :func:`label_masks`; a vertex averages over the neighbours whose mask contains its own.
    iterations : int >= 0
        Number of lambda/mu pairs.
    lambda_ : float in (0, 1); mu : float, mu < -lambda_

    Returns
    -------
    ndarray float64, shape (m, 3): the new positions (``vertices`` is not changed).
    """
    iterations = int(iterations)
    if iterations < 0:
        raise ValueError(f"iterations must be >= 0, got {iterations}")
    if not 0.0 < lambda_ < 1.0 or not mu < -lambda_:
        raise ValueError(f"need 0 < lambda_ < 1 and mu < -lambda_, got lambda_={lambda_}, mu={mu}")
    x = np.array(vertices, dtype=np.float64, copy=True)
    if iterations == 0 or faces.shape[0] == 0:
        return x
    n = x.shape[0]
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    e = np.sort(e, axis=1)
    key = np.unique(e[:, 0] * n + e[:, 1])
    a, b = key // n, key % n
    src = np.concatenate([a, b])  # directed: the vertex that moves
    dst = np.concatenate([b, a])  # its neighbour
    keep = (masks[dst] & masks[src]) == masks[src]
    src, dst = src[keep], dst[keep]
    order = np.lexsort((dst, src))
    nbr = dst[order]
    start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(src, minlength=n), out=start[1:])
    y = np.empty_like(x)
    for _ in range(iterations):
        _step(x, start, nbr, float(lambda_), y)
        _step(y, start, nbr, float(mu), x)
    return x
