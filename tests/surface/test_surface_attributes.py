"""Vertex normals from the field, SPH-interpolated attributes, smoothing and decimation, against known answers."""

import numpy as np
import pytest

from mpfluids.kernels import kernel_value
from mpfluids.surface import Grid, extract_surfaces, is_watertight, mesh_volume
from mpfluids.surface.marching import march
from mpfluids.surface.attributes import field_normals, interpolate_attribute, mesh_vertex_normals
from mpfluids.surface.colour_field import particle_volumes
from mpfluids.surface.postprocess import decimate_mesh, smooth_mesh


def _sphere_field(radius=1.0, spacing=0.1):
    grid = Grid.covering([-radius] * 3, [radius] * 3, spacing, 3 * spacing)
    p = grid.points()
    return grid, (radius - np.linalg.norm(p, axis=-1)).astype(np.float32)


def test_field_normals_on_analytic_sphere():
    grid, f = _sphere_field()
    mesh = march(f, grid)
    n = field_normals(f, mesh.vertices, grid=grid)
    radial = mesh.vertices / np.linalg.norm(mesh.vertices, axis=1, keepdims=True)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-6)
    assert np.min(np.einsum("ij,ij->i", n, radial)) > 0.995


def _block(nx=10, ny=8, nz=6, d=0.1):
    g = np.stack(np.meshgrid(*(np.arange(k) * d for k in (nx, ny, nz)), indexing="ij"), axis=-1).reshape(-1, 3)
    return g


@pytest.mark.parametrize("method", ["symmetric", "multiphase"])
def test_normals_point_out_of_each_phase(method):
    x = _block()
    phase = (x[:, 0] > 0.45).astype(np.int32)  # two phases side by side
    res = extract_surfaces(x, phase, [500.0, 1000.0], method=method, particle_diameter=0.1, support_radius=0.2)
    for k, mesh in enumerate(res.meshes):
        n = field_normals(res.fields[k], mesh.vertices, faces=mesh.faces)
        centre = x[phase == k].mean(axis=0)
        out = mesh.vertices - centre
        assert np.all(np.einsum("ij,ij->i", n, out) > 0), (method, k)
        # and they agree with the triangles' orientation (which faces out of the phase)
        tri = mesh_vertex_normals(mesh.vertices, mesh.faces)
        assert np.median(np.einsum("ij,ij->i", n, tri)) > 0.9


def test_interpolated_velocity_of_uniformly_moving_block_is_that_velocity():
    x = _block()
    u = np.array([0.3, -1.2, 2.5])
    vel = np.tile(u, (x.shape[0], 1))
    res = extract_surfaces(x, np.zeros(len(x), dtype=np.int32), [1000.0], method="anisotropic",
                           particle_diameter=0.1, support_radius=0.2)
    verts = res.meshes[0].vertices
    got = interpolate_attribute(verts, x, vel, support_radius=0.2)
    np.testing.assert_allclose(got, np.broadcast_to(u, got.shape), rtol=1e-12)


def test_interpolation_matches_naive_sum():
    rng = np.random.default_rng(4)
    x = rng.uniform(0, 1, (400, 3))
    a = np.sin(3 * x[:, 0]) + x[:, 1] ** 2
    pts = rng.uniform(0.1, 0.9, (50, 3))
    h = 0.25
    got = interpolate_attribute(pts, x, a, support_radius=h)
    vol = particle_volumes(x, h)
    w = vol[None, :] * kernel_value(np.linalg.norm(pts[:, None, :] - x[None, :, :], axis=-1), h)
    np.testing.assert_allclose(got, (w @ a) / w.sum(axis=1), rtol=1e-12)
    # a linear field is reproduced to first order in h away from the boundary
    lin = interpolate_attribute(pts, x, 2.0 * x[:, 0], support_radius=h)
    assert np.abs(lin - 2.0 * pts[:, 0]).mean() < 0.05


def test_smoothing_keeps_volume_and_rounds_the_staircase():
    grid, f = _sphere_field(spacing=0.1)
    mesh = march(np.sign(f), grid)  # a voxelised sphere: vertices at edge midpoints, a staircase
    r0 = np.linalg.norm(mesh.vertices, axis=1)
    v, change = smooth_mesh(mesh.vertices, mesh.faces, iterations=20)
    assert abs(change) < 1e-3
    assert abs(change) == pytest.approx(abs(mesh_volume(type(mesh)(v, mesh.faces)) / mesh_volume(mesh) - 1), abs=1e-12)
    assert np.std(np.linalg.norm(v, axis=1)) < 0.5 * np.std(r0)
    _, uncorrected = smooth_mesh(mesh.vertices, mesh.faces, iterations=20, preserve_volume=False)
    assert abs(uncorrected) > 10 * abs(change)  # the correction is what keeps the volume


def test_decimation_reduces_triangles_and_reports_volume_change():
    grid, f = _sphere_field(spacing=0.08)
    mesh = march(f, grid)
    v, faces, change = decimate_mesh(mesh.vertices, mesh.faces, target_reduction=0.6)
    assert faces.shape[0] < 0.5 * mesh.faces.shape[0]
    assert abs(change) < 0.01
    assert change == pytest.approx(mesh_volume(type(mesh)(v, faces)) / mesh_volume(mesh) - 1, abs=1e-12)
    assert is_watertight(type(mesh)(v, faces))
