"""Grid samples re-labelled to the side of the freely smoothed surface they lie on.

A mesh kept to the grid (:class:`~mpfluids.surface.methods.partition.multilabel.GridConstraints`)
cannot self-intersect, but it can only follow the samples' labels: where the colour field's
labels form a terrace one cell high, every vertex stops at the terrace's samples. The freely
smoothed mesh (Laplacian steps and the volume step, vertices unconstrained) has no terrace;
where it has moved past a sample, that sample is on the other side of the smooth surface
and should carry the other label. Changing those labels and contouring again gives a
contour whose grid-kept vertices can reach the smooth surface, while the mesh still
separates exactly the samples' labels (so it still cannot fold).

A change is made by editing the sample's phase values (the contour reads labels from them):
to air, every phase scaled so that F sits just below iso; to phase k, phi_k raised just
above the others and F just above iso. The crossing points on the sample's edges then sit
next to it, where the next smoothing takes them.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ...sparse import SparseField
from ....parallel import GRAIN_ELEMENTS, for_chunks
from .multilabel import edge_geometry, ranks_apply, sorted_ranks

__all__ = ["sample_values", "sample_labels", "swept_samples", "relabelled", "fields_through"]

#: Relative margin by which an edited sample's values pass the level that decides its label.
LABEL_MARGIN = 1e-3


def _locate(phi, samples):
    grid, B = phi[0].grid, phi[0].block
    ijk = np.stack(np.unravel_index(samples, tuple(int(n) for n in grid.shape)), axis=1)
    blk = ijk // B
    return blk, ijk - blk * B


def sample_values(phi, samples):
    """Every phase's value at some grid samples.

    Parameters
    ----------
    phi : list of SparseField
        Per-phase colour fields on one grid with one block size.
    samples : ndarray int64, shape (s,)
        Flat (C-order) sample indices.

    Returns
    -------
    values : ndarray float64, shape (n_phases, s)
    rows : ndarray int64, shape (n_phases, s)
        The stored block holding each value, -1 where the block is constant.
    """
    blk, loc = _locate(phi, samples)
    rows = np.stack([f.index[blk[:, 0], blk[:, 1], blk[:, 2]] for f in phi]).astype(np.int64)
    values = np.stack([f.fill[blk[:, 0], blk[:, 1], blk[:, 2]] for f in phi]).astype(np.float64)
    for q, f in enumerate(phi):
        at = np.flatnonzero(rows[q] >= 0)
        values[q, at] = f.data[rows[q, at], loc[at, 0], loc[at, 1], loc[at, 2]]
    return values, rows


def sample_labels(values, iso: float):
    """Labels as the contouring gives them: air (= n_phases) where F < iso, else the phase of
    largest value (the lowest index on ties)."""
    return np.where(values.sum(axis=0) < iso, values.shape[0], np.argmax(values, axis=0))


@nb.njit(cache=True, nogil=True)
def _past_ends(beg, end, lo, x, start, edge, side):
    """side[v] = -1 where edge point v's position x[v] lies before its edge's start (edge parameter
    t < 0), 1 beyond its end (t > 1), else 0 (and for face and tet points, lo = -1)."""
    for v in range(beg, end):  # of lo.shape[0], in chunks (for_chunks)
        side[v] = 0
        if lo[v] < 0:
            continue
        # (t as einsum("ij,ij->i") sums: the products left to right.)
        num = (x[v, 0] - start[v, 0]) * edge[v, 0] + (x[v, 1] - start[v, 1]) * edge[v, 1] + (
            x[v, 2] - start[v, 2]) * edge[v, 2]
        t = num / (edge[v, 0] * edge[v, 0] + edge[v, 1] * edge[v, 1] + edge[v, 2] * edge[v, 2])
        if t < 0.0:
            side[v] = -1
        elif t > 1.0:
            side[v] = 1


@nb.njit(cache=True)
def _min_by_rank(inv, values, m):
    """np.minimum.at(full(m, inf), inv, values) (a minimum does not depend on the order)."""
    out = np.full(m, np.inf)
    for i in range(inv.shape[0]):
        if values[i] < out[inv[i]]:
            out[inv[i]] = values[i]
    return out


def swept_samples(phi, iso: float, vertex_keys, smoothed, grid):
    """The samples the smoothed surface has moved past, and the label of the side they are now on.

    Parameters
    ----------
    phi : list of SparseField
        The fields that were contoured.
    iso : float
    vertex_keys : ndarray int64, shape (m,)
        Keys of the contour's vertices (:func:`~mpfluids.surface.methods.partition.multilabel.weld`).
    smoothed : ndarray float64, shape (m, 3) [m]
        The same vertices after free smoothing.
    grid : mpfluids.grid.Grid

    Returns
    -------
    samples : ndarray int64, shape (s,) (ascending); labels : ndarray int64, shape (s,)
        Each edge point whose smoothed position lies beyond one end of its edge (measured
        along the edge) proposes that end sample for the other end's label; a sample takes
        a new label where all its proposals agree.
    """
    lo, hi, start, edge = edge_geometry(vertex_keys, grid)
    side = np.empty(lo.shape[0], dtype=np.int8)
    for_chunks(_past_ends, len(lo), lo, np.ascontiguousarray(smoothed, dtype=np.float64), start, edge, side,
               grain=GRAIN_ELEMENTS)
    past_lo, past_hi = side < 0, side > 0
    proposed = np.concatenate([lo[past_lo], hi[past_hi]])
    if proposed.size == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    ends = np.concatenate([hi[past_lo], lo[past_hi]])
    end_labels = sample_labels(sample_values(phi, ends)[0], iso)
    samples, inv = np.unique(proposed, return_inverse=True)
    first = np.full(samples.size, np.iinfo(np.int64).max)
    last = np.full(samples.size, -1)
    np.minimum.at(first, inv, end_labels)
    np.maximum.at(last, inv, end_labels)
    agree = first == last
    return samples[agree], first[agree]


def relabelled(phi, iso: float, samples, labels):
    """Copies of the phase fields whose samples ``samples`` carry ``labels``.

    A sample whose change would need a value inside a constant block (none next to a
    surface: the narrow band stores every block where a label changes) keeps its label.

    Returns
    -------
    fields : list of SparseField (new data arrays; index and fill shared with ``phi``)
    changed : ndarray int64, shape (c,) (ascending)
        The samples whose label changed.
    """
    n_ph = len(phi)
    values, rows = sample_values(phi, samples)
    new = values.copy()
    F = values.sum(axis=0)
    to_air = labels == n_ph
    scale = iso * (1.0 - LABEL_MARGIN) / np.maximum(F, 1e-30)
    new[:, to_air] = values[:, to_air] * scale[to_air]
    for k in range(n_ph):
        m = labels == k
        if not m.any():
            continue
        others = np.delete(values[:, m], k, axis=0)
        second = others.max(axis=0) if others.shape[0] else np.zeros(int(m.sum()))
        v = np.maximum(values[k, m], second * (1.0 + LABEL_MARGIN) + LABEL_MARGIN * iso)
        new[k, m] = v + np.maximum(0.0, iso * (1.0 + LABEL_MARGIN) - v - others.sum(axis=0))
    edit = new != values
    ok = ~(edit & (rows < 0)).any(axis=0)
    _, loc = _locate(phi, samples)
    out = []
    for q, f in enumerate(phi):
        data = f.data.copy()
        m = ok & edit[q]
        data[rows[q, m], loc[m, 0], loc[m, 1], loc[m, 2]] = new[q, m]
        out.append(SparseField(f.grid, f.block, f.index, f.fill, data))
    return out, samples[ok & edit.any(axis=0)]


def fields_through(fields, vertices, vertex_keys, grid) -> list:
    """The implicit functions psi_k edited so that their zeros along every cut edge lie at the
    mesh's vertex there.

    The grid-kept mesh separates exactly the samples' labels, but its vertices sit where the
    smoothing and the volume step put them along their edges, not where psi crosses zero; the
    metrics read psi (gap, overlap, free surface), so psi is made to describe the mesh. Every
    sample at an end of a cut edge gets, for its own label, + its distance along the edge to
    the nearest vertex on its edges, and - that distance for every other phase [m]: the
    linear interpolation of psi_a (and of psi_b = -psi_a) along an edge crosses zero at its
    vertex wherever that vertex is both end samples' nearest (most edges: the median offset
    on a lattice is 0, 90% are within 0.08 cell), else within a fraction of the cell, and a
    third phase stays negative. Other samples keep their values (the same signs: the labels
    do not change).

    Parameters
    ----------
    fields : list of SparseField
        psi_k, positive exactly on the samples labelled k.
    vertices : ndarray float64, shape (m, 3) [m]
        The mesh's vertices, each edge point on its edge.
    vertex_keys : ndarray int64, shape (m,)
        Their keys (:func:`~mpfluids.surface.methods.partition.multilabel.weld`).
    grid : mpfluids.grid.Grid

    Returns
    -------
    list of SparseField (new data arrays; index and fill shared with ``fields``)
    """
    lo, hi, start, edge = edge_geometry(vertex_keys, grid)
    on = np.flatnonzero(lo >= 0)
    if on.size == 0:
        return fields
    length = np.linalg.norm(edge[on], axis=1)
    t = np.einsum("ij,ij->i", np.asarray(vertices, dtype=np.float64)[on] - start[on], edge[on]) / length**2
    ends = np.concatenate([lo[on], hi[on]])
    along = np.concatenate([t * length, (1.0 - t) * length])
    if ranks_apply(ends):
        # np.unique's sorted samples and inverse without its sort (the samples of a grid).
        first, inv = sorted_ranks(ends)
        samples = ends[first]
        dist = _min_by_rank(inv, along, samples.size)
    else:
        samples, inv = np.unique(ends, return_inverse=True)
        dist = np.full(samples.size, np.inf)
        np.minimum.at(dist, inv, along)
    values, rows = sample_values(fields, samples)
    n_ph = len(fields)
    label = np.where((values > 0).any(axis=0), np.argmax(values, axis=0), n_ph)
    new = np.broadcast_to(-dist, values.shape).copy()
    own = np.flatnonzero(label < n_ph)
    new[label[own], own] = dist[own]
    _, loc = _locate(fields, samples)
    out = []
    for q, f in enumerate(fields):
        data = f.data.copy()
        m = rows[q] >= 0
        data[rows[q, m], loc[m, 0], loc[m, 1], loc[m, 2]] = new[q, m]
        out.append(SparseField(f.grid, f.block, f.index, f.fill, data))
    return out
