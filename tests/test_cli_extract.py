"""``mpfluids extract`` on our own frame files and on a foreign particle file; the same bits as the workflow's rule."""

import runpy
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

ROOT = Path(__file__).resolve().parents[1]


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


def test_add_parser_registers_extract_with_every_parameter():
    args = build_parser().parse_args(["extract", "f.h5", "--method", "multiphase", "--out", "o", "--frame", "2",
                              "--iso", "0.5", "--lambda", "0.8", "--k-r", "3", "--k-s", "40", "--k-n", "0.4",
                              "--n-eps", "20", "--eps", "0.02", "--cell-size", "0.03", "--support-radius", "0.25",
                              "--particle-diameter", "0.11", "--phase-order", "1,0"])
    assert (args.frame, args.iso, args.lambda_, args.k_r, args.k_s, args.k_n, args.n_eps, args.eps,
            args.cell_size, args.support_radius, args.particle_diameter, args.phase_order) == \
        (2, 0.5, 0.8, 3.0, 40.0, 0.4, 20, 0.02, 0.03, 0.25, 0.11, (1, 0))
    assert callable(args.func)


@pytest.mark.parametrize("method", ["symmetric", "multiphase"])
def test_extract_foreign_file(tmp_path, case, capsys, method):
    src = tmp_path / "foreign.h5"
    write_foreign(src, case)
    out = tmp_path / "meshes"
    assert main(["extract", str(src), "--method", method, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    for k in range(2):
        v, f = read_ply(out / f"phase_{k}.ply")
        assert len(f) > 100 and is_watertight(Mesh(v, f))
        assert f"phase {k} (phase_{k}): {len(f)} triangles" in printed
    assert "time:" in printed


def test_extract_own_frame_file_picks_the_frame(tmp_path, case, capsys):
    src = tmp_path / "run.h5"
    attrs = dict(particle_diameter=case.d, support_radius=case.h, rest_density=case.rest_density,
                 phase_names=["water", "oil"])
    with FrameWriter(src, attrs=attrs) as w:
        for t, shift in ((0.0, 0.0), (0.1, 1.0)):
            p = case.positions + [shift, 0, 0]
            w.write(t, dict(x=p[:, 0], y=p[:, 1], z=p[:, 2], phase=case.phase.astype(np.int32)))
    out = tmp_path / "m"
    assert main(["extract", str(src), "--method", "anisotropic", "--frame", "0", "--out", str(out),
                 "--cell-size", str(case.d / 3)]) == 0
    v0, _ = read_ply(out / "phase_0.ply")
    assert v0[:, 0].max() < 1.5
    assert "(water)" in capsys.readouterr().out
    assert main(["extract", str(src), "--method", "anisotropic", "--out", str(out)]) == 0  # last frame
    v1, _ = read_ply(out / "phase_0.ply")
    assert v1[:, 0].min() > 0.9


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
    assert main(["extract", str(src), "--method", method, "--frame", "0", "--fields", "--out", str(cli_out)]) == 0
    run_rule_script(src, rule_out, method=method, frame=0)
    assert "(3 lost ones left out)" in Path(str(rule_out) + ".log").read_text()
    names = sorted(p.name for p in cli_out.iterdir())
    assert names == ["fields.npz", "phase_0.ply", "phase_1.ply"]
    assert names == sorted(p.name for p in rule_out.iterdir())
    for name in names:
        assert (cli_out / name).read_bytes() == (rule_out / name).read_bytes(), name
    v, f = read_ply(cli_out / "phase_1.ply")
    assert v.max() < 1.5  # the lost particles did not stretch the grid or get a surface
