"""Simulation health over time: density error, particles lost, kinetic energy, phase separation.

All functions take plain arrays; :func:`health_table` walks every frame of an H5Part
file and returns one tidy row per (frame, phase).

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

import numpy as np

__all__ = ["density_error", "particles_lost", "keep_inside", "kinetic_energy", "wrong_order_fraction", "phase_mean_heights",
           "health_table"]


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
    """Number of particles outside ``container`` by more than ``tol`` [m] (must be zero)."""
    positions = np.asarray(positions, dtype=np.float64)
    if positions.shape[0] == 0:
        return 0
    return int(np.count_nonzero(~np.asarray(container.contains(positions, tol=tol))))


def keep_inside(frame, container):
    """The frame without its lost particles (outside ``container`` by more than d/2), and their count.

    The pipeline reconstructs surfaces only of particles in the container: a particle that
    leaked out would stretch the sampling grid to wherever it fell. The health table reports
    ``particles_lost`` (by ``container.contains`` alone); here also particles farther than a
    quarter of the container's size beyond its bounding box are dropped (above an open rim).
    """
    from dataclasses import replace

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
    """Mean height of each phase [m], nan for an empty phase."""
    z = np.asarray(z, dtype=np.float64)
    phase = np.asarray(phase)
    return np.array([z[phase == k].mean() if np.any(phase == k) else np.nan for k in range(n_phases)])


def health_table(path, container=None):
    """Health of every frame of an H5Part file, one row per (frame, phase).

    Parameters
    ----------
    path : path-like
        H5Part file written by ``mpfluids simulate``.
    container : object with ``contains(points, tol=)``, optional
        Default: the container of the scene stored in the file.

    Returns
    -------
    pandas.DataFrame with columns frame, time [s], phase, phase_name, n_particles,
    rest_density [kg/m^3], density_error_mean, density_error_max [1], particles_lost, kinetic_energy [J],
    wrong_order_fraction [1], mean_height [m] (the per-frame columns repeat on each phase row).
    """
    import h5py
    import pandas as pd

    from ..io.h5part import frame_count, read_frame

    with h5py.File(path, "r") as f:
        mass = np.atleast_1d(np.asarray(f.attrs["mass"], dtype=np.float64))
        scene_text = f.attrs.get("scene")
    if container is None:
        import yaml

        from ..containers import make_container

        if isinstance(scene_text, bytes):
            scene_text = scene_text.decode()
        container = make_container(yaml.safe_load(scene_text)["container"])
    rows = []
    for k in range(frame_count(path)):
        fr = read_frame(path, k)
        n_ph = fr.n_phases
        if fr.positions.shape[0] == 0:
            errs = {p: (np.nan, np.nan) for p in range(n_ph)}
            lost, ke, wo = 0, 0.0, np.nan
            heights = np.full(n_ph, np.nan)
        else:
            errs = density_error(fr.density, fr.phase, fr.rest_density) if fr.density is not None else \
                {p: (np.nan, np.nan) for p in range(n_ph)}
            lost = particles_lost(fr.positions, container, tol=0.5 * fr.particle_diameter)
            ke = kinetic_energy(fr.velocities, fr.phase, mass) if fr.velocities is not None else np.nan
            wo = wrong_order_fraction(fr.positions[:, 2], fr.phase, fr.rest_density)
            heights = phase_mean_heights(fr.positions[:, 2], fr.phase, n_ph)
        for p in range(n_ph):
            rows.append(dict(frame=k, time=fr.time, phase=p, phase_name=fr.phase_names[p],
                             rest_density=float(fr.rest_density[p]),
                             n_particles=int(np.count_nonzero(fr.phase == p)),
                             density_error_mean=errs[p][0], density_error_max=errs[p][1],
                             particles_lost=lost, kinetic_energy=ke, wrong_order_fraction=wo,
                             mean_height=heights[p]))
    return pd.DataFrame(rows)
