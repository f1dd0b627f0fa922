"""Binary grid morphology the partition method needs: box dilation and connected regions.

Our own rather than ``scipy.ndimage``'s: importing scipy.ndimage costs about 0.5 s of a
4 s one-frame extraction here (scipy's array-API layer, which imports numpy.f2py), more
than both operations take. Both give what scipy gives (``tests/surface/test_surface_morphology.py``
compares them with ``scipy.ndimage.binary_dilation`` and ``scipy.ndimage.label``).
"""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["dilate_box", "label_regions"]


def dilate_box(mask):
    """Binary dilation of a 3-d mask by the 3 x 3 x 3 box (samples outside count as False).

    The box is separable: three one-sample dilations, one per axis.

    Parameters
    ----------
    mask : ndarray bool, shape (n0, n1, n2)

    Returns
    -------
    ndarray bool, shape (n0, n1, n2)
    """
    out = np.array(mask, dtype=bool, copy=True)
    if out.ndim != 3:
        raise ValueError(f"dilate_box: a 3-d mask is needed, got shape {out.shape}")
    for axis in range(3):
        src = out.copy()
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[axis], hi[axis] = slice(None, -1), slice(1, None)
        out[tuple(hi)] |= src[tuple(lo)]
        out[tuple(lo)] |= src[tuple(hi)]
    return out


def label_regions(mask, *, structure):
    """Connected regions of a 3-d mask, numbered 1, 2, ... in the order of their first sample.

    As ``scipy.ndimage.label``: two True samples are connected when their offset is True
    in ``structure`` (centred 3 x 3 x 3, symmetric); the regions are numbered in C order of
    their first sample, 0 is the background.

    Parameters
    ----------
    mask : ndarray bool, shape (n0, n1, n2)
    structure : ndarray bool, shape (3, 3, 3)
        Connectivity; must equal its point reflection (``structure[::-1, ::-1, ::-1]``).

    Returns
    -------
    labels : ndarray int32, shape (n0, n1, n2)
    n_regions : int
    """
    mask = np.ascontiguousarray(mask, dtype=bool)
    st = np.asarray(structure, dtype=bool)
    if mask.ndim != 3:
        raise ValueError(f"label_regions: a 3-d mask is needed, got shape {mask.shape}")
    if st.shape != (3, 3, 3) or not np.array_equal(st, st[::-1, ::-1, ::-1]):
        raise ValueError("label_regions: structure must be a 3 x 3 x 3 boolean array equal to its point reflection")
    if mask.size >= 2**31:
        raise ValueError(f"label_regions: {mask.size} samples, at most 2**31 - 1 (int32 labels)")
    # The offsets before a sample in C order: the first pass looks back along them only.
    back = [tuple(o) for o in (np.argwhere(st) - 1) if tuple(o) < (0, 0, 0)]
    # Along a run of True samples in a row (when (0, 0, -1) connects them), an offset whose
    # neighbour one sample further on is also a back offset was looked at for the sample
    # before: only the others need looking at again (3 of the 7 back offsets of Kuhn's).
    runs = (0, 0, -1) in back
    fresh = np.array([not runs or (o[0], o[1], o[2] + 1) not in back for o in back], dtype=np.bool_)
    labels = np.zeros(mask.shape, dtype=np.int32)
    n = _label(mask, np.array(back, dtype=np.int64).reshape(-1, 3), fresh, runs, labels)
    return labels, int(n)


@nb.njit(cache=True)
def _root(parent, a):
    while parent[a] != a:
        parent[a] = parent[parent[a]]
        a = parent[a]
    return a


@nb.njit(cache=True)
def _label(mask, back, fresh, runs, labels):
    """Two passes: provisional labels with union-find (linked to the lower root), then the
    final numbers in C order of each region's first sample."""
    n0, n1, n2 = mask.shape
    parent = np.empty(1024, dtype=np.int32)
    parent[0] = 0
    count = 0
    for i in range(n0):
        for j in range(n1):
            for k in range(n2):
                if not mask[i, j, k]:
                    continue
                in_run = runs and k > 0 and mask[i, j, k - 1]
                r = _root(parent, labels[i, j, k - 1]) if in_run else 0
                for m in range(back.shape[0]):
                    if in_run and not fresh[m]:
                        continue
                    a, b, c = i + back[m, 0], j + back[m, 1], k + back[m, 2]
                    if a < 0 or b < 0 or c < 0 or a >= n0 or b >= n1 or c >= n2:
                        continue
                    q = labels[a, b, c]
                    if q == 0:
                        continue
                    q = _root(parent, q)
                    if r == 0:
                        r = q
                    elif q < r:
                        parent[r] = q
                        r = q
                    elif r < q:
                        parent[q] = r
                if r == 0:
                    count += 1
                    if count == parent.shape[0]:
                        grown = np.empty(2 * parent.shape[0], dtype=np.int32)
                        grown[:count] = parent[:count]
                        parent = grown
                    parent[count] = count
                    r = count
                labels[i, j, k] = r
    final = np.zeros(count + 1, dtype=np.int32)
    n = 0
    for i in range(n0):
        for j in range(n1):
            for k in range(n2):
                q = labels[i, j, k]
                if q == 0:
                    continue
                r = _root(parent, q)
                if final[r] == 0:
                    n += 1
                    final[r] = n
                labels[i, j, k] = final[r]
    return n
