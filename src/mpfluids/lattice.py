"""Cubic lattices: the one place that places particles on sites ((i, j, k) + 1/2) d.

Used by the initial fluid blocks (:mod:`mpfluids.sph.initial`), the lattice number density
that fixes each phase's mass (:func:`mpfluids.kernels.lattice_number_density`), the wall
volume factor of the boundary, the iso calibration of the surface stage and the tests'
known geometries.
"""

from __future__ import annotations

import numpy as np

__all__ = ["lattice_indices", "lattice_sites", "box_lattice", "site_offsets"]


def lattice_indices(counts, *, start=(0, 0, 0)) -> np.ndarray:
    """All integer sites start + (i, j, k), 0 <= i < counts[0] etc., x slowest.

    Parameters
    ----------
    counts : sequence of 3 int
        Sites along x, y, z, non-negative.
    start : sequence of 3 int, optional, keyword-only
        Index of the first site (default the origin).

    Returns
    -------
    ndarray of int64, shape (counts[0] * counts[1] * counts[2], 3)
    """
    counts = [int(c) for c in counts]
    if len(counts) != 3 or min(counts) < 0:
        raise ValueError(f"counts must be three non-negative integers, got {counts}")
    start = np.asarray(start, dtype=np.int64)
    if start.shape != (3,):
        raise ValueError(f"start must be three integers, got {start.tolist()}")
    g = np.meshgrid(*(np.arange(s, s + c) for s, c in zip(start.tolist(), counts)), indexing="ij")
    return np.column_stack([a.ravel() for a in g]).astype(np.int64)


def lattice_sites(indices, particle_diameter: float, *, anchor=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Positions anchor + (k + 1/2) d of integer sites k.

    Parameters
    ----------
    indices : array_like of int, shape (n, 3)
        Integer sites k.
    particle_diameter : float
        Lattice spacing d [m], positive.
    anchor : array_like of float, shape (3,), optional, keyword-only
        The lattice's origin [m].

    Returns
    -------
    ndarray of float64, shape (n, 3)
        Site centres [m].
    """
    if not particle_diameter > 0:
        raise ValueError(f"particle_diameter must be > 0, got {particle_diameter}")
    return np.asarray(anchor, float) + (np.asarray(indices, float) + 0.5) * float(particle_diameter)


def box_lattice(counts, particle_diameter: float, *, anchor=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Sites of a counts[0] x counts[1] x counts[2] block at anchor + ((i, j, k) + 1/2) d.

    Parameters
    ----------
    counts : sequence of 3 int
        Sites along x, y, z.
    particle_diameter : float
        Lattice spacing d [m], positive.
    anchor : array_like of float, shape (3,), optional, keyword-only
        Lower corner of the block [m]; the sites sit d/2 inside it.

    Returns
    -------
    ndarray of float64, shape (n, 3)
        Site centres [m], x slowest.
    """
    return lattice_sites(lattice_indices(counts), particle_diameter, anchor=anchor)


def site_offsets(reach: int, particle_diameter: float, *, plane: bool = False) -> np.ndarray:
    """Offsets (i, j, k) d of the lattice sites around a site, |i|, |j|, |k| <= reach (itself included).

    Parameters
    ----------
    reach : int
        Sites on each side, non-negative.
    particle_diameter : float
        Lattice spacing d [m], positive.
    plane : bool, optional, keyword-only
        Only the square plane k = 0 (a flat wall).

    Returns
    -------
    ndarray of float64, shape ((2 reach + 1)^3, 3), or ((2 reach + 1)^2, 3) with ``plane``
        Offsets [m], x slowest.
    """
    if int(reach) < 0 or not particle_diameter > 0:
        raise ValueError(f"reach must be >= 0 and particle_diameter > 0, got {reach}, {particle_diameter}")
    w = 2 * int(reach) + 1
    counts, start = ((w, w, 1), (-reach, -reach, 0)) if plane else ((w, w, w), (-reach,) * 3)
    return lattice_indices(counts, start=start) * float(particle_diameter)
