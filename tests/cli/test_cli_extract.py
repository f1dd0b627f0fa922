"""``mpfluids extract`` on our own frame files, a foreign H5Part file and a real SPlisHSPlasH export (the
issue's command as written, a killed run resumed); the same bits as the workflow's rule."""

import json
import os
import runpy
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import h5py
import numpy as np
import pytest

import surface_cases as sc
from mpfluids.io.h5part import FrameWriter
from mpfluids.io.mesh import read_ply
from mpfluids.surface import is_watertight
from mpfluids.cli import build_parser, main
from mpfluids.surface import Mesh

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data" / "splishsplash"
EXPECTED = json.loads((DATA / "expected.json").read_text())


@pytest.fixture(scope="module")
def case():
    return sc.flat_interface((10, 10, 8))


def write_foreign(path, case):
    with h5py.File(path, "w") as f:
        f.attrs["particle_diameter"] = case.d
        f.attrs["support_radius"] = case.h
        f.attrs["rest_density"] = case.rest_density
        g = f.create_group("Step#0")
        for a, name in enumerate("xyz"):
            g.create_dataset(name, data=case.positions[:, a])
        g.create_dataset("phase", data=case.phase.astype(np.int32))


def write_two_frames(path, case, *, shift):
    """Our own H5Part file (phases water, oil): the case at t = 0 and moved by ``shift`` in x at t = 0.1."""
    attrs = dict(particle_diameter=case.d, support_radius=case.h, rest_density=case.rest_density,
                 phase_names=["water", "oil"])
    with FrameWriter(path, attrs=attrs) as w:
        for t, dx in ((0.0, 0.0), (0.1, shift)):
            p = case.positions + [dx, 0, 0]
            w.write(t, dict(x=p[:, 0], y=p[:, 1], z=p[:, 2], phase=case.phase.astype(np.int32)))
    return path


def test_add_parser_registers_extract_with_every_parameter():
    args = build_parser().parse_args(["extract", "f.h5", "--method", "multiphase", "--out", "o", "--frame", "2",
                              "--iso", "0.5", "--lambda", "0.8", "--k-r", "3", "--k-s", "40", "--k-n", "0.4",
                              "--n-eps", "20", "--eps", "0.02", "--cell-size", "0.03", "--support-radius", "0.25",
                              "--particle-diameter", "0.11", "--phase-order", "1,0"])
    assert (args.frame, args.iso, args.lambda_, args.k_r, args.k_s, args.k_n, args.n_eps, args.eps,
            args.cell_size, args.support_radius, args.particle_diameter, args.phase_order) == \
        (2, 0.5, 0.8, 3.0, 40.0, 0.4, 20, 0.02, 0.03, 0.25, 0.11, (1, 0))
    assert callable(args.func)
    args = build_parser().parse_args(["extract", "a=x_{}.vtk", "b=y_{}.vtk", "--out", "o", "--frames", "2:8:2",
                                      "--particle-radius", "0.05", "--smoothing-length", "2.5", "--rest-density",
                                      "a=1000", "--rest-density", "b=500", "--up", "y", "--format", "vtp",
                                      "--normals", "--attributes", "velocity,density", "--taubin", "5",
                                      "--decimate", "0.5", "--usd", "s.usda", "--fields"])
    assert (args.inputs, args.method, args.frames, args.particle_radius, args.smoothing_length, args.rest_density,
            args.up, args.format, args.normals, args.attributes, args.taubin, args.decimate, str(args.usd),
            args.fields) == (["a=x_{}.vtk", "b=y_{}.vtk"], "partition", "2:8:2", 0.05, 2.5, ["a=1000", "b=500"], "y",
                             "vtp", True, "velocity,density", 5, 0.5, "s.usda", True)


@pytest.mark.parametrize("method", ["symmetric", "multiphase"])
def test_extract_foreign_file(tmp_path, case, capsys, method):
    src = tmp_path / "foreign.h5"
    write_foreign(src, case)
    out = tmp_path / "meshes"
    assert main(["extract", str(src), "--method", method, "--out", str(out), "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == ["phase_0_0000.ply", "phase_1_0000.ply"]
    tri = []
    for k in range(2):
        v, f = read_ply(out / f"phase_{k}_0000.ply")
        assert len(f) > 100 and is_watertight(Mesh(v, f))
        tri.append(len(f))
    assert f"frame 0: phase_0 {tri[0]}, phase_1 {tri[1]} triangles" in printed


def test_extract_own_frame_file_picks_the_frame_and_skips_written_ones(tmp_path, case, capsys):
    src = write_two_frames(tmp_path / "run.h5", case, shift=1.0)
    out = tmp_path / "m"
    common = ["--method", "anisotropic", "--out", str(out), "--cell-size", str(case.d / 3), "--quiet"]
    assert main(["extract", str(src), "--frame", "0", *common]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["oil_0000.ply", "water_0000.ply"]
    v0, _ = read_ply(out / "water_0000.ply")
    assert v0[:, 0].max() < 1.5
    capsys.readouterr()
    assert main(["extract", str(src), *common]) == 0  # every frame; frame 0 is there already
    printed = capsys.readouterr().out
    assert "1 frames extracted, 1 already there" in printed and "frame 1: water" in printed
    v1, _ = read_ply(out / "water_0001.ply")
    assert v1[:, 0].min() > 0.9
    assert main(["extract", str(src), "--frame", "-1", "--format", "obj", *common]) == 0  # negative: from the end
    assert (out / "water_0001.obj").exists() and not (out / "water_0000.obj").exists()


def test_extract_reports_bad_input(tmp_path, case, capsys):
    src = tmp_path / "bad.h5"
    with h5py.File(src, "w") as f:
        f.create_group("Step#0")
    assert main(["extract", str(src), "--method", "symmetric", "--out", str(tmp_path)]) == 2
    assert "particle_diameter" in capsys.readouterr().err
    good = tmp_path / "good.h5"
    write_foreign(good, case)
    assert main(["extract", str(good), "--method", "multiphase", "--eps", "0.5", "--out", str(tmp_path)]) == 2
    assert "eps" in capsys.readouterr().err
    assert main(["extract", str(good), "--frame", "3", "--out", str(tmp_path)]) == 2
    assert "has frames 0 to 0" in capsys.readouterr().err
    assert main(["extract", str(good), "--up", "y", "--out", str(tmp_path)]) == 2
    assert "NAME=PATTERN" in capsys.readouterr().err
    missing = f"heavy={tmp_path}/nothing_{{}}.vtk"
    assert main(["extract", missing, "--particle-radius", "0.05", "--out", str(tmp_path)]) == 2
    assert "nothing_" in capsys.readouterr().err


BOX_SCENE = """
container: {shape: box, min: [0.0, 0.0, 0.0], max: [1.0, 1.0, 0.8]}
"""


def run_rule_script(frames, out, *, method, frame, params=None):
    """The workflow's extract rule as Snakemake runs it: its script with a `snakemake` object."""
    from mpfluids.surface import ExtractParams

    sm = SimpleNamespace(input=[str(frames)], output=[str(out)], log=[str(out) + ".log"], threads=1,
                         wildcards=SimpleNamespace(method=method, frame=str(frame)),
                         params=SimpleNamespace(params=params or ExtractParams()))
    runpy.run_path(str(ROOT / "workflow" / "scripts" / "extract.py"), init_globals={"snakemake": sm})


@pytest.mark.parametrize("method", ["symmetric", "multiphase"])
def test_cli_and_workflow_rule_write_the_same_bits_with_lost_particles(tmp_path, case, method):
    """A frame with particles outside its container: both drop them and write identical files."""
    pos = case.positions * (0.9 / case.positions.max())  # inside the unit box
    lost = np.array([[3.0, 0.5, 0.5], [0.5, 0.5, -2.0], [0.5, 5.0, 0.5]])
    pos = np.vstack([pos, lost])
    phase = np.concatenate([case.phase, [0, 1, 0]]).astype(np.int32)
    src = tmp_path / "run.h5"
    attrs = dict(particle_diameter=case.d * 0.9 / case.positions.max(), support_radius=case.h * 0.9 / case.positions.max(),
                 rest_density=case.rest_density, phase_names=["water", "oil"], scene=BOX_SCENE)
    with FrameWriter(src, attrs=attrs) as w:
        w.write(0.0, dict(x=pos[:, 0], y=pos[:, 1], z=pos[:, 2], phase=phase))
    cli_out, rule_out = tmp_path / "cli", tmp_path / "rule"
    assert main(["extract", str(src), "--method", method, "--frame", "0", "--fields", "--out", str(cli_out),
                 "--quiet"]) == 0
    run_rule_script(src, rule_out, method=method, frame=0)
    assert "(3 left out: outside the container" in Path(str(rule_out) + ".log").read_text()
    assert sorted(p.name for p in rule_out.iterdir()) == ["fields.npz", "phase_0.ply", "phase_1.ply"]
    assert sorted(p.name for p in cli_out.iterdir()) == ["fields_0000.npz", "oil_0000.ply", "water_0000.ply"]
    for cli_name, rule_name in (("water_0000.ply", "phase_0.ply"), ("oil_0000.ply", "phase_1.ply"),
                                ("fields_0000.npz", "fields.npz")):
        assert (cli_out / cli_name).read_bytes() == (rule_out / rule_name).read_bytes(), cli_name
    v, f = read_ply(cli_out / "oil_0000.ply")
    assert v.max() < 1.5  # the lost particles did not stretch the grid or get a surface


def _issue_command(out):
    """The command of issue 13, as written, on the committed SPlisHSPlasH export."""
    return ["extract", f"heavy={DATA}/vtk/ParticleData_heavy_{{}}.vtk", f"light={DATA}/vtk/ParticleData_light_{{}}.vtk",
            "--particle-radius", "0.05", "--up", "y", "--method", "multiphase", "--out", f"{out}/"]


@pytest.mark.slow
def test_issue_command_on_a_splishsplash_export_and_a_killed_run_resumed(tmp_path, capsys):
    """The command runs as written; killed (SIGKILL) after its first frame, the rerun keeps the written frames."""
    out = tmp_path / "meshes"
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    proc = subprocess.Popen([sys.executable, "-m", "mpfluids.cli", *_issue_command(out)], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    first = [out / "heavy_0001.ply", out / "light_0001.ply"]
    deadline = time.monotonic() + 900
    while not all(p.exists() for p in first) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = sorted(p.name for p in out.glob("[hl]*.ply"))
    assert len(done) < 10, "the run finished before it could be killed"
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("[hl]*.ply")}
    frames_done = {int(p.stem.split("_")[1]) for p in stamps}
    complete = {k for k in frames_done if all((out / f"{m}_{k:04d}.ply").exists() for m in ("heavy", "light"))}
    assert 1 in complete

    assert main(_issue_command(out) + ["--quiet"]) == 0
    printed = capsys.readouterr().out
    n_new = len(EXPECTED["frames"]) - len(complete)
    assert f"{n_new} frames extracted, {len(complete)} already there" in printed
    for k in complete:
        assert f"frame {k}:" not in printed
        for m in ("heavy", "light"):
            p = out / f"{m}_{k:04d}.ply"
            assert p.stat().st_mtime_ns == stamps[p], p
    assert sorted(p.name for p in out.glob("*.ply")) == sorted(
        f"{m}_{k:04d}.ply" for m in ("heavy", "light") for k in EXPECTED["frames"])
    for k in EXPECTED["frames"]:
        for m in ("heavy", "light"):
            v, f = read_ply(out / f"{m}_{k:04d}.ply")
            assert f.shape[0] > 100 and is_watertight(Mesh(v, f)), (m, k)


def test_measure_reads_frame_k_of_the_extract_output_as_the_rule_directory(tmp_path, case):
    """`mpfluids measure FRAMES.h5 OUT --frame 1` on the CLI's layout gives the document it gives on the rule's."""
    src = write_two_frames(tmp_path / "run.h5", case, shift=0.5)
    cli_out, rule_out = tmp_path / "cli", tmp_path / "rule"
    assert main(["extract", str(src), "--method", "symmetric", "--fields", "--out", str(cli_out), "--quiet"]) == 0
    run_rule_script(src, rule_out, method="symmetric", frame=1)
    docs = []
    for d, extra in ((cli_out, ["--frame", "1"]), (rule_out, [])):
        out = tmp_path / f"{d.name}.json"
        assert main(["measure", str(src), str(d), "--out", str(out), *extra]) == 0
        docs.append(json.loads(out.read_text()))
    assert docs[0]["key"]["frame"] == 1 and docs[0] == docs[1]


def _modules_after(code: str) -> set:
    """The top-level package names and ``mpfluids`` modules a fresh interpreter holds after ``code``."""
    probe = code + "\nimport sys\nprint('MODULES', ' '.join(sorted(sys.modules)))"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]))
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=env, check=True)
    return set(out.stdout.rsplit("MODULES", 1)[1].split())


def test_start_up_imports_only_what_the_command_uses():
    # Another command's options are not built: `simulate --help` needs neither the surface code nor numba.
    mods = _modules_after("from mpfluids.cli import main\ntry:\n    main(['simulate', '--help'])\n"
                          "except SystemExit:\n    pass")
    assert not {"mpfluids.surface", "numba", "scipy", "h5py"} & mods
    # extract on particle files: the parser and the sequence driver load no HDF5, PyVista, pandas or
    # xarray, nor the post-processing and attribute modules (imported when asked for).
    mods = _modules_after("from mpfluids.cli import build_parser\nbuild_parser('extract')\n"
                          "import mpfluids.pipeline.sequence")
    assert "mpfluids.surface.extract" in mods
    assert not {"h5py", "pyvista", "vtk", "pandas", "xarray", "matplotlib", "mpfluids.io.h5part",
                "mpfluids.surface.postprocess", "mpfluids.surface.attributes", "mpfluids.sph"} & mods


def test_version_is_the_installed_distribution(capsys):
    from importlib.metadata import version

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"mpfluids {version('mpfluids')}"


