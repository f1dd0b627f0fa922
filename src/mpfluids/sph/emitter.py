"""Particle sources: a disc that injects layers of one phase along its normal.

A layer (the disc's lattice sites at spacing d) is emitted every d / speed seconds, so the
stream leaves the disc at the lattice spacing; ``rate`` (particles per second) can only
slow that down. Emission stops at ``stop`` or after ``max_particles``; the last layer is
cut to the remaining count (lowest site indices first), so totals are exact.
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
        return cls(spec=spec, sites=sites, velocity=spec.speed * spec.normal, interval=interval, next_time=spec.start)

    def capacity(self, end_time: float) -> int:
        """Largest number of particles this source can emit up to ``end_time`` [s] (sizes the state arrays)."""
        stop = min(self.spec.stop, end_time)
        layers = int(math.floor(max(stop - self.spec.start, 0.0) / self.interval)) + 1
        return int(min(self.spec.max_particles, layers * len(self.sites)))

    def due(self, t: float) -> int:
        """Number of particles to emit at time t [s] (0 if no layer is due)."""
        if t + 1e-12 < self.next_time or t >= self.spec.stop or self.emitted >= self.spec.max_particles:
            return 0
        return int(min(len(self.sites), self.spec.max_particles - self.emitted))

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
        x[start:start + k] = self.sites[:k]
        v[start:start + k] = self.velocity
        phase[start:start + k] = self.spec.phase
        ids[start:start + k] = np.arange(next_id, next_id + k)
        self.emitted += k
        self.next_time += self.interval
        return k
