"""Volume-preserving, feature-preserving smoothing of a partition's union mesh.

All phases' interface triangles form one mesh with shared vertices; moving each vertex
once keeps every interface shared.

- **Features.** Each vertex carries the set of labels it touches (two on an interface or
  the free surface, three on a triple line, four at a quadruple point) and averages only
  over its neighbours whose label set contains its own: an interface vertex stays on its
  interface, a triple-line vertex moves along the line, a quadruple point stays.
- **Smoothing.** Plain (umbrella) Laplacian steps x <- x + w (mean of neighbours - x).
  Lattice terraces and the particle-scale bumps have wavelengths of 2 to 4 d, 8 to 16
  cells at the default cell size; Taubin's lambda/mu filter leaves those untouched, the
  Laplacian removes them in a few tens of steps, and shrinks the surface, which step 3
  undoes.
- **Volume.** Every phase gets back the volume it enclosed before smoothing: each label
  pair (a, b), air included, moves along its normal by delta_ab = p_a - p_b (p_air = 0),
  the p_k solving the phases' volume equations (a weighted graph Laplacian, one equation
  per phase; least squares where a group of phases touches no air), repeated until the
  volumes agree to 1e-4 (the linearisation; a tiny mesh that the Laplacian collapsed
  needs several rounds). Moving an interface gives one phase what it takes from the other.

Every step reads the old positions and writes new ones, in parallel over vertices, the
sums over triangles run in a fixed order: deterministic.
"""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["label_masks", "smooth_partition", "phase_volumes"]


@nb.njit(cache=True)
def _masks(faces, pairs, out):
    for t in range(faces.shape[0]):
        m = (np.int64(1) << pairs[t, 0]) | (np.int64(1) << pairs[t, 1])
        for r in range(3):
            out[faces[t, r]] |= m


def label_masks(faces, pairs, n_vertices: int) -> np.ndarray:
    """Bit mask of the labels every vertex touches (bit l for label l), int64, shape (n_vertices,).

    Parameters
    ----------
    faces : ndarray int64, shape (T, 3)
    pairs : ndarray int64, shape (T, 2)
        The two labels each triangle separates (< 63).
    n_vertices : int
    """
    if pairs.size and pairs.max() >= 63:
        raise ValueError(f"at most 62 phases plus air, got label {int(pairs.max())}")
    out = np.zeros(int(n_vertices), dtype=np.int64)
    _masks(np.ascontiguousarray(faces, dtype=np.int64), np.ascontiguousarray(pairs, dtype=np.int64), out)
    return out


@nb.njit(cache=True, parallel=True)
def _laplace(x, start, nbr, w, out):
    for v in nb.prange(x.shape[0]):
        a = start[v]
        b = start[v + 1]
        if b == a:
            out[v, 0] = x[v, 0]
            out[v, 1] = x[v, 1]
            out[v, 2] = x[v, 2]
            continue
        mx = 0.0
        my = 0.0
        mz = 0.0
        for q in range(a, b):
            u = nbr[q]
            mx += x[u, 0]
            my += x[u, 1]
            mz += x[u, 2]
        inv = 1.0 / (b - a)
        out[v, 0] = x[v, 0] + w * (mx * inv - x[v, 0])
        out[v, 1] = x[v, 1] + w * (my * inv - x[v, 1])
        out[v, 2] = x[v, 2] + w * (mz * inv - x[v, 2])


@nb.njit(cache=True)
def _incidence(faces, n, start, tris):
    """Triangles around every vertex (CSR: tris[start[v]:start[v + 1]], in triangle order)."""
    cnt = np.zeros(n + 1, dtype=np.int64)
    for t in range(faces.shape[0]):
        for r in range(3):
            cnt[faces[t, r] + 1] += 1
    for v in range(n):
        start[v + 1] = start[v] + cnt[v + 1]
    fillp = start[:-1].copy()
    for t in range(faces.shape[0]):
        for r in range(3):
            v = faces[t, r]
            tris[fillp[v]] = t
            fillp[v] += 1


@nb.njit(cache=True, parallel=True)
def _ring(faces, masks, vstart, tris, count_only, nstart, nbr, ncount):
    """The distinct neighbours u of every vertex v with masks[u] containing masks[v]."""
    n = vstart.shape[0] - 1
    chunk = 4096
    for ch in nb.prange((n + chunk - 1) // chunk):
        big = 0
        for v in range(ch * chunk, min(n, ch * chunk + chunk)):
            big = max(big, vstart[v + 1] - vstart[v])
        loc = np.empty(2 * big + 1, dtype=np.int64)  # one buffer per chunk of vertices
        for v in range(ch * chunk, min(n, ch * chunk + chunk)):
            k = 0
            for q in range(vstart[v], vstart[v + 1]):
                t = tris[q]
                for r in range(3):
                    u = faces[t, r]
                    if u == v or (masks[u] & masks[v]) != masks[v]:
                        continue
                    dup = False
                    for z in range(k):
                        if loc[z] == u:
                            dup = True
                            break
                    if not dup:
                        loc[k] = u
                        k += 1
            if count_only:
                ncount[v] = k
            else:
                for z in range(k):
                    nbr[nstart[v] + z] = loc[z]


@nb.njit(cache=True, inline="always")
def _tri(x, faces, t, ref):
    """The corners of triangle t relative to ref, as 9 scalars."""
    i, j, k = faces[t, 0], faces[t, 1], faces[t, 2]
    return (x[i, 0] - ref[0], x[i, 1] - ref[1], x[i, 2] - ref[2], x[j, 0] - ref[0], x[j, 1] - ref[1],
            x[j, 2] - ref[2], x[k, 0] - ref[0], x[k, 1] - ref[1], x[k, 2] - ref[2])


@nb.njit(cache=True)
def _volumes(x, faces, pairs, n_phases, ref, vol, area):
    """Per-phase enclosed volume (each triangle adds to its first label, subtracts from its
    second) and per-pair area (pair index a * (n_phases + 1) + b, a < b)."""
    L = n_phases + 1
    for t in range(faces.shape[0]):
        ax, ay, az, bx, by, bz, cx, cy, cz = _tri(x, faces, t, ref)
        v = (ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx)) / 6.0
        p = pairs[t, 0]
        q = pairs[t, 1]
        if p < n_phases:
            vol[p] += v
        if q < n_phases:
            vol[q] -= v
        ux, uy, uz = bx - ax, by - ay, bz - az
        wx, wy, wz = cx - ax, cy - ay, cz - az
        nx = uy * wz - uz * wy
        ny = uz * wx - ux * wz
        nz = ux * wy - uy * wx
        area[min(p, q) * L + max(p, q)] += 0.5 * np.sqrt(nx * nx + ny * ny + nz * nz)


@nb.njit(cache=True)
def _offsets(x, faces, pairs, delta, L, acc, wsum):
    """acc[v] = sum over v's triangles of (2 area) * delta_pair * unit normal (lower label -> higher)."""
    ref = np.zeros(3)
    for t in range(faces.shape[0]):
        p = pairs[t, 0]
        q = pairs[t, 1]
        dl = delta[min(p, q) * L + max(p, q)] * (1.0 if p < q else -1.0)
        ax, ay, az, bx, by, bz, cx, cy, cz = _tri(x, faces, t, ref)
        ux, uy, uz = bx - ax, by - ay, bz - az
        wx, wy, wz = cx - ax, cy - ay, cz - az
        nx = uy * wz - uz * wy
        ny = uz * wx - ux * wz
        nz = ux * wy - uy * wx
        a2 = np.sqrt(nx * nx + ny * ny + nz * nz)
        for r in range(3):
            v = faces[t, r]
            acc[v, 0] += dl * nx
            acc[v, 1] += dl * ny
            acc[v, 2] += dl * nz
            wsum[v] += a2


def phase_volumes(vertices, faces, pairs, n_phases: int):
    """Enclosed volume of every phase [m^3] and the area of every label pair [m^2] of a union mesh.

    Returns
    -------
    vol : ndarray, shape (n_phases,)
    area : ndarray, shape (n_phases + 1, n_phases + 1); area[a, b] for a < b (air = n_phases)
    """
    x = np.ascontiguousarray(vertices, dtype=np.float64)
    vol = np.zeros(n_phases)
    area = np.zeros((n_phases + 1) ** 2)
    if faces.shape[0]:
        _volumes(x, faces, pairs, n_phases, x.mean(axis=0), vol, area)
    return vol, area.reshape(n_phases + 1, n_phases + 1)


def _neighbours(n, faces, masks):
    vstart = np.zeros(n + 1, dtype=np.int64)
    tris = np.empty(3 * faces.shape[0], dtype=np.int64)
    _incidence(faces, n, vstart, tris)
    ncount = np.zeros(n, dtype=np.int64)
    nstart = np.zeros(n + 1, dtype=np.int64)
    dummy = np.zeros(0, dtype=np.int64)
    _ring(faces, masks, vstart, tris, True, nstart, dummy, ncount)
    np.cumsum(ncount, out=nstart[1:])
    nbr = np.empty(int(nstart[-1]), dtype=np.int64)
    _ring(faces, masks, vstart, tris, False, nstart, nbr, ncount)
    return nstart, nbr


def _restore(x, faces, pairs, n_phases, target, rounds, max_step, tol=1e-4):
    L = n_phases + 1
    for _ in range(rounds):
        vol, area = phase_volumes(x, faces, pairs, n_phases)
        if np.all(np.abs(target - vol) <= tol * np.abs(target)):
            break
        # Volume equations: sum over pairs (k, l) of area_kl (p_k - p_l) = target_k - vol_k, p_air = 0.
        A = area + area.T
        M = np.diag(A.sum(axis=1)) - A
        p = np.zeros(L)
        p[:n_phases] = np.linalg.lstsq(M[:n_phases, :n_phases], target - vol, rcond=None)[0]
        # Capped: the linear model overshoots on a mesh the Laplacian collapsed (a lone particle).
        delta = np.clip(p[:, None] - p[None, :], -max_step, max_step).ravel()
        acc = np.zeros_like(x)
        wsum = np.zeros(x.shape[0])
        _offsets(x, faces, pairs, delta, L, acc, wsum)
        # (wsum is 0 only at a vertex whose triangles are all degenerate: it stays.)
        x += np.divide(acc, wsum[:, None], out=np.zeros_like(acc), where=wsum[:, None] > 0)
    return x


def smooth_partition(vertices, faces, pairs, n_phases: int, *, iterations: int, weight: float = 0.5,
                     volume_rounds: int = 8, max_step: float = np.inf):
    """Smoothed vertex positions of a union mesh, each phase keeping its enclosed volume.

    Parameters
    ----------
    vertices : ndarray float64, shape (m, 3) [m]
    faces : ndarray int64, shape (T, 3)
    pairs : ndarray int64, shape (T, 2)
        Labels each triangle separates, its normal pointing from pairs[:, 0] to pairs[:, 1]
        (air = ``n_phases``).
    n_phases : int
    iterations : int >= 0
        Laplacian steps.
    weight : float in (0, 1]
        Step size w.
    volume_rounds : int >= 0
        Most rounds of the volume restoration (0: none); it stops once every phase is within
        1e-4 of its volume (one to three rounds on the lattice cases).
    max_step : float
        Largest move of an interface per round [m] (default unbounded; ``partition`` uses a
        quarter of the cell size).

    Returns
    -------
    ndarray float64, shape (m, 3): the new positions (``vertices`` is not changed).
    """
    iterations = int(iterations)
    if iterations < 0:
        raise ValueError(f"iterations must be >= 0, got {iterations}")
    if not 0.0 < weight <= 1.0:
        raise ValueError(f"weight must lie in (0, 1], got {weight!r}")
    x = np.array(vertices, dtype=np.float64, copy=True)
    if iterations == 0 or faces.shape[0] == 0:
        return x
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    pairs = np.ascontiguousarray(pairs, dtype=np.int64)
    target, _ = phase_volumes(x, faces, pairs, n_phases)
    start, nbr = _neighbours(x.shape[0], faces, label_masks(faces, pairs, x.shape[0]))
    y = np.empty_like(x)
    for _ in range(iterations):
        _laplace(x, start, nbr, float(weight), y)
        x, y = y, x
    return _restore(x, faces, pairs, n_phases, target, int(volume_rounds), float(max_step))
