"""Initial fluid particles: the fluid blocks cut from one cubic lattice of spacing d.

All blocks of a scene share one lattice, anchored so that the first block's sites lie d/2
inside its lower faces; a site belongs to the first block that contains its centre (boxes
and heights as half-open intervals, so blocks sharing a face split its sites). Stacked or
adjoining blocks therefore continue each other's lattice without a seam even when their
extents are not multiples of d (a scaled scene): one block per phase centred on its own
would leave a void of up to one spacing at every shared face. A cylindrical block keeps
its sites d/2 inside its curved face; every site is at least d/2 inside the container
(the Akinci boundary particles sit d/2 outside it).
"""

from __future__ import annotations

import numpy as np

from ..lattice import lattice_indices, lattice_sites
from ..scene import Scene

__all__ = ["lattice_block", "fluid_particles"]

_EPS = 1e-9  # relative: a site this close to a face counts as on its far side


def _block_bounds(block: dict):
    """Lower and upper corner of a block's bounding box [m]."""
    if block["shape"] == "box":
        return np.asarray(block["min"], float), np.asarray(block["max"], float)
    c, r = np.asarray(block["center"], float), float(block["radius"])
    z0 = float(block["bottom"])
    return np.array([c[0] - r, c[1] - r, z0]), np.array([c[0] + r, c[1] + r, z0 + float(block["height"])])


def _block_sites(block: dict, d: float, anchor: np.ndarray):
    """Integer lattice indices (n, 3) and positions (n, 3) of one block's sites.

    Site k sits at anchor + (k + 1/2) d; it is in the block when lo <= site < hi.
    """
    lo, hi = _block_bounds(block)
    k_lo = np.ceil((lo - anchor) / d - 0.5 - _EPS).astype(np.int64)
    k_hi = np.ceil((hi - anchor) / d - 0.5 - _EPS).astype(np.int64)  # exclusive
    k = lattice_indices(np.maximum(k_hi - k_lo, 0), start=k_lo)
    x = lattice_sites(k, d, anchor=anchor)
    if block["shape"] != "box":
        c, r = np.asarray(block["center"], float), float(block["radius"])
        keep = np.hypot(x[:, 0] - c[0], x[:, 1] - c[1]) <= r - 0.5 * d + _EPS * d
        k, x = k[keep], x[keep]
    return k, x


def lattice_block(block: dict, particle_diameter: float, *, anchor=None) -> np.ndarray:
    """Lattice sites of one fluid block.

    Parameters
    ----------
    block : dict
        A validated ``fluid`` mapping (box: ``min``, ``max``; cylinder: ``center``,
        ``radius``, ``bottom``, ``height``).
    particle_diameter : float
        Lattice spacing d [m].
    anchor : array_like of float, shape (3,), optional, keyword-only
        The lattice's origin [m], sites at anchor + (k + 1/2) d; by default the block's own
        lower corner, so a block whose extent is a multiple of d gets its sites d/2
        inside every face.

    Returns
    -------
    ndarray of float64, shape (n, 3)
        Site centres [m], x slowest.
    """
    d = float(particle_diameter)
    if not d > 0:
        raise ValueError(f"particle_diameter must be positive, got {particle_diameter!r}")
    anchor = _block_bounds(block)[0] if anchor is None else np.asarray(anchor, float)
    return _block_sites(block, d, anchor)[1]


def fluid_particles(scene: Scene):
    """Initial particles of all fluid blocks, jittered by the scene's seed.

    Blocks are cut from one lattice (see the module docstring); where blocks overlap, the
    earlier block keeps the site.

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    positions : ndarray of float64, shape (n, 3)
        [m].
    phase : ndarray of int32, shape (n,)
        Phase index of each particle.
    """
    d = scene.particle_diameter
    if not scene.fluid:
        return np.zeros((0, 3)), np.zeros(0, dtype=np.int32)
    anchor = _block_bounds(scene.fluid[0])[0]
    keys, pos, phase = [], [], []
    for block in scene.fluid:
        k, p = _block_sites(block, d, anchor)
        keys.append(k)
        pos.append(p)
        phase.append(np.full(len(p), block["phase_index"], dtype=np.int32))
    k = np.concatenate(keys)
    x = np.concatenate(pos)
    ph = np.concatenate(phase)
    _, first = np.unique(k, axis=0, return_index=True)
    first.sort()  # block order, then each block's own order
    x, ph = x[first], ph[first]
    inside = scene.container.contains(x, tol=-0.5 * d * (1.0 - 1e-6))
    x, ph = x[inside], ph[inside]
    if scene.jitter > 0:
        rng = np.random.default_rng(scene.seed)
        x = x + rng.uniform(-scene.jitter * d, scene.jitter * d, size=x.shape)
    return x, ph
