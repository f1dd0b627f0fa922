"""Free-surface heights of an implicit function: the topmost zero crossing of each grid column
(the tests' measure of where a flat free surface lies)."""

from __future__ import annotations

import numpy as np

from mpfluids.grid import Grid
from mpfluids.surface import column_crossings

__all__ = ["surface_heights"]


def surface_heights(inside, grid: Grid, *, xy_min, xy_max) -> np.ndarray:
    """Top free-surface height of every grid column whose (x, y) lies in [xy_min, xy_max] [m].

    Parameters
    ----------
    inside : ndarray, shape ``grid.shape``
        Implicit function, positive inside.
    grid : mpfluids.grid.Grid
    xy_min, xy_max : array_like, shape (2,)
        Lateral window [m], away from the fluid's side walls.

    Returns
    -------
    float64 ndarray, shape (columns in the window,)
        [m]; NaN for a column with no inside sample.
    """
    xs, ys = grid.axis(0), grid.axis(1)
    ix = np.nonzero((xs >= xy_min[0]) & (xs <= xy_max[0]))[0]
    iy = np.nonzero((ys >= xy_min[1]) & (ys <= xy_max[1]))[0]
    if ix.size == 0 or iy.size == 0:
        raise ValueError("the lateral window holds no grid column")
    cols = np.asarray(inside)[ix[0]:ix[-1] + 1, iy[0]:iy[-1] + 1, :].reshape(-1, grid.shape[2])
    return column_crossings(cols, grid.axis(2))
