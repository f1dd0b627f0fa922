"""Grid fields of one extraction (``fields.npz``) and atomic writes for the pipeline.

``fields.npz`` holds ``inside`` (n_phases, nx, ny, nz) float32 (positive inside each
phase), the grid (``origin`` [m], ``spacing`` [m], ``shape``) and ``method``.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from pathlib import Path

import numpy as np

__all__ = ["save_fields", "load_fields", "atomic_dir", "atomic_file"]


def save_fields(path, inside, grid, *, method: str, time: float = 0.0) -> Path:
    """Write the per-phase implicit functions and their grid (compressed)."""
    path = Path(path)
    np.savez_compressed(path, inside=np.asarray(inside, dtype=np.float32), origin=grid.origin,
                        spacing=np.float64(grid.spacing), shape=np.asarray(grid.shape, dtype=np.int64),
                        method=np.str_(method), time=np.float64(time))
    return path


def load_fields(path):
    """Read ``fields.npz``: returns (inside, grid, meta dict with method and time)."""
    from ..grid import Grid

    with np.load(path) as z:
        grid = Grid(z["origin"], float(z["spacing"]), tuple(int(s) for s in z["shape"]))
        return z["inside"], grid, dict(method=str(z["method"]), time=float(z["time"]))


@contextlib.contextmanager
def atomic_dir(final):
    """Yield a temporary sibling directory; rename it to ``final`` when the block succeeds.

    A reader never sees a half-written ``final``: it appears complete or not at all.
    """
    final = Path(final)
    tmp = final.with_name(final.name + ".part")
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if final.exists():
        shutil.rmtree(final)
    os.replace(tmp, final)


@contextlib.contextmanager
def atomic_file(final):
    """Yield a temporary sibling path (same suffix); rename it to ``final`` when the block succeeds."""
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.with_name(f".{final.stem}.part{final.suffix}")
    try:
        yield tmp
    except BaseException:
        if tmp.exists():
            tmp.unlink()
        raise
    os.replace(tmp, final)
