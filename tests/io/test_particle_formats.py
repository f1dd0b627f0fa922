"""Foreign particle files: a real SPlisHSPlasH export, and VTU / PLY / VTK files written by VTK itself."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from mpfluids.io.frame import ParticleFileError
from mpfluids.io.particles import (PhaseSource, build_frame, common_frames, expand_pattern, from_z_up,
                                   parse_frames, parse_phase_source, read_bgeo, read_particles, read_ply_points,
                                   read_vtk_legacy, read_vtk_xml, select_frames, support_radius_from, to_z_up)

DATA = Path(__file__).resolve().parents[1] / "data" / "splishsplash"
EXPECTED = json.loads((DATA / "expected.json").read_text())

vtk = pytest.importorskip("vtk")
pv = pytest.importorskip("pyvista")
from vtk.util.numpy_support import numpy_to_vtk  # noqa: E402


# ---------------------------------------------------------------- the real SPlisHSPlasH export

@pytest.mark.parametrize("model", ["heavy", "light"])
def test_splishsplash_vtk_counts_box_and_bgeo_agree(model):
    frames = expand_pattern(DATA / "vtk" / f"ParticleData_{model}_{{}}.vtk")
    assert [k for k, _ in frames] == EXPECTED["frames"]
    lower, upper = np.array(EXPECTED["tank_lower"]), np.array(EXPECTED["tank_upper"])
    for k, path in frames:
        a = read_vtk_legacy(path)
        assert a.n == EXPECTED["particles"][model]
        assert np.all(a.positions >= lower) and np.all(a.positions <= upper)
        assert a.attributes["velocity"].shape == (a.n, 3) and a.attributes["density"].shape == (a.n,)
        # The same particles through SPlisHSPlasH's other exporter (partio, BGEO): identical
        b = read_bgeo(DATA / "partio" / f"ParticleData_{model}_{k}.bgeo")
        np.testing.assert_array_equal(b.positions, a.positions)
        np.testing.assert_array_equal(b.attributes["velocity"], a.attributes["velocity"])
        np.testing.assert_array_equal(b.attributes["density"], a.attributes["density"])
        np.testing.assert_array_equal(b.attributes["id"], a.attributes["id"])
        # and through VTK's own reader
        m = pv.read(path)
        np.testing.assert_array_equal(a.positions, m.points)
        np.testing.assert_array_equal(a.attributes["velocity"], m.point_data["velocity"])


def test_splishsplash_density_near_rest_in_first_frame():
    # Physics check of the attribute decoding: a block at rest has about its rest density.
    for model, rho0 in (("heavy", 1000.0), ("light", 500.0)):
        a = read_particles(DATA / "vtk" / f"ParticleData_{model}_1.vtk")
        assert np.median(a.attributes["density"]) == pytest.approx(rho0, rel=0.05)


def test_bgeo_files_shipped_with_splishsplash():
    """partio-written BGEO files that come with pySPlisHSPlasH (sphere.bgeo: points in the unit ball)."""
    models = Path(sys.executable).parent / "data" / "models"
    if not (models / "sphere.bgeo").exists():
        pytest.skip("pySPlisHSPlasH's models are not installed")
    d = read_bgeo(models / "sphere.bgeo")
    r = np.linalg.norm(d.positions, axis=1)
    assert d.n > 1000 and r.max() <= 1.0 + 1e-6 and r.max() > 0.95


# ---------------------------------------------------------------- files written by VTK

def _particles(n=300, seed=3):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, (n, 3)).astype(np.float32)
    v = rng.normal(size=(n, 3)).astype(np.float32)
    rho = rng.uniform(900, 1100, n).astype(np.float32)
    return x, v, rho


def _vtk_polydata(x, v, rho):
    pts = vtk.vtkPoints()
    pts.SetData(numpy_to_vtk(x, deep=True))
    pd = vtk.vtkPolyData()
    pd.SetPoints(pts)
    verts = vtk.vtkCellArray()
    for i in range(x.shape[0]):
        verts.InsertNextCell(1)
        verts.InsertCellPoint(i)
    pd.SetVerts(verts)
    va = numpy_to_vtk(v, deep=True)
    va.SetName("velocity")
    ra = numpy_to_vtk(rho, deep=True)
    ra.SetName("density")
    pd.GetPointData().AddArray(va)
    pd.GetPointData().AddArray(ra)
    return pd


@pytest.mark.parametrize("mode", ["ascii", "binary", "appended_raw", "appended_base64"])
@pytest.mark.parametrize("compressor", ["none", "zlib", "lzma"])
@pytest.mark.parametrize("header", ["UInt32", "UInt64"])
def test_vtu_all_vtk_data_modes(tmp_path, mode, compressor, header):
    x, v, rho = _particles()
    ug = vtk.vtkAppendFilter()
    ug.AddInputData(_vtk_polydata(x, v, rho))
    ug.Update()
    w = vtk.vtkXMLUnstructuredGridWriter()
    w.SetInputData(ug.GetOutput())
    path = tmp_path / "p.vtu"
    w.SetFileName(str(path))
    {"ascii": w.SetDataModeToAscii, "binary": w.SetDataModeToBinary}.get(mode, w.SetDataModeToAppended)()
    if mode.startswith("appended"):
        w.SetEncodeAppendedData(mode == "appended_base64")
    {"none": w.SetCompressorTypeToNone, "zlib": w.SetCompressorTypeToZLib,
     "lzma": w.SetCompressorTypeToLZMA}[compressor]()
    w.SetBlockSize(1024)  # several compressed blocks per array
    getattr(w, f"SetHeaderTypeTo{header}")()
    assert w.Write() == 1
    d = read_vtk_xml(path)
    np.testing.assert_array_equal(d.positions, x)
    tol = dict(rtol=1e-6) if mode == "ascii" else dict(rtol=0)
    np.testing.assert_allclose(d.attributes["velocity"], v, **tol)
    np.testing.assert_allclose(d.attributes["density"], rho, **tol)


def test_vtp_and_legacy_vtk_from_vtk_writers(tmp_path):
    x, v, rho = _particles(seed=5)
    pd = _vtk_polydata(x, v, rho)
    w = vtk.vtkXMLPolyDataWriter()
    w.SetInputData(pd)
    w.SetFileName(str(tmp_path / "p.vtp"))
    w.Write()
    d = read_particles(tmp_path / "p.vtp")
    np.testing.assert_array_equal(d.positions, x)
    np.testing.assert_array_equal(d.attributes["velocity"], v)
    for binary in (True, False):
        for version in (42, 51):
            lw = vtk.vtkPolyDataWriter()
            lw.SetInputData(pd)
            lw.SetFileName(str(tmp_path / "p.vtk"))
            lw.SetFileTypeToBinary() if binary else lw.SetFileTypeToASCII()
            lw.SetFileVersion(version)
            lw.Write()
            d = read_particles(tmp_path / "p.vtk")
            ref = pv.read(tmp_path / "p.vtk")  # VTK's reader on the same (ASCII: 6-digit) text
            np.testing.assert_array_equal(d.positions, ref.points)
            np.testing.assert_array_equal(d.attributes["density"], ref.point_data["density"])
            np.testing.assert_array_equal(d.attributes["velocity"], ref.point_data["velocity"])
            np.testing.assert_allclose(d.positions, x, rtol=0, atol=0 if binary else 1e-6)


@pytest.mark.parametrize("binary", [True, False])
def test_ply_points_from_vtk_writer(tmp_path, binary):
    x, v, rho = _particles(seed=7)
    pd = _vtk_polydata(x, v, rho)
    nrm = numpy_to_vtk(v / np.linalg.norm(v, axis=1, keepdims=True), deep=True)
    nrm.SetName("Normals")
    pd.GetPointData().SetNormals(nrm)
    w = vtk.vtkPLYWriter()
    w.SetInputData(pd)
    w.SetFileName(str(tmp_path / "p.ply"))
    w.SetFileTypeToBinary() if binary else w.SetFileTypeToASCII()
    w.Write()
    d = read_ply_points(tmp_path / "p.ply")
    ref = pv.read(tmp_path / "p.ply")
    np.testing.assert_array_equal(d.positions, ref.points)
    np.testing.assert_allclose(d.positions, x, rtol=0, atol=0 if binary else 1e-6)
    np.testing.assert_allclose(d.attributes["normal"], v / np.linalg.norm(v, axis=1, keepdims=True),
                               rtol=0, atol=1e-7 if binary else 1e-6)


def test_ply_extra_properties_big_endian_and_ascii(tmp_path):
    x, v, rho = _particles(n=50, seed=9)
    header = ("ply\nformat {fmt} 1.0\nelement vertex 50\nproperty float x\nproperty float y\nproperty float z\n"
              "property float vx\nproperty float vy\nproperty float vz\nproperty double density\nend_header\n")
    rows = np.concatenate([x, v, rho[:, None]], axis=1)
    (tmp_path / "a.ply").write_text(header.format(fmt="ascii")
                                    + "\n".join(" ".join(repr(float(c)) for c in r) for r in rows) + "\n")
    rec = np.empty(50, dtype=[("p", ">f4", 6), ("d", ">f8")])
    rec["p"], rec["d"] = rows[:, :6], rho
    (tmp_path / "b.ply").write_bytes(header.format(fmt="binary_big_endian").encode() + rec.tobytes())
    for name in ("a.ply", "b.ply"):
        d = read_particles(tmp_path / name)
        np.testing.assert_array_equal(d.positions, x)
        np.testing.assert_array_equal(d.attributes["velocity"], v)
        np.testing.assert_allclose(d.attributes["density"], rho, rtol=1e-7)


def test_same_particles_through_every_format_give_the_same_frame(tmp_path):
    """The SPlisHSPlasH frame rewritten by VTK as VTU and PLY, plus its own BGEO: one ParticleFrame."""
    frames = {}
    for fmt in ("vtk", "vtu", "ply", "bgeo"):
        srcs = []
        for model in ("heavy", "light"):
            vtk_file = DATA / "vtk" / f"ParticleData_{model}_3.vtk"
            if fmt == "vtk":
                path = vtk_file
            elif fmt == "bgeo":
                path = DATA / "partio" / f"ParticleData_{model}_3.bgeo"
            else:
                m = pv.read(vtk_file)
                path = tmp_path / f"{model}_3.{fmt}"
                if fmt == "vtu":
                    m.save(path, binary=True)
                else:
                    poly = pv.PolyData(np.asarray(m.points))
                    w = vtk.vtkPLYWriter()
                    w.SetInputData(poly)
                    w.SetFileName(str(path))
                    w.Write()
            srcs.append(PhaseSource(model, str(path), {3: path}))
        frames[fmt] = build_frame(srcs, 3, particle_radius=0.05, up="y")
    ref = frames["vtk"]
    assert ref.phase_names == ["heavy", "light"]
    assert np.bincount(ref.phase).tolist() == [EXPECTED["particles"]["heavy"], EXPECTED["particles"]["light"]]
    assert ref.particle_diameter == pytest.approx(0.1) and ref.support_radius == pytest.approx(0.2)
    for fmt, f in frames.items():
        np.testing.assert_array_equal(f.positions, ref.positions, err_msg=fmt)
        np.testing.assert_array_equal(f.phase, ref.phase, err_msg=fmt)
    np.testing.assert_array_equal(frames["vtu"].velocities, ref.velocities)
    np.testing.assert_array_equal(frames["bgeo"].density, ref.density)
    # y-up -> z-up: SPlisHSPlasH's floor y = 0 becomes z = 0, the fluid lies above it
    assert ref.positions[:, 2].min() >= 0.0


# ---------------------------------------------------------------- patterns, frames, axes, options

def test_expand_pattern_sorts_numerically_and_rejects_ambiguity(tmp_path):
    for k in (10, 2, 1):
        (tmp_path / f"p_{k}.vtk").write_text("x")
    (tmp_path / "p_x.vtk").write_text("x")
    assert [k for k, _ in expand_pattern(tmp_path / "p_{}.vtk")] == [1, 2, 10]
    (tmp_path / "p_02.vtk").write_text("x")
    with pytest.raises(ParticleFileError, match="frame 2"):
        expand_pattern(tmp_path / "p_{}.vtk")
    with pytest.raises(ParticleFileError, match="no file matches"):
        expand_pattern(tmp_path / "q_{}.vtk")


def test_frame_selection():
    nums = [1, 2, 3, 4, 5, 7, 9]
    assert select_frames(nums, "2:5") == [2, 3, 4, 5]
    assert select_frames(nums, "3:") == [3, 4, 5, 7, 9]
    assert select_frames(nums, ":4:2") == [1, 3]
    assert select_frames(nums, "7") == [7]
    assert select_frames(nums, None) == nums
    for bad in ("a:b", "5:2", "1:2:0", "1:2:3:4", ""):
        with pytest.raises(ValueError, match="--frames"):
            parse_frames(bad)


def test_y_up_rotation_is_proper_and_inverted():
    rng = np.random.default_rng(1)
    p = rng.normal(size=(20, 3))
    q = to_z_up(p, "y")
    np.testing.assert_allclose(q, np.stack([p[:, 0], -p[:, 2], p[:, 1]], axis=1))
    np.testing.assert_allclose(from_z_up(q, "y"), p)
    # right-handed: the cross product survives the rotation
    np.testing.assert_allclose(np.cross(q[0], q[1]), to_z_up(np.cross(p[0], p[1]), "y"), atol=1e-12)
    np.testing.assert_array_equal(to_z_up(p, "z"), p)


def test_support_radius_options_match_splashsurf_convention():
    assert support_radius_from(0.1) == pytest.approx(0.2)
    # splashsurf: compact support = 2 x smoothing length x particle radius
    assert support_radius_from(0.1, smoothing_length=2.0) == pytest.approx(0.2)
    assert support_radius_from(0.1, smoothing_length=1.5) == pytest.approx(0.15)
    with pytest.raises(ValueError):
        support_radius_from(0.1, support_radius=0.05)


def test_phase_arguments_and_errors(tmp_path):
    s = parse_phase_source(f"heavy={DATA}/vtk/ParticleData_heavy_{{}}.vtk")
    t = parse_phase_source(f"light={DATA}/vtk/ParticleData_light_{{}}.vtk")
    assert s.name == "heavy" and sorted(s.files) == EXPECTED["frames"]
    assert common_frames([s, t]) == EXPECTED["frames"]
    f = build_frame([s, t], 2, particle_diameter=0.1, rest_density={"heavy": 1000, "light": 500})
    assert f.rest_density.tolist() == [1000.0, 500.0]
    with pytest.raises(ValueError, match="NAME=PATTERN"):
        parse_phase_source("no_equals_sign.vtk")
    with pytest.raises(ValueError, match="every phase"):
        build_frame([s, t], 2, particle_diameter=0.1, rest_density={"heavy": 1000})
    with pytest.raises(ValueError, match="exactly one"):
        build_frame([s, t], 2)
    with pytest.raises(ParticleFileError, match="frame 99"):
        build_frame([s, t], 99, particle_radius=0.05)
    bad = tmp_path / "bad.vtk"
    bad.write_bytes(b"# vtk DataFile Version 3.0\nx\nBINARY\nDATASET POLYDATA\nPOINTS 10 float\n\x00\x00")
    with pytest.raises(ParticleFileError, match="bad.vtk.*POINTS.*truncated"):
        read_particles(bad)
