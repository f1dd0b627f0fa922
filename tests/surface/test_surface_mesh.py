"""Meshes: PLY round trip, orientation, watertightness, and the 5,000-particle sphere volume."""

import numpy as np
import pytest

import surface_cases as sc
from mpfluids.io.mesh import MeshFileError, read_ply, write_ply
from mpfluids.surface import Grid, extract_surfaces, is_watertight, mesh_area, mesh_volume
from mpfluids.surface.marching import Mesh, march


def test_ply_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    v = rng.normal(size=(50, 3))
    f = rng.integers(0, 50, size=(80, 3))
    p = write_ply(tmp_path / "m.ply", v, f, comment="test\nmesh")
    assert p.read_bytes().startswith(b"ply\nformat binary_little_endian 1.0\n")
    v2, f2 = read_ply(p)
    assert v2.dtype == np.float32 and f2.dtype == np.int32
    np.testing.assert_array_equal(v2, v.astype(np.float32))
    np.testing.assert_array_equal(f2, f)


def test_ply_empty_mesh_and_errors(tmp_path):
    v, f = read_ply(write_ply(tmp_path / "e.ply", np.zeros((0, 3)), np.zeros((0, 3), dtype=int)))
    assert v.shape == (0, 3) and f.shape == (0, 3)
    with pytest.raises(ValueError, match="faces"):
        write_ply(tmp_path / "bad.ply", np.zeros((3, 3)), [[0, 1, 3]])
    (tmp_path / "a.ply").write_text("ply\nformat ascii 1.0\nelement vertex 0\nend_header\n")
    with pytest.raises(MeshFileError, match="ascii"):
        read_ply(tmp_path / "a.ply")


def test_march_world_coordinates_outward_and_closed():
    """A ball of radius 0.3 m centred at (1, 2, 3), touching nothing: exact geometry."""
    g = Grid.covering([0.6, 1.6, 2.6], [1.4, 2.4, 3.4], 0.02, 0.05)
    p = g.points()
    f = (0.3 - np.linalg.norm(p - [1.0, 2.0, 3.0], axis=-1)).astype(np.float32)
    m = march(f, g)
    np.testing.assert_allclose(m.vertices.mean(0), [1.0, 2.0, 3.0], atol=1e-3)
    np.testing.assert_allclose(np.linalg.norm(m.vertices - [1, 2, 3], axis=1), 0.3, atol=2e-3)
    assert mesh_volume(m) == pytest.approx(4 / 3 * np.pi * 0.3**3, rel=0.01)  # > 0: outward
    assert mesh_area(m) == pytest.approx(4 * np.pi * 0.3**2, rel=0.01)
    assert is_watertight(m)


def test_march_closes_a_phase_cut_by_the_grid_border():
    g = Grid(origin=[0, 0, 0], spacing=0.1, shape=(10, 10, 10))
    f = np.ones(g.shape, dtype=np.float32)  # fills the whole grid
    m = march(f, g)
    assert is_watertight(m) and mesh_volume(m) > 0


def test_watertight_detects_a_hole_and_a_flip():
    tet = Mesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]]),
               np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]))
    assert is_watertight(tet) and mesh_volume(tet) == pytest.approx(1 / 6)
    assert not is_watertight(Mesh(tet.vertices, tet.faces[:3]))
    flipped = tet.faces.copy()
    flipped[0] = flipped[0, ::-1]
    assert not is_watertight(Mesh(tet.vertices, flipped))


@pytest.fixture(scope="module")
def sphere_case():
    return sc.sphere(5000)


def test_sphere_of_5000_particles_symmetric_volume_and_watertight(sphere_case):
    c = sphere_case
    assert 4800 < len(c.positions) < 5200
    res = extract_surfaces(c.positions, c.phase, c.rest_density, method="symmetric",
                           particle_diameter=c.d, support_radius=c.h)
    (m,) = res.meshes
    assert is_watertight(m)
    assert mesh_volume(m) == pytest.approx(c.particle_volume(0), rel=0.10)
    # Vertices in world coordinates, around the particles.
    np.testing.assert_allclose(m.vertices.mean(0), c.positions.mean(0), atol=0.5 * c.d)


@pytest.mark.parametrize("method", ["anisotropic", "multiphase"])
def test_sphere_meshes_of_the_other_methods_are_closed_and_outward(sphere_case, method):
    c = sphere_case
    res = extract_surfaces(c.positions, c.phase, c.rest_density, method=method,
                           particle_diameter=c.d, support_radius=c.h)
    (m,) = res.meshes
    assert is_watertight(m) and mesh_volume(m) > 0.5 * c.particle_volume(0)
