"""Grid fields of one extraction (``fields.npz``).

``fields.npz`` holds ``inside`` (n_phases, nx, ny, nz) float32 (positive inside each
phase), the grid (``origin`` [m], ``spacing`` [m], ``shape``) and ``method``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..grid import Grid

__all__ = ["save_fields", "load_fields"]


def save_fields(path, inside, grid, *, method: str, time: float = 0.0) -> Path:
    """Write the per-phase implicit functions and their grid (compressed ``.npz``).

    Parameters
    ----------
    path : str or Path
    inside : array_like of float, shape (n_phases, nx, ny, nz)
        Positive inside each phase; stored as float32.
    grid : Grid
    method : str, keyword-only
        The extraction method's name.
    time : float, optional, keyword-only
        Frame time [s].

    Returns
    -------
    Path
    """
    path = Path(path)
    np.savez_compressed(path, inside=np.asarray(inside, dtype=np.float32), origin=grid.origin,
                        spacing=np.float64(grid.spacing), shape=np.asarray(grid.shape, dtype=np.int64),
                        method=np.str_(method), time=np.float64(time))
    return path


def load_fields(path):
    """Read a file of :func:`save_fields`.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    inside : ndarray of float32, shape (n_phases, nx, ny, nz)
    grid : Grid
    meta : dict
        ``method`` (str) and ``time`` (float, [s]).
    """
    with np.load(path) as z:
        grid = Grid(z["origin"], float(z["spacing"]), tuple(int(s) for s in z["shape"]))
        return z["inside"], grid, dict(method=str(z["method"]), time=float(z["time"]))


