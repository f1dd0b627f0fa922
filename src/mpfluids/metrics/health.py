"""Simulation health over time: density error, particles lost, kinetic energy, phase separation, spray.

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

It is computed exactly in O(n log n) by sorting heights (no pair loop). Below
:data:`LAYERED_WRONG_ORDER` the phases count as layered; :func:`settle_time` is when a run
gets there for good.

Spray
-----
A particle with fewer than :data:`SPRAY_NEIGHBOURS` fluid neighbours (any phase, itself
not counted) closer than the support radius h is *spray*: far too few for a kernel sum
(a particle inside a lattice at h = 2 d has 26), so it becomes a blob of its own in a
reconstructed surface. The spray fraction of a frame is their share of all particles.
It is judged after the first impact (:func:`first_impact_time`): before it, a column at
rest has none. A poured jet thins out along its fall (once it falls twice as fast as it
left the emitter, its layers lie farther apart than h = 2 d and its particles count as
spray), hence also after the inflow ends (:func:`inflow_end_time`).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numba as nb
import numpy as np

from ..neighbours import CellGrid, assign_cells, counting_sort, neighbour_row, offset, point_cell, row_count
from ..parallel import GRAIN_PARTICLES, for_chunks

__all__ = ["SPRAY_NEIGHBOURS", "density_error", "particles_lost", "drop_lost_particles", "kinetic_energy",
           "wrong_order_fraction", "phase_mean_heights", "neighbour_counts", "spray_fraction", "frame_health",
           "LAYERED_WRONG_ORDER", "settle_time", "first_impact_time", "inflow_end_time", "ABOVE_SURFACE_D",
           "fill_level", "flat_interfaces"]

#: A particle with fewer fluid neighbours than this within h is spray (see the module docstring).
SPRAY_NEIGHBOURS = 10

#: Wrong-order fraction below which the phases count as layered by density.
LAYERED_WRONG_ORDER = 0.10

#: A particle higher than this many particle diameters above the fill level (:func:`fill_level`)
#: is counted in ``above_surface`` (issue 24: a calm drink has none; its top layer lies within d/2).
ABOVE_SURFACE_D = 2.0


def density_error(density, phase, rest_density) -> dict:
    """Mean, max and 99th percentile of rho/rho0 - 1 per phase.

    Parameters
    ----------
    density : array_like, shape (n,)
        Particle densities [kg/m^3].
    phase : array_like of int, shape (n,)
    rest_density : array_like, shape (n_phases,) [kg/m^3]

    Returns
    -------
    dict phase index -> (mean, max, p99) [dimensionless]; nan for a phase without particles. The
    99th percentile is the compression that all but the most compressed 1% stay below.
    """
    density = np.asarray(density, dtype=np.float64)
    phase = np.asarray(phase)
    rest = np.atleast_1d(np.asarray(rest_density, dtype=np.float64))
    if density.shape != phase.shape:
        raise ValueError(f"density and phase must have the same shape, got {density.shape} and {phase.shape}")
    out = {}
    for k in range(rest.shape[0]):
        e = density[phase == k] / rest[k] - 1.0
        out[k] = (float(e.mean()), float(e.max()), float(np.percentile(e, 99.0))) if e.size else (float("nan"),) * 3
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
    frame : mpfluids.io.frame.ParticleFrame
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


def fill_level(volume, container, *, tol: float = 1e-9) -> float:
    """Height [m] up to which ``volume`` fills the container: the free surface of that fluid at rest.

    Parameters
    ----------
    volume : float
        Fluid volume [m^3], >= 0 (n d^3 for n particles of diameter d).
    container : object with ``bounds()`` and ``volume_below(z)`` (monotone in z)
    tol : float, optional, keyword-only
        Bisection tolerance [m].

    Returns
    -------
    float
        [m]; the container's floor for no volume, nan if it cannot hold the volume (a closed
        container filled beyond its lid).
    """
    def below(z):
        return float(container.volume_below(np.array([z]))[0])

    lo, hi = (float(np.asarray(c)[2]) for c in container.bounds())
    if not volume > 0:
        return lo
    if below(hi) < volume:
        # an open top goes on up (volume_below keeps growing); a closed one is full
        if not below(hi + 1.0) - below(hi) > 0:
            return float("nan")
        while below(hi) < volume:
            hi += max(hi - lo, 1.0)
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if below(mid) < volume:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def flat_interfaces(z, phase, rest_density) -> list:
    """The interfaces of the layered state: each pair of phases adjacent in density, and its height.

    Phases with particles are ordered by rest density, heaviest first; consecutive ones meet
    in the layering. The height of the interface between phase a and the next lighter b is
    where the fluid's particles, sorted by height, have passed all of a's and the heavier
    phases' (the mid-point of the two particles there): the level a flat interface would have
    with the same particles below it (for equal particle volumes, the same volume below).

    Parameters
    ----------
    z, phase, rest_density : array_like, shapes (n,), (n,), (n_phases,)
        Heights [m], phase indices, rest densities [kg/m^3], as :func:`wrong_order_fraction`.

    Returns
    -------
    list of (a, b, height)
        a heavier than b (phase indices), height [m]; bottom to top.
    """
    z = np.sort(np.asarray(z, dtype=np.float64))
    phase = np.asarray(phase)
    rest = np.atleast_1d(np.asarray(rest_density, dtype=np.float64))
    if z.shape != phase.shape:
        raise ValueError(f"z and phase must have the same shape, got {z.shape} and {phase.shape}")
    counts = np.bincount(phase.astype(np.int64), minlength=rest.shape[0])[:rest.shape[0]]
    present = [k for k in np.argsort(-rest, kind="stable") if counts[k] > 0]
    out = []
    below = 0
    for a, b in zip(present[:-1], present[1:]):
        below += int(counts[a])
        out.append((int(a), int(b), 0.5 * (z[below - 1] + z[below])))
    return out


@nb.njit(cache=True, nogil=True)
def _neighbour_counts(beg, end, xs, cell_start, origin, inv_cell, dims, h, out):
    h2 = h * h
    for i in range(beg, end):  # of xs.shape[0], in chunks (for_chunks)
        xi0, xi1, xi2 = xs[i, 0], xs[i, 1], xs[i, 2]
        cx, cy, cz = point_cell(xi0, xi1, xi2, origin, inv_cell, dims)
        c = 0
        for row in range(row_count(1)):
            for j in range(*neighbour_row(cell_start, dims, cx, cy, cz, row, 1)):
                if j != i and offset(xi0, xi1, xi2, xs, j)[3] < h2:
                    c += 1
        out[i] = c


def neighbour_counts(positions, *, support_radius: float) -> np.ndarray:
    """Number of other particles closer than ``support_radius`` to each particle.

    Parameters
    ----------
    positions : array_like of float, shape (n, 3)
        Particle centres [m], finite.
    support_radius : float, keyword-only
        h [m], positive; a neighbour at exactly h does not count (W(h) = 0).

    Returns
    -------
    ndarray of int64, shape (n,)
        In the input order.
    """
    x = np.ascontiguousarray(positions, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"positions must have shape (n, 3), got {x.shape}")
    h = float(support_radius)
    if not (h > 0 and math.isfinite(h)):
        raise ValueError(f"support_radius must be a positive finite length [m], got {support_radius!r}")
    if not np.all(np.isfinite(x)):
        raise ValueError("positions must be finite")
    n = x.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    # The grid spans the bulk (0.1 % to 99.9 % quantiles): a particle that fell far away
    # is clamped into a border cell, which keeps counts exact (clamping only brings cells
    # closer) without a grid as long as its fall.
    lo, hi = np.quantile(x, [0.001, 0.999], axis=0)
    grid = CellGrid.covering(lo, hi, h)
    order, cell_start = counting_sort(assign_cells(x, grid), grid)
    counts = np.empty(n, dtype=np.int64)
    for_chunks(_neighbour_counts, n, x[order], cell_start, grid.origin, 1.0 / grid.cell_size, grid.dims, h, counts,
               grain=GRAIN_PARTICLES)
    out = np.empty(n, dtype=np.int64)
    out[order] = counts
    return out


def spray_fraction(positions, *, support_radius: float, min_neighbours: int = SPRAY_NEIGHBOURS) -> float:
    """Fraction of particles with fewer than ``min_neighbours`` neighbours closer than h.

    Parameters
    ----------
    positions : array_like of float, shape (n, 3)
        All fluid particles of a frame, every phase [m].
    support_radius : float, keyword-only
        h [m].
    min_neighbours : int, keyword-only
        Default :data:`SPRAY_NEIGHBOURS`.

    Returns
    -------
    float in [0, 1]; nan without particles.
    """
    if int(min_neighbours) != min_neighbours or min_neighbours < 1:
        raise ValueError(f"min_neighbours must be a positive integer, got {min_neighbours!r}")
    counts = neighbour_counts(positions, support_radius=support_radius)
    return float(np.mean(counts < min_neighbours)) if counts.size else float("nan")


def frame_health(frame, container, mass) -> list:
    """Health rows of one frame, one per phase.

    Parameters
    ----------
    frame : mpfluids.io.frame.ParticleFrame
        Positions (n, 3) [m], phase (n,), velocities (n, 3) [m/s] and density (n,)
        [kg/m^3] (either may be None), rest_density (n_phases,) [kg/m^3].
    container : object with ``contains(points, tol=)``, ``bounds()`` and ``volume_below(z)``
        The scene's container (:mod:`mpfluids.containers`).
    mass : array_like, shape (n_phases,)
        Particle mass of each phase [kg].

    Returns
    -------
    list of dict
        Keys time [s], phase, phase_name, rest_density [kg/m^3], n_particles,
        density_error_mean, density_error_max, density_error_p99 [1], steps and
        step_density_error_max (the simulator's record of the time steps since the previous
        frame: ``ParticleFrame.steps``, ``max_density_error``; nan where the file has none),
        particles_lost, kinetic_energy [J],
        specific_kinetic_energy (kinetic energy / fluid mass) [J/kg],
        wrong_order_fraction [1], spray_fraction [1] (all phases), mean_height [m],
        phase_spray_fraction [1] (the phase's particles that are spray), fill_level [m] (where
        the particles' lattice volume n d^3 fills the container, :func:`fill_level`) and
        above_surface (particles more than :data:`ABOVE_SURFACE_D` d above it); the per-frame
        values repeat on each phase row.
    """
    n_ph = frame.n_phases
    nan2 = {p: (np.nan,) * 3 for p in range(n_ph)}
    if frame.positions.shape[0] == 0:
        errs, lost, ke, wo, spray = nan2, 0, 0.0, np.nan, np.nan
        heights = np.full(n_ph, np.nan)
        is_spray = np.zeros(0, bool)
    else:
        errs = density_error(frame.density, frame.phase, frame.rest_density) if frame.density is not None else nan2
        lost = particles_lost(frame.positions, container, tol=0.5 * frame.particle_diameter)
        ke = kinetic_energy(frame.velocities, frame.phase, mass) if frame.velocities is not None else np.nan
        wo = wrong_order_fraction(frame.positions[:, 2], frame.phase, frame.rest_density)
        heights = phase_mean_heights(frame.positions[:, 2], frame.phase, n_ph)
        is_spray = neighbour_counts(frame.positions, support_radius=frame.support_radius) < SPRAY_NEIGHBOURS
        spray = float(is_spray.mean())
    d = frame.particle_diameter
    level = fill_level(frame.positions.shape[0] * d**3, container)
    above = int(np.count_nonzero(frame.positions[:, 2] > level + ABOVE_SURFACE_D * d)) if np.isfinite(level) else 0
    fluid_mass = float(np.sum(np.atleast_1d(np.asarray(mass, dtype=np.float64))[frame.phase]))
    ske = ke / fluid_mass if fluid_mass > 0 else np.nan
    phase_spray = [float(is_spray[frame.phase == p].mean()) if np.any(frame.phase == p) else np.nan
                   for p in range(n_ph)]
    return [dict(time=frame.time, phase=p, phase_name=frame.phase_names[p], rest_density=float(frame.rest_density[p]),
                 n_particles=int(np.count_nonzero(frame.phase == p)), density_error_mean=errs[p][0],
                 density_error_max=errs[p][1], density_error_p99=errs[p][2],
                 steps=np.nan if frame.steps is None else float(frame.steps),
                 step_density_error_max=np.nan if frame.max_density_error is None else frame.max_density_error,
                 particles_lost=lost, kinetic_energy=ke, specific_kinetic_energy=ske,
                 wrong_order_fraction=wo,
                 spray_fraction=spray, mean_height=heights[p], phase_spray_fraction=phase_spray[p],
                 fill_level=level, above_surface=above)
            for p in range(n_ph)]


def _check_series(times, values, name):
    t = np.asarray(times, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    if t.ndim != 1 or t.shape != v.shape:
        raise ValueError(f"times and {name} must be 1-D of the same length, got {t.shape} and {v.shape}")
    if t.size > 1 and not np.all(np.diff(t) > 0):
        raise ValueError("times must increase")
    return t, v


def settle_time(times, wrong_order, *, threshold: float = LAYERED_WRONG_ORDER) -> float:
    """First time from which the wrong-order fraction stays below ``threshold`` to the end.

    Parameters
    ----------
    times : array_like, shape (n_frames,)
        Frame times [s], increasing.
    wrong_order : array_like, shape (n_frames,)
        :func:`wrong_order_fraction` of each frame [1]; nan (fewer than two phases present)
        does not count as below.
    threshold : float, keyword-only
        [1], default :data:`LAYERED_WRONG_ORDER`.

    Returns
    -------
    float
        [s]; nan if the last frame is not below the threshold (never settled).
    """
    t, wo = _check_series(times, wrong_order, "wrong_order")
    below = wo < threshold
    if t.size == 0 or not below[-1]:
        return float("nan")
    above = np.flatnonzero(~below)
    return float(t[above[-1] + 1] if above.size else t[0])


def first_impact_time(times, specific_kinetic_energy) -> float:
    """Time of the first impact: the frame of the largest kinetic energy per unit mass.

    Released or poured fluid speeds up as it falls until it hits the floor, a wall or the
    other fluid; the impact turns the fall into splash, waves and heat, after which the
    kinetic energy per unit mass stays below that peak (the pool that a pour fills moves
    slower than its jet).

    Parameters
    ----------
    times : array_like, shape (n_frames,)
        Frame times [s], increasing.
    specific_kinetic_energy : array_like, shape (n_frames,)
        Kinetic energy / fluid mass of each frame [J/kg]; nan frames (no particles) are skipped.

    Returns
    -------
    float
        [s]; nan if no frame has a finite value.
    """
    t, e = _check_series(times, specific_kinetic_energy, "specific_kinetic_energy")
    if not np.any(np.isfinite(e)):
        return float("nan")
    return float(t[np.nanargmax(e)])


def inflow_end_time(times, n_particles) -> float:
    """First time from which the number of particles stays at its last value (emitters done).

    Parameters
    ----------
    times : array_like, shape (n_frames,)
        Frame times [s], increasing.
    n_particles : array_like of int, shape (n_frames,)
        Particles in each frame.

    Returns
    -------
    float
        [s]: the first frame's time without emitters; nan without frames.
    """
    t, n = _check_series(times, n_particles, "n_particles")
    if t.size == 0:
        return float("nan")
    changed = np.flatnonzero(n != n[-1])
    return float(t[changed[-1] + 1] if changed.size else t[0])
