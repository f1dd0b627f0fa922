"""Independent groups of particles: sets too far apart for any kernel to join them.

A frame whose particles span too large a box for one grid (a particle that escaped a
simulator's domain, two splashes metres apart in every axis) is extracted group by group,
each group on a grid of its own (:func:`mpfluids.surface.extract_surfaces`). Two groups are
independent where an empty slab wider than ``min_gap`` lies between them: no neighbour
search (the particle volumes within h, the kernel centres and covariances within 2h) and no
kernel reaches across, so each group's surfaces are those the group alone gives.

The split is the one a k-d tree of empty slabs gives: a set whose grid does not fit (or is
large and mostly empty) is cut at its widest empty slab (over the three axes), and each side
again, until every set fits or has no slab wider than ``min_gap`` left.
"""

from __future__ import annotations

import numpy as np

from ..grid import bounding_box

__all__ = ["independent_groups", "widest_gap", "SPLIT_GAIN"]

#: A grid that fits the budget is still cut where the two grids of the cut hold at most
#: 1 / SPLIT_GAIN of its samples together.
SPLIT_GAIN = 4.0


def widest_gap(coordinates):
    """The widest empty interval between sorted coordinates: ``(width, cut)``.

    Parameters
    ----------
    coordinates : ndarray, shape (n,) [m]

    Returns
    -------
    width : float [m]
        0 for fewer than two distinct values.
    cut : float [m]
        The middle of that interval (every coordinate lies below or above it by width / 2).
    """
    s = np.sort(coordinates)
    if s.shape[0] < 2:
        return 0.0, float(s[0]) if s.shape[0] else 0.0
    gaps = np.diff(s)
    j = int(np.argmax(gaps))
    return float(gaps[j]), float(0.5 * (s[j] + s[j + 1]))


def independent_groups(positions, *, min_gap: float, fits, samples, split_above: float, describe=None) -> list:
    """Split particles into groups that each fit one grid, cut only across empty slabs.

    A set is cut where one grid over it does not fit; or where that grid holds more than
    ``split_above`` samples and the two grids of the cut hold at most ``1 / SPLIT_GAIN`` of
    its samples together (a splash far from the pool: the grid between them is empty, and
    its time and memory are spent for nothing).

    Parameters
    ----------
    positions : ndarray, shape (n, 3) [m]
    min_gap : float [m]
        Narrowest empty slab a cut may run through (positive): wider than every kernel's
        and neighbour search's reach, so that the groups do not interact.
    fits : callable
        ``fits(lower, upper) -> bool``: whether one grid over the box [lower, upper] (the
        particles' corners [m]) fits the memory budget.
    samples : callable
        ``samples(lower, upper) -> float``: the samples of that grid.
    split_above : float
        Samples above which a set is cut where that saves ``SPLIT_GAIN`` times its samples.
    describe : callable, optional
        ``describe(lower, upper) -> str``: why such a box does not fit, for the error.

    Returns
    -------
    list of ndarray of int64
        The particle indices of every group, each ascending; the groups ordered by their
        first particle. One group (all particles) where the whole box fits and is not cut.

    Raises
    ------
    ValueError
        Where a set does not fit and has no empty slab wider than ``min_gap`` to cut it at;
        the message gives its box.
    """
    x = np.asarray(positions, dtype=np.float64)
    if not min_gap > 0:
        raise ValueError(f"min_gap must be positive [m], got {min_gap!r}")
    groups, todo = [], [np.arange(x.shape[0], dtype=np.int64)]
    while todo:
        idx = todo.pop()
        sub = x[idx]
        lower, upper = bounding_box(sub)
        fit = fits(lower, upper)
        size = samples(lower, upper)
        if fit and size <= split_above:
            groups.append(idx)
            continue
        width, axis, cut = 0.0, -1, 0.0
        for a in range(3):
            w, c = widest_gap(sub[:, a])
            if w > width:
                width, axis, cut = w, a, c
        if width <= min_gap:
            if fit:
                groups.append(idx)
                continue
            box = " x ".join(f"[{lo:.4g}, {hi:.4g}]" for lo, hi in zip(lower, upper))
            why = f": {describe(lower, upper)}" if describe is not None else ""
            raise ValueError(f"{idx.shape[0]} particles in the box {box} m have no empty slab wider than "
                             f"{min_gap:.3g} m to split them at, and one grid over them does not fit{why}")
        below = sub[:, axis] < cut
        if fit and SPLIT_GAIN * (samples(*bounding_box(sub[below])) + samples(*bounding_box(sub[~below]))) > size:
            groups.append(idx)
            continue
        todo += [idx[~below], idx[below]]
    groups.sort(key=lambda g: int(g[0]))
    return groups
