"""The particle arrays every stage takes, checked in one place.

:func:`check_particle_arrays` is the one check of positions, phases and rest densities;
the simulation (:mod:`mpfluids.sph`) and the extraction
(:func:`mpfluids.surface.colour_field.check_particles`) add what only they need.
"""

from __future__ import annotations

import numpy as np

__all__ = ["check_particle_arrays"]


def check_particle_arrays(positions, phase, rest_density, *, allow_empty: bool = True):
    """Positions, phases and rest densities, validated and converted.

    Parameters
    ----------
    positions : array_like, shape (n, 3)
        Particle positions [m], finite.
    phase : array_like of int, shape (n,)
        Phase of each particle, in ``0 .. len(rest_density) - 1``.
    rest_density : array_like, shape (n_phases,)
        Rest density of each phase [kg/m^3], positive, n_phases >= 1.
    allow_empty : bool
        Accept n = 0 (default); False refuses it.

    Returns
    -------
    x : ndarray float64, shape (n, 3); phase : ndarray int64, shape (n,);
    rest_density : ndarray float64, shape (n_phases,)

    Raises
    ------
    ValueError
        Naming the array and what it must be.
    """
    x = np.ascontiguousarray(positions, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3 or (x.shape[0] == 0 and not allow_empty):
        need = "n >= 0" if allow_empty else "n >= 1"
        raise ValueError(f"positions must have shape (n, 3) with {need}, got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("positions must be finite")
    rest = np.atleast_1d(np.asarray(rest_density, dtype=np.float64))
    if rest.ndim != 1 or rest.size == 0 or not np.all(rest > 0):
        raise ValueError(f"rest_density must list one positive density per phase [kg/m^3], got {rest.tolist()}")
    ph = np.asarray(phase)
    if ph.shape != (x.shape[0],) or not (np.issubdtype(ph.dtype, np.integer) or ph.size == 0):
        raise ValueError(f"phase must be an integer array of shape ({x.shape[0]},), got {ph.dtype} {ph.shape}")
    if ph.size and (ph.min() < 0 or ph.max() >= rest.size):
        raise ValueError(f"phase values must lie in [0, {rest.size - 1}] (one per rest_density), "
                         f"got [{ph.min()}, {ph.max()}]")
    return x, np.ascontiguousarray(ph, dtype=np.int64), rest
