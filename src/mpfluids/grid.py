"""The shared sampling grid of the surface stage.

Every per-phase field of one extraction lives on one :class:`Grid`, so that fields of
different phases (and of different methods on the same particles) compare cell by
cell. Sample ``[i, j, k]`` sits at ``origin + (i, j, k) * spacing`` (x, y, z); fields are
C-ordered float32 arrays of shape ``shape``, so an x-slab ``field[i]`` is contiguous.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Grid", "bounding_box"]


def bounding_box(points):
    """Lower and upper corner of the axis-aligned box of a point set.

    Column by column: numpy's ``points.min(axis=0)`` on an (n, 3) array runs its inner
    loop over the 3 coordinates and is about 10x slower (20 ms at 256k points), and the
    surface stage asks for several boxes per frame.

    Parameters
    ----------
    points : ndarray, shape (n, 3), n >= 1
        Points [m].

    Returns
    -------
    lower, upper : ndarray of float64, shape (3,)
    """
    return (np.array([points[:, k].min() for k in range(3)], dtype=np.float64),
            np.array([points[:, k].max() for k in range(3)], dtype=np.float64))


@dataclass(frozen=True)
class Grid:
    """Regular sampling grid.

    Attributes
    ----------
    origin : ndarray, shape (3,), float64
        World position of sample [0, 0, 0] [m].
    spacing : float
        Distance between neighbouring samples along every axis [m].
    shape : tuple of 3 int
        Number of samples along x, y, z.
    """

    origin: np.ndarray
    spacing: float
    shape: tuple

    def __post_init__(self):
        origin = np.asarray(self.origin, dtype=np.float64).reshape(3)
        object.__setattr__(self, "origin", origin)
        object.__setattr__(self, "shape", tuple(int(s) for s in self.shape))
        if not self.spacing > 0:
            raise ValueError(f"spacing must be positive [m], got {self.spacing!r}")
        if len(self.shape) != 3 or min(self.shape) < 1:
            raise ValueError(f"shape must be 3 positive ints, got {self.shape!r}")

    @classmethod
    def covering(cls, lower, upper, spacing: float, margin: float) -> "Grid":
        """Grid whose samples cover the box [lower - margin, upper + margin].

        Parameters
        ----------
        lower, upper : array_like, shape (3,)
            Corners of the fluid's bounding box [m].
        spacing : float
            Sample spacing (marching-cubes cell size) [m], positive.
        margin : float
            Extra distance on every side [m], non-negative; one kernel support, so that
            every non-zero field value lies on the grid.

        Returns
        -------
        Grid
            Origin snapped to a multiple of ``spacing``.
        """
        if not spacing > 0:
            raise ValueError(f"spacing (cell_size) must be positive [m], got {spacing!r}")
        if not margin >= 0:
            raise ValueError(f"margin must be non-negative [m], got {margin!r}")
        lower = np.asarray(lower, dtype=np.float64) - margin
        upper = np.asarray(upper, dtype=np.float64) + margin
        # Snap the origin to a multiple of the spacing: grids of the same spacing over
        # different particle sets then share their samples.
        origin = np.floor(lower / spacing) * spacing
        shape = np.floor((upper - origin) / spacing).astype(np.int64) + 2
        return cls(origin=origin, spacing=float(spacing), shape=tuple(int(s) for s in shape))

    @property
    def n_cells(self) -> int:
        """Number of samples."""
        return int(math.prod(self.shape))

    @property
    def cell_volume(self) -> float:
        """Volume one sample stands for [m^3]."""
        return self.spacing ** 3

    @property
    def upper(self) -> np.ndarray:
        """World position of the last sample [m]."""
        return self.origin + (np.asarray(self.shape) - 1) * self.spacing

    def axis(self, a: int) -> np.ndarray:
        """Sample coordinates along axis ``a`` (0 = x, 1 = y, 2 = z) [m], float64."""
        return self.origin[a] + np.arange(self.shape[a]) * self.spacing

    def points(self) -> np.ndarray:
        """All sample positions, shape (nx, ny, nz, 3) [m]; for tests on small grids."""
        return np.stack(np.meshgrid(self.axis(0), self.axis(1), self.axis(2), indexing="ij"), axis=-1)

    def zeros(self) -> np.ndarray:
        """A zero float32 field on this grid."""
        return np.zeros(self.shape, dtype=np.float32)
