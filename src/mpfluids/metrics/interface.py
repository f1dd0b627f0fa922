"""Topmost zero crossings of an implicit function along z: free-surface heights.

Kept here until the surface stage exports :func:`column_crossings` (its calibration uses
it); then :mod:`mpfluids.metrics.defects` imports it from :mod:`mpfluids.surface`.
"""

from __future__ import annotations

import numpy as np

from ..grid import Grid

__all__ = ["column_crossings", "surface_heights"]


def column_crossings(columns, z) -> np.ndarray:
    """Height of the topmost zero crossing of each column of an implicit function [m].

    Parameters
    ----------
    columns : ndarray, shape (m, nz)
        Implicit function along z, positive inside.
    z : ndarray, shape (nz,)
        Sample heights [m].

    Returns
    -------
    ndarray, shape (m,): linear interpolation between the topmost inside sample and the
    one above it, as marching cubes places its vertices; NaN for columns with no inside sample.
    """
    columns = np.asarray(columns, dtype=np.float64)
    inside = columns > 0
    has = inside.any(axis=1)
    nz = columns.shape[1]
    top = nz - 1 - np.argmax(inside[:, ::-1], axis=1)
    above = np.minimum(top + 1, nz - 1)
    r = np.arange(columns.shape[0])
    f0, f1 = columns[r, top], columns[r, above]
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(above > top, f0 / (f0 - f1), 0.0)
    out = z[top] + t * (z[above] - z[top])
    return np.where(has, out, np.nan)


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
