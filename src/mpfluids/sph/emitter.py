"""Particle sources: a disc that injects layers of one phase along its normal.

A layer (the disc's lattice sites at spacing d) is emitted every d / speed seconds, so the
stream leaves the disc at the lattice spacing; ``rate`` (particles per second) can only
slow that down. Emission stops at ``stop`` or after ``max_particles``; the last layer is
cut to the remaining count (lowest site indices first), so totals are exact.

A ramped end (``taper`` = T > 0 particles): while fewer than T particles remain (N), a layer
takes only the ceil(n_sites sqrt(N / T)) sites nearest the disc's centre (at least one): the
jet narrows about its axis at the same speed and spacing, and since dN/dt is then
proportional to sqrt(N), the flow falls linearly in time to nothing, over 2 T / Q0 seconds
(Q0 the full flow). An abrupt end leaves the crater the jet dug to collapse at once and
throw a column up (issue 24: the cocktail).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..scene import EmitterSpec

__all__ = ["Emitter", "disc_sites"]


def disc_sites(center, normal, radius: float, *, particle_diameter: float) -> np.ndarray:
    """Square-lattice sites at spacing d on a disc, all within ``radius - d/2`` of its centre.

    Parameters
    ----------
    center : array_like of float, shape (3,)
        Disc centre [m] (a site).
    normal : array_like of float, shape (3,)
        Disc normal, any length > 0.
    radius : float
        Disc radius [m].
    particle_diameter : float, keyword-only
        Site spacing d [m], positive.

    Returns
    -------
    ndarray of float64, shape (n, 3)
        Sites [m].
    """
    d = float(particle_diameter)
    if not (d > 0 and np.linalg.norm(normal) > 0):
        raise ValueError(f"particle_diameter must be positive and normal non-zero, got {d}, {normal}")
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(normal, helper)
    u /= np.linalg.norm(u)
    w = np.cross(normal, u)
    m = int(math.floor(radius / d))
    ax = d * (np.arange(-m, m + 1))
    a, b = np.meshgrid(ax, ax, indexing="ij")
    keep = np.hypot(a, b) <= radius - 0.5 * d + 1e-9 * d
    a, b = a[keep], b[keep]
    return np.asarray(center, float) + a[:, None] * u + b[:, None] * w


@dataclass
class Emitter:
    """Emission state of one source; ``emitted`` and ``next_time`` are saved with a run."""

    spec: EmitterSpec
    sites: np.ndarray
    velocity: np.ndarray
    interval: float
    emitted: int = 0
    next_time: float = 0.0
    by_distance: np.ndarray | None = None  # site indices nearest the centre first (the taper's order)

    @classmethod
    def from_spec(cls, spec: EmitterSpec, *, particle_diameter: float) -> "Emitter":
        """A source at the start of its run.

        Parameters
        ----------
        spec : EmitterSpec
            The scene's validated emitter.
        particle_diameter : float, keyword-only
            d [m]: site spacing and layer distance.

        Returns
        -------
        Emitter
        """
        d = float(particle_diameter)
        sites = disc_sites(spec.center, spec.normal, spec.radius, particle_diameter=d)
        interval = max(d / spec.speed, len(sites) / spec.rate)
        # stable: equally distant sites keep their index order (the disc's lattice is symmetric)
        by_distance = np.argsort(np.linalg.norm(sites - np.asarray(spec.center, float), axis=1), kind="stable")
        return cls(spec=spec, sites=sites, velocity=spec.speed * spec.normal, interval=interval, next_time=spec.start,
                   by_distance=by_distance)

    def capacity(self, end_time: float) -> int:
        """Largest number of particles this source can emit up to ``end_time`` [s] (sizes the state arrays)."""
        stop = min(self.spec.stop, end_time)
        layers = int(math.floor(max(stop - self.spec.start, 0.0) / self.interval)) + 1
        return int(min(self.spec.max_particles, layers * len(self.sites)))

    def due(self, t: float) -> int:
        """Number of particles to emit at time t [s] (0 if no layer is due)."""
        if t + 1e-12 < self.next_time or t >= self.spec.stop or self.emitted >= self.spec.max_particles:
            return 0
        remaining = self.spec.max_particles - self.emitted
        if remaining < self.spec.taper:
            return int(min(max(math.ceil(len(self.sites) * math.sqrt(remaining / self.spec.taper)), 1), remaining))
        return int(min(len(self.sites), remaining))

    def layer_sites(self, k: int) -> np.ndarray:
        """The k sites (k, 3) [m] of the layer due: the first k, or within a taper the k nearest the centre."""
        if self.spec.max_particles - self.emitted < self.spec.taper:
            return self.sites[np.sort(self.by_distance[:k])]
        return self.sites[:k]

    def emit_into(self, t: float, x: np.ndarray, v: np.ndarray, phase: np.ndarray, ids: np.ndarray,
                  start: int, next_id: int) -> int:
        """Write the layer due at t [s] into slots ``start ..`` of the state arrays (in place).

        Parameters
        ----------
        t : float
            Time [s].
        x, v : ndarray of float64, shape (cap, 3)
            Positions [m] and velocities [m/s].
        phase, ids : ndarray of int32, int64, shape (cap,)
        start : int
            First free slot.
        next_id : int
            Identity of the first new particle.

        Returns
        -------
        int
            Particles written (0 if none is due).
        """
        k = self.due(t)
        if k == 0:
            return 0
        x[start:start + k] = self.layer_sites(k)
        v[start:start + k] = self.velocity
        phase[start:start + k] = self.spec.phase
        ids[start:start + k] = np.arange(next_id, next_id + k)
        self.emitted += k
        self.next_time += self.interval
        return k
