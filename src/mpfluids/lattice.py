"""Cubic lattices: the one place that places particles on sites ((i, j, k) + 1/2) d.

Used by the initial fluid blocks (:mod:`mpfluids.sph.initial`), the lattice number density
that fixes each phase's mass (:func:`mpfluids.kernels.lattice_number_density`), the iso
calibration of the surface stage and the tests' known geometries.
"""

from __future__ import annotations

import numpy as np

__all__ = ["lattice_indices", "lattice_sites", "box_lattice"]


def lattice_indices(counts) -> np.ndarray:
    """All integer sites (i, j, k), 0 <= i < counts[0] etc., x slowest, shape (n, 3), int64."""
    counts = [int(c) for c in counts]
    if len(counts) != 3 or min(counts) < 0:
        raise ValueError(f"counts must be three non-negative integers, got {counts}")
    g = np.meshgrid(*(np.arange(c) for c in counts), indexing="ij")
    return np.column_stack([a.ravel() for a in g]).astype(np.int64)


def lattice_sites(indices, particle_diameter: float, *, anchor=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Positions anchor + (k + 1/2) d [m] of integer sites ``indices`` (n, 3); shape (n, 3), float64."""
    if particle_diameter <= 0:
        raise ValueError(f"particle_diameter must be > 0, got {particle_diameter}")
    return np.asarray(anchor, float) + (np.asarray(indices, float) + 0.5) * float(particle_diameter)


def box_lattice(counts, particle_diameter: float, *, anchor=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Sites of a counts[0] x counts[1] x counts[2] block at anchor + ((i, j, k) + 1/2) d [m], shape (n, 3)."""
    return lattice_sites(lattice_indices(counts), particle_diameter, anchor=anchor)
