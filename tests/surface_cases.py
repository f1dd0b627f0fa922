"""Jittered lattices of known geometry for the surface-extraction tests and benchmark.

Particles sit on a cubic lattice of spacing d at ((i, j, k) + 1/2) d, displaced by a
uniform jitter of +-``jitter`` d per axis (fixed seed). Each case carries its ground
truth: particle volume per phase (n_k d^3), the liquid-liquid interface area, the
nominal top free surface (top centres + d/2) and a lateral window away from the walls.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

D = 0.1  # particle diameter [m] (the paper's Table 1)
H = 0.2  # support radius [m], h = 2d


@dataclass
class Case:
    name: str
    positions: np.ndarray
    phase: np.ndarray
    rest_density: np.ndarray
    d: float
    h: float
    interface_area: float  # analytic liquid-liquid interface area [m^2]
    top: float  # nominal top free surface height [m]
    size: np.ndarray = field(default_factory=lambda: np.zeros(3))  # box extent [m]

    def core_interface_area(self, margin: float) -> float:
        """Interface area farther than ``margin`` from the side walls (the flat cases' interfaces
        reach the walls; the droplet stays clear of them) [m^2]."""
        if self.name == "droplet":
            return self.interface_area
        n_if = round(self.interface_area / (self.size[0] * self.size[1]))
        return n_if * (self.size[0] - 2 * margin) * (self.size[1] - 2 * margin)

    @property
    def top_phase(self) -> int:
        return int(self.phase[np.argmax(self.positions[:, 2])])

    @property
    def n_phases(self) -> int:
        return int(self.rest_density.shape[0])

    def particle_volume(self, k: int) -> float:
        return float(np.count_nonzero(self.phase == k)) * self.d**3


def lattice(n, d=D, jitter=0.1, seed=0):
    """Jittered cubic lattice of nx x ny x nz particles; returns positions (n, 3) and lattice indices (n, 3)."""
    nx, ny, nz = n
    idx = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"), axis=-1).reshape(-1, 3)
    rng = np.random.default_rng(seed)
    pos = (idx + 0.5) * d + rng.uniform(-jitter * d, jitter * d, size=idx.shape)
    return pos, idx


def flat_interface(n=(20, 20, 16), *, d=D, h=H, jitter=0.1, seed=0, rest_density=(1000.0, 200.0)):
    """Two layers: phase 0 below z = n_z/2 d, phase 1 above. Interface area nx ny d^2."""
    pos, idx = lattice(n, d, jitter, seed)
    phase = (idx[:, 2] >= n[2] // 2).astype(np.int32)
    return Case("flat", pos, phase, np.asarray(rest_density), d, h, n[0] * n[1] * d * d, n[2] * d,
                np.asarray(n) * d)


def droplet(n=(24, 24, 24), radius=6.0, *, d=D, h=H, jitter=0.1, seed=1, rest_density=(1000.0, 500.0)):
    """A sphere (radius ``radius`` d, lattice centres inside it) of phase 0 in a block of phase 1.

    Interface area 4 pi R^2 with R the radius of the sphere of volume n_0 d^3.
    """
    pos, idx = lattice(n, d, jitter, seed)
    c = 0.5 * np.asarray(n) * d
    inside = np.linalg.norm((idx + 0.5) * d - c, axis=1) < radius * d
    phase = np.where(inside, 0, 1).astype(np.int32)
    r_eq = (3.0 * inside.sum() * d**3 / (4.0 * np.pi)) ** (1.0 / 3.0)
    return Case("droplet", pos, phase, np.asarray(rest_density), d, h, 4.0 * np.pi * r_eq**2, n[2] * d,
                np.asarray(n) * d)


def three_layer(n_lateral=20, layers=(8, 3, 6), *, d=D, h=H, jitter=0.1, seed=2,
                rest_density=(1000.0, 500.0, 200.0)):
    """Three layers (bottom to top phases 0, 1, 2), the middle one thin. Interface area 2 n^2 d^2."""
    nz = sum(layers)
    pos, idx = lattice((n_lateral, n_lateral, nz), d, jitter, seed)
    phase = np.zeros(len(pos), dtype=np.int32)
    phase[idx[:, 2] >= layers[0]] = 1
    phase[idx[:, 2] >= layers[0] + layers[1]] = 2
    return Case("three_layer", pos, phase, np.asarray(rest_density), d, h, 2 * n_lateral**2 * d * d, nz * d,
                np.array([n_lateral, n_lateral, nz]) * d)


def sphere(n_target=5000, *, d=D, h=H, jitter=0.1, seed=3):
    """One phase: the lattice centres inside a sphere holding about ``n_target`` particles."""
    r = (3.0 * n_target / (4.0 * np.pi)) ** (1.0 / 3.0)
    m = int(np.ceil(2 * r)) + 2
    pos, idx = lattice((m, m, m), d, jitter, seed)
    c = 0.5 * m * d
    keep = np.linalg.norm((idx + 0.5) * d - c, axis=1) < r * d
    pos = pos[keep]
    return Case("sphere", pos, np.zeros(len(pos), dtype=np.int32), np.array([1000.0]), d, h, 0.0,
                float(pos[:, 2].max()), np.full(3, m * d))


def settled_block(n_particles, *, d=D, h=H, jitter=0.1, seed=4):
    """A settled two-phase block of about ``n_particles``: 2:2:1 aspect, heavy phase below."""
    nz = max(2, int(round((n_particles / 4.0) ** (1.0 / 3.0))))
    nx = 2 * nz
    return flat_interface((nx, nx, nz), d=d, h=h, jitter=jitter, seed=seed)


# Cases with a tilted and a wavy interface, and the true interface of every case.
THETA = np.radians(20.0)  # tilt of the tilted interface about the y axis
WAVE_A, WAVE_L = 1.5 * D, 12 * D  # amplitude and wavelength of the wavy interface [m]


def tilted(n=(24, 24, 16)):
    """Two phases split by the plane through the box centre with normal (sin 20deg, 0, cos 20deg)."""
    pos, idx = lattice(n, D, 0.1, seed=5)
    c = 0.5 * np.asarray(n) * D
    nrm = np.array([np.sin(THETA), 0.0, np.cos(THETA)])
    phase = (((idx + 0.5) * D - c) @ nrm > 0).astype(np.int32)
    area = n[0] * D / np.cos(THETA) * n[1] * D
    return Case("tilted", pos, phase, np.array([1000.0, 300.0]), D, H, area, n[2] * D, np.asarray(n) * D)


def wavy(n=(24, 24, 16)):
    """Two phases split by z = n_z d / 2 + A sin(2 pi x / L)."""
    pos, idx = lattice(n, D, 0.1, seed=6)
    p = (idx + 0.5) * D
    phase = (p[:, 2] > _wave(p[:, 0], n)).astype(np.int32)
    x = np.linspace(0.0, n[0] * D, 4001)
    slope = WAVE_A * 2 * np.pi / WAVE_L * np.cos(2 * np.pi * x / WAVE_L)
    area = np.trapezoid(np.sqrt(1 + slope**2), x) * n[1] * D
    return Case("wavy", pos, phase, np.array([1000.0, 300.0]), D, H, area, n[2] * D, np.asarray(n) * D)


def _wave(x, n):
    return 0.5 * n[2] * D + WAVE_A * np.sin(2 * np.pi * x / WAVE_L)


def true_interface(case, p):
    """Signed distance-like offset of points p from the case's (first) interface [m] and its unit
    normal there (out of phase 0)."""
    if case.name == "droplet":
        c = 0.5 * case.size
        r = p - c
        rn = np.linalg.norm(r, axis=1)
        r_eq = np.sqrt(case.interface_area / (4 * np.pi))
        return rn - r_eq, r / rn[:, None]
    if case.name == "tilted":
        nrm = np.array([np.sin(THETA), 0.0, np.cos(THETA)])
        return (p - 0.5 * case.size) @ nrm, np.broadcast_to(nrm, p.shape)
    if case.name == "wavy":
        n = np.round(case.size / D).astype(int)
        k = 2 * np.pi / WAVE_L
        nrm = np.stack([-WAVE_A * k * np.cos(k * p[:, 0]), np.zeros(len(p)), np.ones(len(p))], axis=1)
        nrm /= np.linalg.norm(nrm, axis=1)[:, None]
        return (p[:, 2] - _wave(p[:, 0], n)) * nrm[:, 2], nrm
    z_if = {"flat": 0.5 * case.size[2], "three_layer": 8 * D}[case.name]
    return p[:, 2] - z_if, np.broadcast_to([0.0, 0.0, 1.0], p.shape)
