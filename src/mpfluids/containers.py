"""Container geometry: inside tests, bounds, and wall sampling for boundary particles.

A container's surface is where the fluid's volume ends. Fluid lattice sites sit d/2
inside it and boundary particles d/2 outside it, so a fluid particle at rest next to a
flat wall sees the boundary layer at the lattice spacing d, as it would see the next
lattice layer (our choice; the paper is silent on boundaries).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Box", "Cylinder", "Goblet", "make_container"]


def _grid_1d(lo: float, hi: float, spacing: float) -> np.ndarray:
    """Points from lo to hi inclusive at a spacing as close to ``spacing`` as fits."""
    n = max(int(round((hi - lo) / spacing)), 1)
    return np.linspace(lo, hi, n + 1)


@dataclass(frozen=True)
class Box:
    """Axis-aligned box [min, max]; ``closed`` puts a lid on top."""

    lower: np.ndarray
    upper: np.ndarray
    closed: bool = True

    def bounds(self):
        """Lower and upper corner (3,) [m] of the container's bounding box."""
        return self.lower.copy(), self.upper.copy()

    def contains(self, p: np.ndarray, *, tol: float = 0.0) -> np.ndarray:
        """Whether points lie inside (above an open top counts as inside).

        Parameters
        ----------
        p : ndarray of float, shape (n, 3)
            Points [m].
        tol : float, optional, keyword-only
            Distance [m] beyond the walls that still counts as inside (negative: that far inside).

        Returns
        -------
        ndarray of bool, shape (n,)
        """
        inside = np.all((p >= self.lower - tol) & (p <= self.upper + tol), axis=1)
        if not self.closed:  # above an open top is not outside the container
            inside |= np.all((p[:, :2] >= self.lower[:2] - tol) & (p[:, :2] <= self.upper[:2] + tol), axis=1) & (
                p[:, 2] > self.upper[2])
        return inside

    def cross_section_area(self, z) -> np.ndarray:
        """Horizontal cross-section [m^2] at heights z [m] (array_like, shape (m,)): the floor's area inside, 0 outside."""
        z = np.asarray(z, dtype=np.float64)
        a = float(np.prod(self.upper[:2] - self.lower[:2]))
        return np.where((z >= self.lower[2]) & (z <= self.upper[2]), a, 0.0)

    def volume_below(self, z) -> np.ndarray:
        """Volume [m^3] of the container below heights z [m] (array_like, shape (m,)); an open top goes on up."""
        z = np.asarray(z, dtype=np.float64)
        top = np.inf if not self.closed else self.upper[2]
        return float(np.prod(self.upper[:2] - self.lower[:2])) * np.clip(np.minimum(z, top) - self.lower[2], 0.0, None)

    def sample_wall(self, particle_diameter: float) -> np.ndarray:
        """Akinci boundary particles d/2 outside the walls, spaced about d (Akinci et al. 2012).

        Parameters
        ----------
        particle_diameter : float
            Sampling spacing d [m], the fluid's lattice spacing.

        Returns
        -------
        ndarray of float64, shape (nb, 3)
            Boundary particle centres [m].
        """
        d = float(particle_diameter)
        lo = self.lower - 0.5 * d
        hi = self.upper + 0.5 * d
        gx, gy, gz = (_grid_1d(lo[k], hi[k], d) for k in range(3))
        faces = []
        # Each edge and corner belongs to exactly one face: x-faces take everything,
        # y-faces skip the x extremes, z-faces skip both.
        for x in (gx[0], gx[-1]):
            yy, zz = np.meshgrid(gy, gz, indexing="ij")
            faces.append(np.column_stack([np.full(yy.size, x), yy.ravel(), zz.ravel()]))
        for y in (gy[0], gy[-1]):
            xx, zz = np.meshgrid(gx[1:-1], gz, indexing="ij")
            faces.append(np.column_stack([xx.ravel(), np.full(xx.size, y), zz.ravel()]))
        for z in (gz[0], gz[-1]) if self.closed else (gz[0],):
            xx, yy = np.meshgrid(gx[1:-1], gy[1:-1], indexing="ij")
            faces.append(np.column_stack([xx.ravel(), yy.ravel(), np.full(xx.size, z)]))
        pts = np.concatenate(faces)
        if not self.closed:
            pts = pts[pts[:, 2] < gz[-1] - 1e-9 * d]  # no rim row above the walls' top
        return pts


@dataclass(frozen=True)
class Cylinder:
    """Vertical cylinder with its axis at ``center`` (x, y); ``closed`` puts a lid on top."""

    center: np.ndarray
    radius: float
    bottom: float
    height: float
    closed: bool = True

    def bounds(self):
        """Lower and upper corner (3,) [m] of the bounding box."""
        c = self.center
        return (np.array([c[0] - self.radius, c[1] - self.radius, self.bottom]),
                np.array([c[0] + self.radius, c[1] + self.radius, self.bottom + self.height]))

    def contains(self, p, *, tol: float = 0.0):
        """Whether points (n, 3) [m] lie inside, as :meth:`Box.contains`; bool (n,)."""
        r = np.hypot(p[:, 0] - self.center[0], p[:, 1] - self.center[1])
        ok = (r <= self.radius + tol) & (p[:, 2] >= self.bottom - tol)
        if self.closed:
            ok &= p[:, 2] <= self.bottom + self.height + tol
        return ok

    def cross_section_area(self, z) -> np.ndarray:
        """Horizontal cross-section [m^2] at heights z [m] (array_like, shape (m,)): pi R^2 inside, 0 outside."""
        z = np.asarray(z, dtype=np.float64)
        top = self.bottom + self.height if self.closed else np.inf
        return np.where((z >= self.bottom) & (z <= top), math.pi * self.radius**2, 0.0)

    def volume_below(self, z) -> np.ndarray:
        """Volume [m^3] of the container below heights z [m] (array_like, shape (m,)); an open top goes on up."""
        z = np.asarray(z, dtype=np.float64)
        top = self.bottom + self.height if self.closed else np.inf
        return math.pi * self.radius**2 * np.clip(np.minimum(z, top) - self.bottom, 0.0, None)

    def sample_wall(self, particle_diameter: float) -> np.ndarray:
        """Boundary particles (nb, 3) [m] d/2 outside the wall; as :meth:`Box.sample_wall`."""
        d = float(particle_diameter)
        R = self.radius + 0.5 * d
        z0, z1 = self.bottom - 0.5 * d, self.bottom + self.height + 0.5 * d
        n_theta = max(int(round(2 * math.pi * R / d)), 6)
        theta = 2 * math.pi * np.arange(n_theta) / n_theta
        zs = _grid_1d(z0, z1, d)
        if not self.closed:
            zs = zs[:-1]
        tt, zz = np.meshgrid(theta, zs, indexing="ij")
        wall = np.column_stack([self.center[0] + R * np.cos(tt.ravel()), self.center[1] + R * np.sin(tt.ravel()), zz.ravel()])
        caps = [self._disc(z0, R - 0.5 * d, d)]
        if self.closed:
            caps.append(self._disc(z1, R - 0.5 * d, d))
        return np.concatenate([wall] + caps)

    def _disc(self, z, radius, d):
        # Concentric rings at spacing d, each sampled at about d: no lattice seams.
        pts = [np.array([[self.center[0], self.center[1], z]])]
        for k in range(1, int(radius / d + 1e-9) + 1):
            rk = k * d
            m = max(int(round(2 * math.pi * rk / d)), 6)
            th = 2 * math.pi * (np.arange(m) + 0.5 * (k % 2)) / m
            pts.append(np.column_stack([self.center[0] + rk * np.cos(th), self.center[1] + rk * np.sin(th), np.full(m, z)]))
        return np.concatenate(pts)


@dataclass(frozen=True)
class Goblet:
    """Surface of revolution about the vertical axis through ``center``, open at the top.

    ``profile`` is the inner wall as (radius, height) points, from the axis at the bottom
    (radius 0) to the rim, heights non-decreasing.
    """

    profile: np.ndarray
    center: np.ndarray

    def bounds(self):
        """Lower and upper corner (3,) [m] of the bounding box."""
        rmax = float(self.profile[:, 0].max())
        c = self.center
        return (np.array([c[0] - rmax, c[1] - rmax, self.profile[0, 1]]),
                np.array([c[0] + rmax, c[1] + rmax, self.profile[-1, 1]]))

    def radius_at(self, z: np.ndarray) -> np.ndarray:
        """Inner radius at height z (the widest profile point at that height); 0 below the bottom."""
        zp, rp = self.profile[:, 1], self.profile[:, 0]
        # np.interp takes the last of repeated heights, i.e. the outer end of a flat floor.
        r = np.interp(z, zp, rp)
        return np.where(z < zp[0], 0.0, r)

    def contains(self, p, *, tol: float = 0.0):
        """Whether points (n, 3) [m] lie inside, as :meth:`Box.contains`; bool (n,)."""
        r = np.hypot(p[:, 0] - self.center[0], p[:, 1] - self.center[1])
        z = p[:, 2]
        rim = self.profile[-1, 1]
        below_rim = (z >= self.profile[0, 1] - tol) & (r <= self.radius_at(np.minimum(z, rim)) + tol)
        return np.where(z > rim, True, below_rim)

    def cross_section_area(self, z) -> np.ndarray:
        """Horizontal cross-section pi r(z)^2 [m^2] at heights z [m] (array_like, shape (m,)); 0 below the
        bottom, and above the rim the rim's (the drink may stand no higher, but a level is still defined)."""
        z = np.asarray(z, dtype=np.float64)
        return math.pi * self.radius_at(z) ** 2

    def volume_below(self, z) -> np.ndarray:
        """Volume [m^3] inside the wall below heights z [m] (array_like, shape (m,)); above the rim the
        rim's cylinder goes on up. Exact: r is linear in z on each profile segment, so a segment from
        (r0, z0) to (r1, z1) holds pi (z1 - z0) (r0^2 + r0 r1 + r1^2) / 3."""
        z = np.asarray(z, dtype=np.float64)
        rp, zp = self.profile[:, 0], self.profile[:, 1]
        zc = np.clip(z, zp[0], zp[-1])
        k = np.clip(np.searchsorted(zp, zc, side="right") - 1, 0, len(zp) - 2)  # segment holding zc
        seg = math.pi * np.diff(zp) * (rp[:-1] ** 2 + rp[:-1] * rp[1:] + rp[1:] ** 2) / 3.0
        full = np.concatenate([[0.0], np.cumsum(seg)])  # volume below each profile point
        dz = np.diff(zp)
        with np.errstate(invalid="ignore", divide="ignore"):
            r_end = np.where(dz[k] > 0, rp[k] + (rp[k + 1] - rp[k]) * (zc - zp[k]) / np.where(dz[k] > 0, dz[k], 1.0),
                             rp[k + 1])
        part = math.pi * (zc - zp[k]) * (rp[k] ** 2 + rp[k] * r_end + r_end**2) / 3.0
        above = math.pi * rp[-1] ** 2 * np.clip(z - zp[-1], 0.0, None)
        return np.where(z <= zp[0], 0.0, full[k] + part + above)

    def sample_wall(self, particle_diameter: float) -> np.ndarray:
        """Boundary particles (nb, 3) [m] d/2 outside the wall; as :meth:`Box.sample_wall`."""
        d = float(particle_diameter)
        prof = self.profile
        seg = np.diff(prof, axis=0)
        lengths = np.hypot(seg[:, 0], seg[:, 1])
        keep = lengths > 0
        seg, lengths, starts = seg[keep], lengths[keep], prof[:-1][keep]
        cum = np.concatenate([[0.0], np.cumsum(lengths)])
        # Rings at arc-length spacing d along the profile, moved d/2 away from the fluid.
        s = np.linspace(0.0, cum[-1], max(int(round(cum[-1] / d)), 1) + 1)
        k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
        tangent = seg[k] / lengths[k, None]
        normal = np.column_stack([tangent[:, 1], -tangent[:, 0]])  # down at the floor, out at the wall
        rz = starts[k] + (s - cum[k])[:, None] * tangent + 0.5 * d * normal
        pts = []
        for r, z in rz:
            n = max(int(round(2 * math.pi * r / d)), 1) if r > 0.25 * d else 1
            rr = r if n > 1 else 0.0
            th = 2 * math.pi * np.arange(n) / n
            pts.append(np.column_stack([self.center[0] + rr * np.cos(th), self.center[1] + rr * np.sin(th), np.full(n, z)]))
        return np.concatenate(pts)


def make_container(spec: dict):
    """Container from a validated scene-file mapping.

    Parameters
    ----------
    spec : dict
        The scene's ``container`` mapping (``shape`` box, cylinder or goblet and its keys).

    Returns
    -------
    Box, Cylinder or Goblet
    """
    shape = spec["shape"]
    if shape == "box":
        return Box(np.asarray(spec["min"], float), np.asarray(spec["max"], float), bool(spec.get("closed", True)))
    if shape == "cylinder":
        return Cylinder(np.asarray(spec["center"], float), float(spec["radius"]), float(spec["bottom"]),
                        float(spec["height"]), bool(spec.get("closed", True)))
    if shape == "goblet":
        return Goblet(np.asarray(spec["profile"], float), np.asarray(spec.get("center", [0.0, 0.0]), float))
    raise ValueError(f"unknown container shape {shape!r}")
