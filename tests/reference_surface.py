"""Test-only references for the surface stage: scikit-image's marching cubes.

:func:`march_skimage` is the reference :func:`mpfluids.surface.march` is tested against.
"""

import numpy as np
from skimage.measure import marching_cubes

from mpfluids.surface import Grid, Mesh


def _border_negative(f) -> bool:
    return bool(all(np.all(np.take(f, [0, -1], axis=a) < 0) for a in range(3)))


def march_skimage(inside: np.ndarray, grid: Grid) -> Mesh:
    """The surface ``inside = 0`` by scikit-image's ``marching_cubes`` (Lewiner): the reference
    :func:`march` is tested against (same geometry; the triangles differ where a cube face is
    ambiguous and in how each cube's polygon is cut into triangles).

    Where the phase touches the grid's border the field is padded by one sample of
    "outside" on every side, so the mesh is closed (watertight) there too.
    """
    inside = np.asarray(inside)
    if inside.shape != grid.shape:
        raise ValueError(f"inside must have the grid's shape {grid.shape}, got {inside.shape}")
    f = np.ascontiguousarray(inside, dtype=np.float32)
    if not np.any(f > 0):
        return Mesh.empty()
    if _border_negative(f) and min(f.shape) >= 2:
        offset = grid.origin
    else:
        f = np.pad(f, 1, mode="constant", constant_values=-1.0)
        offset = grid.origin - grid.spacing  # undo the padding
    # "ascent": values grow towards the inside, which makes skimage's triangles face outwards.
    verts, faces, _, _ = marching_cubes(f, level=0.0, spacing=(grid.spacing,) * 3,
                                        gradient_direction="ascent", allow_degenerate=False)
    verts = verts.astype(np.float64) + offset
    return Mesh(verts, faces.astype(np.int64))
