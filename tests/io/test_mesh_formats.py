"""Mesh writers read back by VTK's own readers (PLY, legacy VTK, VTP, OBJ): geometry, normals, attributes."""

import numpy as np
import pytest

from mpfluids.io.mesh import MESH_FORMATS, read_mesh, read_ply, write_mesh, write_ply

pv = pytest.importorskip("pyvista")


def _sphere():
    s = pv.Sphere(radius=0.7, theta_resolution=24, phi_resolution=16).triangulate()
    v = np.asarray(s.points, dtype=np.float64)
    f = np.asarray(s.faces).reshape(-1, 4)[:, 1:]
    normals = v / np.linalg.norm(v, axis=1, keepdims=True)
    attrs = {"velocity": np.stack([v[:, 1], -v[:, 0], 0 * v[:, 2] + 0.5], axis=1), "density": 1000 + v[:, 2]}
    return v, f, normals, attrs


@pytest.mark.parametrize("fmt", MESH_FORMATS)
def test_vtk_reads_what_we_write(tmp_path, fmt):
    v, f, n, attrs = _sphere()
    path = write_mesh(tmp_path / f"s.{fmt}", v, f, normals=n, attributes=attrs, comment="unit test -- sphere")
    assert not list(tmp_path.glob(".*part*"))  # no temporary left
    m = pv.read(path)
    if fmt == "obj":  # VTK's OBJ reader splits vertices by (v, vn) pair; compare per corner
        faces = np.asarray(m.faces).reshape(-1, 4)[:, 1:]
        np.testing.assert_allclose(np.asarray(m.points)[faces], v[f], atol=1e-6)
        np.testing.assert_allclose(np.asarray(m.point_data["Normals"])[faces], n[f], atol=1e-6)
        return
    np.testing.assert_array_equal(np.asarray(m.points), v.astype(np.float32))
    np.testing.assert_array_equal(np.asarray(m.faces).reshape(-1, 4)[:, 1:], f)
    if fmt == "ply":  # VTK's PLY reader names the normals' array "Normals" and drops other properties
        np.testing.assert_array_equal(m.point_data["Normals"], n.astype(np.float32))
        return
    np.testing.assert_array_equal(m.point_data["Normals"], n.astype(np.float32))
    np.testing.assert_array_equal(m.point_data["velocity"], attrs["velocity"].astype(np.float32))
    np.testing.assert_array_equal(m.point_data["density"], attrs["density"].astype(np.float32))


def test_ply_round_trip_keeps_attributes_and_read_ply_signature(tmp_path):
    v, f, n, attrs = _sphere()
    write_ply(tmp_path / "s.ply", v, f, normals=n, attributes=attrs)
    back = read_mesh(tmp_path / "s.ply")
    np.testing.assert_array_equal(back.normals, n.astype(np.float32))
    np.testing.assert_array_equal(back.attributes["velocity"], attrs["velocity"].astype(np.float32))
    np.testing.assert_array_equal(back.attributes["density"], attrs["density"].astype(np.float32))
    vv, ff = read_ply(tmp_path / "s.ply")
    np.testing.assert_array_equal(vv, v.astype(np.float32))
    np.testing.assert_array_equal(ff, f)
    write_mesh(tmp_path / "s.obj", v, f, normals=n)
    o = read_mesh(tmp_path / "s.obj")
    np.testing.assert_allclose(o.vertices, v, atol=1e-6)
    np.testing.assert_allclose(o.normals, n, atol=1e-6)


def test_write_mesh_rejects_bad_input(tmp_path):
    v, f, n, attrs = _sphere()
    with pytest.raises(ValueError, match="mesh format 'stl'"):
        write_mesh(tmp_path / "s.stl", v, f)
    with pytest.raises(ValueError, match="normals"):
        write_mesh(tmp_path / "s.ply", v, f, normals=n[:-1])
    with pytest.raises(ValueError, match="attribute 'density'"):
        write_mesh(tmp_path / "s.vtk", v, f, attributes={"density": attrs["density"][:3]})
    with pytest.raises(ValueError, match="outside"):
        write_mesh(tmp_path / "s.vtp", v, f + len(v))
