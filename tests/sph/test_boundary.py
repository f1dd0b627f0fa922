"""Container walls: boundary sampling and volumes, and the keep-inside safety net."""

import numpy as np
import pytest

from mpfluids.containers import Box, Cylinder, Goblet
from mpfluids.kernels import lattice_number_density
from mpfluids.sph.boundary import boundary_volumes, keep_inside, wall_volume_factor


def test_flat_wall_volume_equals_lattice_volume():
    # A large flat wall sampled at the lattice spacing gets V_b = V0 = 1 / delta_lattice.
    d, h = 0.1, 0.2
    ax = np.arange(-20, 21) * d
    gx, gy = np.meshgrid(ax, ax, indexing="ij")
    wall = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
    vol = boundary_volumes(wall, h, gamma=wall_volume_factor(d, h))
    centre = np.argmin(np.linalg.norm(wall, axis=1))
    assert vol[centre] * lattice_number_density(d, h) == pytest.approx(1.0, rel=1e-12)
    # A wall sampled twice as densely has half the volume per particle (Akinci's point).
    dense = np.column_stack([(gx / 2).ravel(), (gy / 2).ravel(), np.zeros(gx.size)])
    vd = boundary_volumes(dense, h, gamma=wall_volume_factor(d, h))
    assert vd[centre] == pytest.approx(vol[centre] / 4, rel=0.05)


@pytest.mark.parametrize("container, outside, inward", [
    (Box(np.zeros(3), np.ones(3), closed=True), [[1.2, 0.5, 0.5], [0.5, -0.1, 0.5], [0.5, 0.5, 1.05]],
     [[-1, 0, 0], [0, 1, 0], [0, 0, -1]]),
    (Cylinder(np.array([0.0, 0.0]), 1.0, 0.0, 2.0, closed=False), [[1.1, 0.0, 1.0], [0.0, -1.02, 0.5], [0.3, 0.2, -0.05]],
     [[-1, 0, 0], [0, 1, 0], [0, 0, 1]]),
    (Goblet(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]]), np.zeros(2)), [[1.05, 0.0, 1.0], [0.0, 0.5, -0.03]],
     [[-1, 0, 0], [0, 0, 1]]),
    # A sloped bowl: through the floor off the axis is pushed back along the wall's normal.
    (Goblet(np.array([[0.0, 0.0], [1.0, 0.5], [1.5, 2.0]]), np.zeros(2)), [[0.6, 0.0, 0.25], [0.0, 0.4, 0.15]],
     [[-0.4472136, 0, 0.894427], [0, -0.4472136, 0.894427]]),
])
def test_keep_inside_puts_particles_back_and_stops_outward_motion(container, outside, inward):
    d = 0.1
    x = np.array(outside, float)
    v = -3.0 * np.array(inward, float) + np.array([0.0, 0.0, 0.0])  # moving outwards
    keep_inside(container, len(x), x, v, particle_diameter=d)
    assert np.all(container.contains(x, tol=1e-9))
    assert np.all(np.einsum("ij,ij->i", v, -np.array(inward, float)) <= 1e-12)


def test_keep_inside_leaves_interior_and_spilled_particles_alone():
    d = 0.1
    gob = Goblet(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]]), np.zeros(2))
    x = np.array([[0.5, 0.0, 1.0], [3.0, 0.0, 1.0], [2.0, 0.0, 3.0]])  # inside, spilled, above the rim
    v = np.ones_like(x)
    x0, v0 = x.copy(), v.copy()
    keep_inside(gob, len(x), x, v, particle_diameter=d)
    assert np.array_equal(x, x0) and np.array_equal(v, v0)
