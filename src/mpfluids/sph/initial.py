"""Initial fluid particles: blocks filled on a cubic lattice of spacing d."""

from __future__ import annotations

import numpy as np

from ..scene import Scene

__all__ = ["lattice_block", "fluid_particles"]


def _axis_sites(lo: float, hi: float, d: float) -> np.ndarray:
    # Sites d/2 inside both faces; a block whose extent is not a multiple of d is
    # centred so the leftover is shared by both faces.
    n = int(np.floor((hi - lo) / d + 1e-6))
    start = lo + 0.5 * (hi - lo - n * d) + 0.5 * d
    return start + d * np.arange(n)


def lattice_block(block: dict, d: float) -> np.ndarray:
    """Lattice sites (n, 3) [m] of one fluid block (a validated ``fluid`` mapping)."""
    if block["shape"] == "box":
        lo, hi = np.asarray(block["min"], float), np.asarray(block["max"], float)
        axes = [_axis_sites(lo[k], hi[k], d) for k in range(3)]
        g = np.meshgrid(*axes, indexing="ij")
        return np.column_stack([a.ravel() for a in g])
    c, r = np.asarray(block["center"], float), float(block["radius"])
    z0, H = float(block["bottom"]), float(block["height"])
    ax = _axis_sites(-r, r, d)
    gx, gy, gz = np.meshgrid(c[0] + ax, c[1] + ax, _axis_sites(z0, z0 + H, d), indexing="ij")
    keep = np.hypot(gx - c[0], gy - c[1]) <= r - 0.5 * d + 1e-9 * d
    return np.column_stack([gx[keep], gy[keep], gz[keep]])


def fluid_particles(scene: Scene):
    """Positions (n, 3) [m] and phase indices (n,) of all fluid blocks, jittered by the scene's seed.

    Overlapping blocks keep the site of the earlier block.
    """
    d = scene.particle_diameter
    pos, phase = [], []
    for block in scene.fluid:
        p = lattice_block(block, d)
        pos.append(p)
        phase.append(np.full(len(p), block["phase_index"], dtype=np.int32))
    if not pos:
        return np.zeros((0, 3)), np.zeros(0, dtype=np.int32)
    x = np.concatenate(pos)
    ph = np.concatenate(phase)
    # Drop sites that repeat an earlier block's site (blocks may share a face).
    key = np.round(x / (0.5 * d)).astype(np.int64)
    _, first = np.unique(key, axis=0, return_index=True)
    first.sort()
    x, ph = x[first], ph[first]
    if scene.jitter > 0:
        rng = np.random.default_rng(scene.seed)
        x = x + rng.uniform(-scene.jitter * d, scene.jitter * d, size=x.shape)
    return x, ph
