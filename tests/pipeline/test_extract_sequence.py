"""The sequence driver on a real SPlisHSPlasH export: names, watertight meshes, resume, normals, attributes, USD."""

import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

from mpfluids.io.mesh import read_mesh, read_ply
from mpfluids.io.particles import read_particles
from mpfluids.surface import Mesh, is_watertight
from mpfluids.pipeline.sequence import (PatternFrames, extract_sequence, kernels_cached, mesh_path,
                                       open_frames, parse_rest_densities)

DATA = Path(__file__).resolve().parents[1] / "data" / "splishsplash"
EXPECTED = json.loads((DATA / "expected.json").read_text())


def _frames(**kw):
    # as the command line gives them: heavy='export/vtk/ParticleData_heavy_{}.vtk' ... --particle-radius 0.05 --up y
    return open_frames([f"{m}={DATA}/vtk/ParticleData_{m}_{{}}.vtk" for m in ("heavy", "light")], particle_radius=0.05,
                       up="y", frame_interval=EXPECTED["frame_interval"], **kw)


@pytest.fixture(scope="module")
def full_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("meshes")
    summary = extract_sequence(_frames(), out, method="multiphase", progress=False)
    return out, summary


@pytest.mark.slow
def test_one_watertight_mesh_per_phase_and_frame_named_as_a_sequence(full_run):
    out, summary = full_run
    frames = EXPECTED["frames"]
    assert summary.computed == frames and summary.skipped == []
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(f"{m}_{k:04d}.ply" for m in ("heavy", "light") for k in frames)
    for k in frames:
        verts, parts = [], []
        for m in ("heavy", "light"):
            v, f = read_ply(out / f"{m}_{k:04d}.ply")
            assert f.shape[0] > 100 and is_watertight(Mesh(v, f)), (m, k)
            verts.append(v)
            parts.append(read_particles(DATA / "vtk" / f"ParticleData_{m}_{k}.vtk").positions)
        # written in the input's (y-up) axes: the meshes together wrap the particles they came from
        v, x = np.concatenate(verts), np.concatenate(parts)
        r = EXPECTED["particle_radius"]
        np.testing.assert_allclose(v.min(axis=0), x.min(axis=0), atol=2 * r)
        np.testing.assert_allclose(v.max(axis=0), x.max(axis=0), atol=2 * r)
    assert kernels_cached(method="multiphase", vertex_data=False)  # this run left its stamp


@pytest.mark.slow
def test_killed_run_resumes_without_recomputing_finished_frames(tmp_path):
    class Killed(Exception):
        pass

    def kill_after_two(number, paths):
        if number == EXPECTED["frames"][1]:
            raise Killed

    with pytest.raises(Killed):
        extract_sequence(_frames(), tmp_path, method="symmetric", progress=False, on_frame=kill_after_two)
    done = EXPECTED["frames"][:2]
    stamps = {p: p.stat().st_mtime_ns for k in done for p in (mesh_path(tmp_path, m, k, "ply") for m in ("heavy", "light"))}
    assert len(list(tmp_path.glob("*.ply"))) == 4 and not list(tmp_path.glob(".*"))
    summary = extract_sequence(_frames(), tmp_path, method="symmetric", progress=False)
    assert summary.skipped == done and summary.computed == EXPECTED["frames"][2:]
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
    assert len(list(tmp_path.glob("*.ply"))) == 2 * len(EXPECTED["frames"])


@pytest.mark.slow
def test_frames_in_worker_processes_give_the_same_files_and_skip_finished_ones(full_run, tmp_path):
    serial_dir, _ = full_run
    frames = EXPECTED["frames"]
    done = frames[0]
    for m in ("heavy", "light"):  # a finished frame, as a killed run leaves it
        shutil.copy2(mesh_path(serial_dir, m, done, "ply"), tmp_path)
    stamps = {p: p.stat().st_mtime_ns for p in tmp_path.iterdir()}
    summary = extract_sequence(_frames(), tmp_path, method="multiphase", progress=False, jobs=2)
    assert summary.skipped == [done] and summary.computed == frames[1:]
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
    for k in frames:
        for m in ("heavy", "light"):
            assert mesh_path(tmp_path, m, k, "ply").read_bytes() == mesh_path(serial_dir, m, k, "ply").read_bytes(), (m, k)
    with pytest.raises(ValueError, match="jobs"):
        extract_sequence(_frames(), tmp_path, method="multiphase", progress=False, jobs=0)


@pytest.mark.slow
def test_frame_selection_normals_and_attributes_in_vtp(tmp_path):
    pv = pytest.importorskip("pyvista")
    summary = extract_sequence(_frames(), tmp_path, method="multiphase", selection="2:4:2", fmt="vtp", normals=True,
                               attributes=["velocity", "density"], progress=False)
    assert summary.computed == [2, 4]
    for k in (2, 4):
        for m in ("heavy", "light"):
            mesh = pv.read(tmp_path / f"{m}_{k:04d}.vtp")
            n = np.asarray(mesh.point_data["Normals"])
            np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-5)
            # outward: the normals agree with the triangles' orientation (out of the phase)
            tri = mesh.compute_normals(point_normals=True, cell_normals=False, auto_orient_normals=False,
                                       consistent_normals=False, split_vertices=False).point_data["Normals"]
            assert np.median(np.einsum("ij,ij->i", n, tri)) > 0.9
            # Shepard interpolation is a convex combination of the phase's particle values
            p = read_particles(DATA / "vtk" / f"ParticleData_{m}_{k}.vtk")
            rho = np.asarray(mesh.point_data["density"])
            assert rho.min() >= p.attributes["density"].min() - 1e-3
            assert rho.max() <= p.attributes["density"].max() + 1e-3
            vel = np.asarray(mesh.point_data["velocity"])
            assert vel.shape == (mesh.n_points, 3)
            assert np.all(np.abs(vel) <= np.abs(p.attributes["velocity"]).max(axis=0) + 1e-4)


@pytest.mark.slow
def test_usd_holds_each_phase_as_time_sampled_mesh(tmp_path):
    pytest.importorskip("pxr")
    from pxr import Usd, UsdGeom

    usd = tmp_path / "fluid.usda"
    extract_sequence(_frames(), tmp_path / "meshes", method="symmetric", selection="1:3", normals=True, usd=usd,
                     progress=False)
    stage = Usd.Stage.Open(str(usd))
    assert stage.GetStartTimeCode() == 1 and stage.GetEndTimeCode() == 3
    assert stage.GetTimeCodesPerSecond() == pytest.approx(1.0 / EXPECTED["frame_interval"])
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    meshes = [p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)]
    assert sorted(p.GetName() for p in meshes) == ["heavy", "light"]
    for prim in meshes:
        mesh = UsdGeom.Mesh(prim)
        assert mesh.GetPointsAttr().GetTimeSamples() == [1.0, 2.0, 3.0]
        assert mesh.GetNormalsAttr().GetTimeSamples() == [1.0, 2.0, 3.0]
        ref = read_mesh(tmp_path / "meshes" / f"{prim.GetName()}_0002.ply")
        np.testing.assert_array_equal(np.asarray(mesh.GetPointsAttr().Get(2.0)), ref.vertices)
        np.testing.assert_array_equal(np.asarray(mesh.GetFaceVertexIndicesAttr().Get(2.0)), ref.faces.ravel())


def test_bad_options_name_the_problem(tmp_path):
    with pytest.raises(ValueError, match="unknown attribute"):
        extract_sequence(_frames(), tmp_path, method="symmetric", attributes=["vorticity"], progress=False)
    with pytest.raises(ValueError, match="keeps none"):
        extract_sequence(_frames(), tmp_path, method="symmetric", selection="50:60", progress=False)
    with pytest.raises(ValueError, match="format"):
        extract_sequence(_frames(), tmp_path, method="symmetric", fmt="stl", progress=False)


@pytest.mark.slow
def test_h5part_sequence_numbers_frames_by_step_and_moves_with_the_particles(tmp_path):
    from mpfluids.io.h5part import FrameWriter
    from mpfluids.pipeline.sequence import H5PartFrames

    g = np.stack(np.meshgrid(*(np.arange(k) * 0.1 for k in (8, 6, 5)), indexing="ij"), axis=-1).reshape(-1, 3)
    phase = (g[:, 0] > 0.35).astype(np.int32)
    src = tmp_path / "run.h5"
    attrs = dict(particle_diameter=0.1, support_radius=0.2, rest_density=[1000.0, 500.0], phase_names=["water", "oil"])
    with FrameWriter(src, attrs=attrs) as w:
        for k in range(3):
            p = g + [0.5 * k, 0.0, 0.0]
            w.write(0.05 * k, dict(x=p[:, 0], y=p[:, 1], z=p[:, 2], phase=phase))
    w.finalize()
    frames = H5PartFrames(src)
    assert frames.numbers == [0, 1, 2] and frames.frame_interval == pytest.approx(0.05)
    summary = extract_sequence(frames, tmp_path / "m", method="anisotropic", progress=False)
    assert sorted(p.name for p in (tmp_path / "m").iterdir()) == sorted(
        f"{n}_{k:04d}.ply" for n in ("water", "oil") for k in range(3))
    # each frame's water mesh sits where that frame's water particles are (shifted 0.5 m per step)
    centres = [read_ply(tmp_path / "m" / f"water_{k:04d}.ply")[0].mean(axis=0) for k in range(3)]
    np.testing.assert_allclose(np.diff(np.array(centres)[:, 0]), 0.5, atol=1e-5)
    assert summary.computed == [0, 1, 2]


def test_open_frames_options():
    f = _frames(rest_density=["heavy=1000", "light=500"])
    assert isinstance(f, PatternFrames) and f.numbers == EXPECTED["frames"]
    assert f.read(1).rest_density.tolist() == [1000.0, 500.0]
    assert parse_rest_densities([]) is None
    with pytest.raises(ValueError, match="NAME=VALUE"):
        parse_rest_densities(["heavy:1000"])
    with pytest.raises(ValueError, match="NAME=PATTERN inputs"):
        open_frames(["run.h5"], up="y")


@pytest.mark.slow
def test_first_process_says_it_compiles_and_the_second_does_not(tmp_path):
    """With an empty numba cache the first process compiles (and says so once); the second loads the cache.

    The cache is one of the test's own: the session's is shared with the other pytest-xdist
    worker, which may fill it at any moment.
    """
    import os
    import subprocess

    code = ("import os, sys; sys.path[:0] = [sys.argv[1], os.path.dirname(sys.argv[1])]; import test_extract_sequence as t; "
            "s = t.extract_sequence(t._frames(), sys.argv[2], method='symmetric', selection=sys.argv[3], "
            "progress=False); print('computed', s.computed, 'compiled', s.compiled)")
    src = Path(__file__).resolve().parents[2] / "src"
    env = dict(os.environ, PYTHONPATH=str(src), NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    runs = [subprocess.run([sys.executable, "-c", code, str(Path(__file__).parent), str(tmp_path / "m"), sel],
                           env=env, capture_output=True, text=True) for sel in ("1", "2")]
    for r in runs:
        assert r.returncode == 0, r.stderr[-2000:]
    assert runs[0].stderr.count("compiling kernels, first run only") == 1
    assert "computed [1] compiled True" in runs[0].stdout
    assert "compiling kernels" not in runs[1].stderr
    assert "computed [2] compiled False" in runs[1].stdout


@pytest.mark.slow
def test_smoothing_and_decimation_report_small_volume_change(tmp_path):
    plain = extract_sequence(_frames(), tmp_path / "plain", method="symmetric", selection="1", fmt="obj",
                             progress=False)
    lines = []
    post = extract_sequence(_frames(), tmp_path / "post", method="symmetric", selection="1", fmt="obj",
                            smooth_iterations=5, decimate=0.5, progress=False, log=lines.append)
    for k, m in enumerate(("heavy", "light")):
        assert post.triangles[1][k] < 0.6 * plain.triangles[1][k]
        assert abs(post.volume_changes[1][k]) < 0.02
        mesh = read_mesh(tmp_path / "post" / f"{m}_0001.obj")
        assert mesh.faces.shape[0] == post.triangles[1][k] and is_watertight(Mesh(mesh.vertices, mesh.faces))
    assert any(line.startswith("frame 1: volume change heavy") for line in lines)


@pytest.mark.slow
def test_vtk_vtu_ply_bgeo_and_h5part_inputs_give_the_same_meshes(tmp_path):
    """One SPlisHSPlasH frame as its VTK files, its BGEO files, rewritten by VTK (PyVista) as VTU and as PLY
    points, and rewritten as H5Part: bitwise the same meshes."""
    pv = pytest.importorskip("pyvista")
    from mpfluids.io.h5part import FrameWriter
    from mpfluids.pipeline.sequence import H5PartFrames

    for m in ("heavy", "light"):  # VTK's own readers and writers, not ours
        cloud = pv.read(DATA / "vtk" / f"ParticleData_{m}_3.vtk")
        pts = pv.PolyData(np.asarray(cloud.points, dtype=np.float32))
        pts.cast_to_unstructured_grid().save(tmp_path / f"{m}_3.vtu", binary=True)
        pts.save(tmp_path / f"{m}_3.ply", binary=True)
    sources = {
        "vtk": _frames(),
        "bgeo": open_frames([f"{m}={DATA}/partio/ParticleData_{m}_{{}}.bgeo" for m in ("heavy", "light")],
                            particle_radius=0.05, up="y"),
        "vtu": open_frames([f"{m}={tmp_path}/{m}_{{}}.vtu" for m in ("heavy", "light")], particle_radius=0.05, up="y"),
        "ply": open_frames([f"{m}={tmp_path}/{m}_{{}}.ply" for m in ("heavy", "light")], particle_radius=0.05, up="y"),
    }
    fr = sources["vtk"].read(3)
    src = tmp_path / "run.h5"
    attrs = dict(particle_diameter=fr.particle_diameter, support_radius=fr.support_radius,
                 rest_density=fr.rest_density, phase_names=fr.phase_names)
    with FrameWriter(src, attrs=attrs) as w:
        p = fr.positions
        w.write(0.0, dict(x=p[:, 0], y=p[:, 1], z=p[:, 2], phase=fr.phase))
    w.finalize()
    meshes = {}
    for name, frames, sel in [(n, f, "3") for n, f in sources.items()] + [("h5", H5PartFrames(src), "0")]:
        s = extract_sequence(frames, tmp_path / name, method="multiphase", selection=sel, progress=False)
        meshes[name] = [read_ply(p) for p in s.files[s.computed[0]]]
    for k in range(2):
        v_vtk, f_vtk = meshes["vtk"][k]
        assert f_vtk.shape[0] > 100
        for name in ("bgeo", "vtu", "ply"):
            np.testing.assert_array_equal(meshes[name][k][0], v_vtk, err_msg=name)
            np.testing.assert_array_equal(meshes[name][k][1], f_vtk, err_msg=name)
        # H5Part is z-up (no rotation back): compare in the z-up frame
        np.testing.assert_array_equal(meshes["h5"][k][1], f_vtk)
        np.testing.assert_array_equal(meshes["h5"][k][0], np.stack([v_vtk[:, 0], -v_vtk[:, 2], v_vtk[:, 1]], axis=1))
