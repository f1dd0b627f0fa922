"""Boundary particles with volumes (Akinci et al. 2012, "Versatile rigid-fluid coupling").

Each boundary particle b has the volume V_b = gamma / sum_b' W_bb' over boundary
neighbours (itself included), so that a sparse or dense wall sampling contributes the
same. Akinci's gamma = 1 makes a single wall layer count as more than one lattice layer
(a particle resting by a flat wall gets 6% too much density, at an edge 15%, and the
pressure kicks the fluid off the walls); we take gamma = delta_plane / delta_lattice, the
kernel sum of a square lattice plane over that of the cubic lattice (0.70 for h = 2d), so
that a flat wall sampled at the lattice spacing d, d from the fluid's outermost sites,
acts exactly as the next lattice layer. To a
fluid particle's number density it adds (V_b / V0) W_ib, V0 = 1 / delta_lattice being the
rest volume of a fluid particle; its pressure force mirrors the fluid particle's own
pressure (p_b = p_i, V_b' = V_i). Walls are free-slip unless the scene asks for no-slip
walls (physics.wall_friction): then the fluid's artificial viscosity (Eq. 6) also acts
between a fluid particle and the boundary particles, which are at rest (Akinci et al.
2012, Eq. 11, with the fluid's own viscosity), except on a box's symmetry faces.

The pressure force only repels particles with positive pressure, and an isolated splash
particle has too little density for that (its pressure is clamped to zero), so it could
fly through a wall. :func:`keep_inside` is the safety net: after each step a particle that
crossed the container surface (where the fluid's volume ends, d/2 before the boundary
particles) is put back onto it and loses its outward velocity (inelastic). Resting fluid
never gets there (its outermost centres sit d/2 inside), so only escapees are touched; a
clearance of d/4 was seen to clamp compressed particles in corners and bias hydrostatics.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..kernels import lattice_kernel_sum, lattice_number_density
from ..lattice import site_offsets
from ..containers import Box, Cylinder, Goblet
from ..neighbours import CellGrid, assign_cells, counting_sort, kernel_sum, point_cell
from ..parallel import sized_kernel

__all__ = ["BoundarySet", "boundary_volumes", "build_boundary", "wall_volume_factor", "keep_inside", "BOX_FACES"]

#: The faces of a box container, as physics.symmetry_faces names them.
BOX_FACES = ("x-", "x+", "y-", "y+", "z-", "z+")


def wall_volume_factor(particle_diameter: float, support_radius: float) -> float:
    """Akinci's gamma made lattice-consistent: (kernel sum over a square lattice plane) / delta_lattice.

    Parameters
    ----------
    particle_diameter : float
        Spacing d [m] of the wall sampling and of the fluid lattice.
    support_radius : float
        Kernel support h [m].

    Returns
    -------
    float
        gamma, dimensionless: 0.70 for h = 2d.
    """
    d, h = float(particle_diameter), float(support_radius)
    reach = int(math.ceil(h / d)) + 1
    return lattice_kernel_sum(site_offsets(reach, d, plane=True), h) / lattice_number_density(d, h)


@nb.njit(cache=True)
def _volumes(xb, ones, cell_start, origin, inv_cell, dims, h, gamma, out):
    # Serial: once per run, milliseconds for a container's walls; a prange kernel compiled 2.4 s longer.
    for i in range(xb.shape[0]):
        cx, cy, cz = point_cell(xb[i, 0], xb[i, 1], xb[i, 2], origin, inv_cell, dims)
        out[i] = gamma / kernel_sum(xb[i, 0], xb[i, 1], xb[i, 2], xb, ones, cell_start, dims, cx, cy, cz, 1, h)


class BoundarySet:
    """Static boundary particles sorted by the simulation's cell grid.

    Parameters
    ----------
    positions : ndarray of float64, shape (nb, 3)
        Boundary particle centres [m], any order.
    volumes : ndarray of float64, shape (nb,)
        Their volumes [m^3].
    grid : CellGrid
        The grid to sort them into.
    no_slip : ndarray of bool, shape (nb,), optional
        Which of them hold the fluid by viscosity (no-slip walls); default none.

    Attributes
    ----------
    positions : ndarray, shape (nb, 3) [m], cell-sorted
    volumes : ndarray, shape (nb,) [m^3]
    friction_volumes : ndarray, shape (nb,) [m^3]
        ``volumes`` on no-slip walls, 0 elsewhere (the viscous term's weights).
    cell_start : ndarray of int64, shape (n_cells + 1,)
    """

    def __init__(self, positions: np.ndarray, volumes: np.ndarray, grid: CellGrid, no_slip: np.ndarray | None = None):
        cell_of = assign_cells(positions, grid)
        order, cell_start = counting_sort(cell_of, grid)
        self.positions = np.ascontiguousarray(positions[order])
        self.volumes = np.ascontiguousarray(volumes[order])
        held = np.zeros(len(volumes), bool) if no_slip is None else np.asarray(no_slip, bool)
        self.friction_volumes = np.where(held[order], self.volumes, 0.0)
        self.cell_start = cell_start

    def __len__(self):
        return self.positions.shape[0]


def boundary_volumes(positions, support_radius: float, *, gamma: float = 1.0) -> np.ndarray:
    """Akinci volumes V_b = gamma / sum_b' W(x_b - x_b', h) of boundary particles (Akinci 2012, Eq. 4 there).

    Parameters
    ----------
    positions : array_like of float, shape (nb, 3)
        Boundary particle centres [m].
    support_radius : float
        Kernel support h [m], positive.
    gamma : float, optional, keyword-only
        Scale of the volumes (:func:`wall_volume_factor` makes a flat wall act as a lattice layer).

    Returns
    -------
    ndarray of float64, shape (nb,)
        V_b [m^3], in the input order.
    """
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    h = float(support_radius)
    if positions.ndim != 2 or positions.shape[1] != 3 or not np.all(np.isfinite(positions)):
        raise ValueError(f"boundary positions must be finite, shape (nb, 3); got shape {positions.shape}")
    if not (h > 0 and gamma > 0):
        raise ValueError(f"support_radius and gamma must be positive, got {support_radius!r}, {gamma!r}")
    if positions.shape[0] == 0:
        return np.zeros(0)
    grid = CellGrid.covering(positions.min(axis=0), positions.max(axis=0), h)
    cell_of = assign_cells(positions, grid)
    order, cell_start = counting_sort(cell_of, grid)
    xs = positions[order]
    vol_sorted = np.empty(len(xs))
    _volumes(xs, np.ones(len(xs)), cell_start, grid.origin, 1.0 / grid.cell_size, grid.dims, h, float(gamma), vol_sorted)
    vol = np.empty_like(vol_sorted)
    vol[order] = vol_sorted
    return vol


def build_boundary(container, grid: CellGrid, *, particle_diameter: float, support_radius: float,
                   no_slip: bool = False, symmetry_faces=()) -> BoundarySet:
    """Sample the container's walls, give them Akinci volumes and sort them into ``grid``.

    Parameters
    ----------
    container : Box, Cylinder or Goblet
        The scene's container (:mod:`mpfluids.containers`).
    grid : CellGrid
        The simulation's cell grid.
    particle_diameter, support_radius : float, keyword-only
        Lattice spacing d (the wall sampling) and kernel support h [m].
    no_slip : bool, optional, keyword-only
        No-slip walls (physics.wall_friction ``"no_slip"``).
    symmetry_faces : sequence of str, optional, keyword-only
        Faces of a Box (:data:`BOX_FACES`) that stay free-slip. A boundary particle beyond
        several faces (an edge) is no-slip if any of them is.

    Returns
    -------
    BoundarySet
    """
    d, h = float(particle_diameter), float(support_radius)
    pos = np.ascontiguousarray(container.sample_wall(d), dtype=np.float64)
    faces = tuple(symmetry_faces)
    bad = [f for f in faces if f not in BOX_FACES]
    if bad or (faces and not isinstance(container, Box)):
        raise ValueError(f"symmetry_faces must name faces of a box container ({', '.join(BOX_FACES)}); got {list(faces)} "
                         f"for a {type(container).__name__}")
    held = np.full(len(pos), bool(no_slip))
    if no_slip and faces:
        beyond_slip = np.zeros(len(pos), bool)
        beyond_held = np.zeros(len(pos), bool)
        for axis in range(3):
            for side, outside in (("-", pos[:, axis] < container.lower[axis]), ("+", pos[:, axis] > container.upper[axis])):
                if "xyz"[axis] + side in faces:
                    beyond_slip |= outside
                else:
                    beyond_held |= outside
        held = beyond_held | ~beyond_slip
    return BoundarySet(pos, boundary_volumes(pos, h, gamma=wall_volume_factor(d, h)), grid, no_slip=held)


@nb.njit(cache=True)
def _keep_in_box(n, x, v, lo, hi, closed):
    for i in range(n):  # serial: see forces._integrate
        for c in range(3):
            if x[i, c] < lo[c]:
                x[i, c] = lo[c]
                if v[i, c] < 0.0:
                    v[i, c] = 0.0
            if (c < 2 or closed) and x[i, c] > hi[c]:
                x[i, c] = hi[c]
                if v[i, c] > 0.0:
                    v[i, c] = 0.0


@nb.njit(cache=True, inline="always")
def _pull_in_radially(x, v, i, cx, cy, r_max):
    """Move particle i onto radius r_max about (cx, cy) if beyond it; drop its outward radial velocity."""
    dx = x[i, 0] - cx
    dy = x[i, 1] - cy
    r = math.sqrt(dx * dx + dy * dy)
    if r > r_max and r > 0.0:
        ux = dx / r
        uy = dy / r
        x[i, 0] = cx + r_max * ux
        x[i, 1] = cy + r_max * uy
        vr = v[i, 0] * ux + v[i, 1] * uy
        if vr > 0.0:
            v[i, 0] -= vr * ux
            v[i, 1] -= vr * uy


@nb.njit(cache=True)
def _keep_in_cylinder(n, x, v, cx, cy, radius, bottom, top, closed):
    for i in range(n):  # serial: see forces._integrate
        if x[i, 2] < bottom:
            x[i, 2] = bottom
            if v[i, 2] < 0.0:
                v[i, 2] = 0.0
        if closed and x[i, 2] > top:
            x[i, 2] = top
            if v[i, 2] > 0.0:
                v[i, 2] = 0.0
        _pull_in_radially(x, v, i, cx, cy, radius)


@sized_kernel(cache=True)
def _keep_in_goblet(n, x, v, cx, cy, prof_r, prof_z, shell):
    # In the (r, z) half-plane the wall is the profile polyline; its outward normal of
    # segment (dr, dz) is (dz, -dr) / length (down at the floor, out at the side).
    rim = prof_z[-1]
    n_seg = prof_r.shape[0] - 1
    for i in nb.prange(n):
        if x[i, 2] > rim:
            continue  # above the rim: in flight or spilling, not the wall's business
        dx = x[i, 0] - cx
        dy = x[i, 1] - cy
        r = math.sqrt(dx * dx + dy * dy)
        z = x[i, 2]
        best = 1e300
        side = 0.0
        qr = 0.0
        qz = 0.0
        nr = 0.0
        nz = 0.0
        for k in range(n_seg):
            sr = prof_r[k + 1] - prof_r[k]
            sz = prof_z[k + 1] - prof_z[k]
            ln2 = sr * sr + sz * sz
            if ln2 == 0.0:
                continue
            t = ((r - prof_r[k]) * sr + (z - prof_z[k]) * sz) / ln2
            t = min(max(t, 0.0), 1.0)
            pr = prof_r[k] + t * sr
            pz = prof_z[k] + t * sz
            dist2 = (r - pr) ** 2 + (z - pz) ** 2
            if dist2 < best:
                ln = math.sqrt(ln2)
                best = dist2
                qr, qz, nr, nz = pr, pz, sz / ln, -sr / ln
                side = (r - pr) * nr + (z - pz) * nz
        if side <= 0.0 or best > shell * shell:
            continue  # inside, or far outside (spilled over the rim earlier)
        # Onto the wall; drop the outward normal velocity.
        if r > 0.0:
            ux = dx / r
            uy = dy / r
        else:
            ux = 1.0
            uy = 0.0
        x[i, 0] = cx + qr * ux
        x[i, 1] = cy + qr * uy
        x[i, 2] = qz
        vn = (v[i, 0] * ux + v[i, 1] * uy) * nr + v[i, 2] * nz
        if vn > 0.0:
            v[i, 0] -= vn * nr * ux
            v[i, 1] -= vn * nr * uy
            v[i, 2] -= vn * nz


def keep_inside(container, n: int, x: np.ndarray, v: np.ndarray, *, particle_diameter: float):
    """Put the first ``n`` particles that crossed the container surface back onto it (in place).

    The outward velocity of a particle put back is dropped (an inelastic wall; see the
    module docstring); a goblet only catches particles within 2 d outside its wall.

    Parameters
    ----------
    container : Box, Cylinder or Goblet
    n : int
        Active particles, 0 <= n <= len(x).
    x, v : ndarray of float64, shape (cap, 3), C-contiguous
        Positions [m] and velocities [m/s], changed in place.
    particle_diameter : float, keyword-only
        d [m].
    """
    if not (x.dtype == v.dtype == np.float64 and x.shape == v.shape and x.ndim == 2 and x.shape[1] == 3
            and x.flags.c_contiguous and v.flags.c_contiguous and 0 <= n <= x.shape[0]):
        raise ValueError(f"x and v must be C-contiguous float64 (cap, 3) arrays and 0 <= n <= cap; got "
                         f"{x.dtype} {x.shape}, {v.dtype} {v.shape}, n = {n}")
    d = float(particle_diameter)
    if isinstance(container, Box):
        _keep_in_box(n, x, v, container.lower, container.upper, container.closed)
    elif isinstance(container, Cylinder):
        _keep_in_cylinder(n, x, v, container.center[0], container.center[1], container.radius, container.bottom,
                          container.bottom + container.height, container.closed)
    elif isinstance(container, Goblet):
        _keep_in_goblet(n, x, v, container.center[0], container.center[1],
                        np.ascontiguousarray(container.profile[:, 0]), np.ascontiguousarray(container.profile[:, 1]),
                        2.0 * d)
    else:
        raise TypeError(f"no wall handling for container {type(container).__name__}")
