"""Simulation health over time: density error, particles lost, kinetic energy, phase separation.

All functions take arrays (or one frame); :func:`frame_health` gives the rows of one
frame, which :func:`mpfluids.pipeline.measure.health_table` collects over a file.

Phase-separation measure
------------------------
For every pair of particles (i, j) of different phases with rho0_i > rho0_j, the pair is
*ordered wrongly* when the heavier particle lies above the lighter one (z_i > z_j). The
measure is the fraction of wrongly ordered pairs among all such pairs:

- 0 for fluids layered by density (heaviest at the bottom),
- 1 for the fully reversed stacking,
- about 0.5 for a random mixture (or side-by-side columns at the same heights).

It is computed exactly in O(n log n) by sorting heights (no pair loop).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

__all__ = ["density_error", "particles_lost", "drop_lost_particles", "kinetic_energy", "wrong_order_fraction", "phase_mean_heights",
           "frame_health"]


def density_error(density, phase, rest_density) -> dict:
    """Mean and max of rho/rho0 - 1 per phase.

    Parameters
    ----------
    density : array_like, shape (n,)
        Particle densities [kg/m^3].
    phase : array_like of int, shape (n,)
    rest_density : array_like, shape (n_phases,) [kg/m^3]

    Returns
    -------
    dict phase index -> (mean, max) [dimensionless]; (nan, nan) for a phase without particles.
    """
    density = np.asarray(density, dtype=np.float64)
    phase = np.asarray(phase)
    rest = np.atleast_1d(np.asarray(rest_density, dtype=np.float64))
    if density.shape != phase.shape:
        raise ValueError(f"density and phase must have the same shape, got {density.shape} and {phase.shape}")
    out = {}
    for k in range(rest.shape[0]):
        e = density[phase == k] / rest[k] - 1.0
        out[k] = (float(e.mean()), float(e.max())) if e.size else (float("nan"), float("nan"))
    return out


def particles_lost(positions, container, *, tol: float) -> int:
    """Number of particles outside ``container`` by more than ``tol`` [m] (must be zero).

    Parameters
    ----------
    positions : array_like, shape (n, 3)
        [m].
    container : object with ``contains(points, tol=)``
    tol : float
        [m].

    Returns
    -------
    int
    """
    positions = np.asarray(positions, dtype=np.float64)
    if positions.shape[0] == 0:
        return 0
    return int(np.count_nonzero(~np.asarray(container.contains(positions, tol=tol))))


def drop_lost_particles(frame, container):
    """The frame without its lost particles (outside ``container`` by more than d/2), and their count.

    Parameters
    ----------
    frame : mpfluids.io.h5part.ParticleFrame
    container : object with ``contains(points, tol=)`` and ``bounds()``

    Returns
    -------
    frame : ParticleFrame
        The same frame when nothing is lost, else a copy with the kept particles only.
    n_lost : int

    The pipeline reconstructs surfaces only of particles in the container: a particle that
    leaked out would stretch the sampling grid to wherever it fell. The health table reports
    ``particles_lost`` (by ``container.contains`` alone); here also particles farther than a
    quarter of the container's size beyond its bounding box are dropped (above an open rim).
    """
    if frame.positions.shape[0] == 0:
        return frame, 0
    keep = np.asarray(container.contains(frame.positions, tol=0.5 * frame.particle_diameter))
    # An open container counts everything above its rim as inside; keep only what lies
    # within its bounding box grown by a quarter of its size (the pour's emitter included).
    lo, hi = (np.asarray(b, dtype=np.float64) for b in container.bounds())
    grow = 0.25 * (hi - lo)
    keep &= np.all((frame.positions >= lo - grow) & (frame.positions <= hi + grow), axis=1)
    n_lost = int(np.count_nonzero(~keep))
    if n_lost == 0:
        return frame, 0
    sub = {name: (getattr(frame, name)[keep] if getattr(frame, name) is not None else None)
           for name in ("positions", "phase", "velocities", "density", "pressure", "ids")}
    return replace(frame, **sub), n_lost


def kinetic_energy(velocities, phase, mass) -> float:
    """Total kinetic energy 1/2 sum m_k |v|^2 [J].

    Parameters
    ----------
    velocities : array_like, shape (n, 3) [m/s]
    phase : array_like of int, shape (n,)
    mass : array_like, shape (n_phases,)
        Particle mass of each phase [kg].

    Returns
    -------
    float
        [J].
    """
    v = np.asarray(velocities, dtype=np.float64)
    m = np.atleast_1d(np.asarray(mass, dtype=np.float64))[np.asarray(phase)]
    return float(0.5 * np.sum(m * np.einsum("ij,ij->i", v, v)))


def wrong_order_fraction(z, phase, rest_density) -> float:
    """Fraction of (heavier, lighter) particle pairs in which the heavier one lies higher.

    Parameters
    ----------
    z : array_like, shape (n,)
        Heights [m].
    phase : array_like of int, shape (n,)
    rest_density : array_like, shape (n_phases,) [kg/m^3]

    Returns
    -------
    float in [0, 1]: 0 layered by density, 1 reversed; nan when fewer than two phases
    with distinct rest densities have particles. Ties in z count one half.
    """
    z = np.asarray(z, dtype=np.float64)
    phase = np.asarray(phase)
    rest = np.atleast_1d(np.asarray(rest_density, dtype=np.float64))
    wrong = 0.0
    total = 0.0
    heights = {k: np.sort(z[phase == k]) for k in range(rest.shape[0])}
    for a in range(rest.shape[0]):
        for b in range(rest.shape[0]):
            if not rest[a] > rest[b]:
                continue
            za, zb = heights[a], heights[b]
            if za.size == 0 or zb.size == 0:
                continue
            # pairs with z_a > z_b: for each heavy particle, the light ones strictly below it
            below = np.searchsorted(zb, za, side="left").astype(np.float64)
            below_eq = np.searchsorted(zb, za, side="right").astype(np.float64)
            wrong += float(np.sum(below + 0.5 * (below_eq - below)))
            total += float(za.size) * float(zb.size)
    return wrong / total if total > 0 else float("nan")


def phase_mean_heights(z, phase, n_phases: int) -> np.ndarray:
    """Mean height of each phase [m], nan for an empty phase.

    Parameters
    ----------
    z : array_like, shape (n,)
        Heights [m].
    phase : array_like of int, shape (n,)
    n_phases : int

    Returns
    -------
    float64 ndarray, shape (n_phases,)
    """
    z = np.asarray(z, dtype=np.float64)
    phase = np.asarray(phase)
    return np.array([z[phase == k].mean() if np.any(phase == k) else np.nan for k in range(n_phases)])


def frame_health(frame, container, mass) -> list:
    """Health rows of one frame, one per phase.

    Parameters
    ----------
    frame : mpfluids.io.h5part.ParticleFrame
        Positions (n, 3) [m], phase (n,), velocities (n, 3) [m/s] and density (n,)
        [kg/m^3] (either may be None), rest_density (n_phases,) [kg/m^3].
    container : object with ``contains(points, tol=)``
        The scene's container.
    mass : array_like, shape (n_phases,)
        Particle mass of each phase [kg].

    Returns
    -------
    list of dict
        Keys time [s], phase, phase_name, rest_density [kg/m^3], n_particles,
        density_error_mean, density_error_max [1], particles_lost, kinetic_energy [J],
        wrong_order_fraction [1], mean_height [m] (the per-frame values repeat on each phase row).
    """
    n_ph = frame.n_phases
    nan2 = {p: (np.nan, np.nan) for p in range(n_ph)}
    if frame.positions.shape[0] == 0:
        errs, lost, ke, wo = nan2, 0, 0.0, np.nan
        heights = np.full(n_ph, np.nan)
    else:
        errs = density_error(frame.density, frame.phase, frame.rest_density) if frame.density is not None else nan2
        lost = particles_lost(frame.positions, container, tol=0.5 * frame.particle_diameter)
        ke = kinetic_energy(frame.velocities, frame.phase, mass) if frame.velocities is not None else np.nan
        wo = wrong_order_fraction(frame.positions[:, 2], frame.phase, frame.rest_density)
        heights = phase_mean_heights(frame.positions[:, 2], frame.phase, n_ph)
    return [dict(time=frame.time, phase=p, phase_name=frame.phase_names[p], rest_density=float(frame.rest_density[p]),
                 n_particles=int(np.count_nonzero(frame.phase == p)), density_error_mean=errs[p][0],
                 density_error_max=errs[p][1], particles_lost=lost, kinetic_energy=ke, wrong_order_fraction=wo,
                 mean_height=heights[p]) for p in range(n_ph)]
