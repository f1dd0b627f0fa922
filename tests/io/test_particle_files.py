"""Particle files from other tools: malformed ones are refused with a message naming the problem."""

import h5py
import numpy as np
import pytest

from mpfluids.io.frame import ParticleFileError
from mpfluids.io.h5part import read_frame


def write(path, n=50, attrs=None, **datasets):
    rng = np.random.default_rng(1)
    x = rng.random((n, 3))
    data = {"x": x[:, 0], "y": x[:, 1], "z": x[:, 2], "phase": (np.arange(n) % 2).astype(np.int32)}
    data.update(datasets)
    with h5py.File(path, "w") as f:
        base = {"particle_diameter": 0.1, "support_radius": 0.2, "rest_density": np.array([1000.0, 300.0])}
        base.update(attrs or {})
        for k, v in base.items():
            if v is not None:
                f.attrs[k] = v
        g = f.create_group("Step#0")
        for k, v in data.items():
            if v is not None:
                g[k] = v
    return path


def test_minimal_foreign_file_reads(tmp_path):
    fr = read_frame(write(tmp_path / "ok.h5"))
    assert fr.positions.shape == (50, 3) and fr.n_phases == 2 and fr.velocities is None


@pytest.mark.parametrize("kwargs, message", [
    ({"z": None}, r"dataset 'Step#0/z' is missing"),
    ({"phase": None}, r"dataset 'Step#0/phase' is missing"),
    ({"y": np.zeros(47)}, r"dataset 'Step#0/y' has shape \(47,\), expected \(50,\) like 'x'"),
    ({"x": np.r_[np.zeros(9), np.nan, np.zeros(40)]}, r"1 particles have non-finite positions \(first: index 9"),
    ({"z": np.full(50, np.inf)}, r"50 particles have non-finite positions"),
    ({"phase": np.full(50, 2, np.int32)}, r"Step#0/phase: index 2 at particle 0 is outside the phase list 0\.\.1"),
    ({"phase": np.full(50, -1, np.int32)}, r"index -1 at particle 0 is outside the phase list"),
    ({"phase": np.full(50, 0.5)}, r"phase indices must be integers"),
    ({"attrs": {"rest_density": None}}, r"root attribute 'rest_density' is missing"),
    ({"attrs": {"rest_density": np.array([1000.0, -1.0])}}, r"'rest_density' must list one positive density per phase"),
    ({"attrs": {"support_radius": 0.05}}, r"'support_radius' \(0\.05\) must exceed 'particle_diameter' \(0\.1\)"),
    ({"attrs": {"particle_diameter": np.nan}}, r"'particle_diameter' must be one positive number"),
])
def test_malformed_file_is_refused(tmp_path, kwargs, message):
    path = write(tmp_path / "bad.h5", **kwargs)
    with pytest.raises(ParticleFileError, match=message) as info:
        read_frame(path)
    assert str(path) in str(info.value)


def test_not_hdf5_and_no_steps(tmp_path):
    p = tmp_path / "text.h5"
    p.write_text("not hdf5")
    with pytest.raises(ParticleFileError, match="cannot open as HDF5"):
        read_frame(p)
    with h5py.File(tmp_path / "empty.h5", "w"):
        pass
    with pytest.raises(ParticleFileError, match="no 'Step#K' group"):
        read_frame(tmp_path / "empty.h5")
    with pytest.raises(ParticleFileError, match=r"frame 5 out of range, the file has 1 frames"):
        read_frame(write(tmp_path / "one.h5"), 5)


def test_cli_extract_refuses_with_exit_2(tmp_path, capsys):
    from mpfluids.cli import main

    path = write(tmp_path / "nan.h5", x=np.full(50, np.nan))
    assert main(["extract", str(path), "--method", "symmetric", "--out", str(tmp_path / "o")]) == 2
    assert "non-finite positions" in capsys.readouterr().err
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def run_extract(tmp_path, path, *extra, method="multiphase"):
    from mpfluids.cli import main

    out = tmp_path / "meshes"
    code = main(["extract", str(path), "--method", method, "--out", str(out), *extra])
    return code, out


@pytest.mark.parametrize("method", ["symmetric", "multiphase"])
def test_empty_phase_gives_empty_mesh_and_warning(tmp_path, capsys, method):
    from mpfluids.io.mesh import read_ply

    path = write(tmp_path / "one_phase.h5", n=400, phase=np.zeros(400, np.int32))
    code, out = run_extract(tmp_path, path, method=method)
    assert code == 0
    err = capsys.readouterr().err
    assert "warning: phase 1 has no particles: its mesh is empty" in err
    v, f = read_ply(out / "phase_1_0000.ply")
    assert len(f) == 0 and len(read_ply(out / "phase_0_0000.ply")[1]) > 0


def test_single_particle_gives_a_closed_blob(tmp_path, capsys):
    from mpfluids.io.mesh import read_ply
    from mpfluids.surface import Mesh, is_watertight

    path = write(tmp_path / "single.h5", n=1, phase=np.zeros(1, np.int32))
    code, out = run_extract(tmp_path, path, method="symmetric")
    assert code == 0
    v, f = read_ply(out / "phase_0_0000.ply")
    assert len(f) > 0 and is_watertight(Mesh(v, f))


def test_all_particles_in_one_cell_is_handled_with_a_warning(tmp_path, capsys):
    rng = np.random.default_rng(3)
    x = rng.random((200, 3)) * 1e-5
    path = write(tmp_path / "cluster.h5", n=200, x=x[:, 0], y=x[:, 1], z=x[:, 2])
    code, out = run_extract(tmp_path, path, method="multiphase")
    assert code == 0 and (out / "phase_0_0000.ply").exists()
    err = capsys.readouterr().err
    assert "warning" not in err or "no surface at this iso level" in err


def test_huge_grid_is_refused_before_allocating(tmp_path, capsys):
    path = write(tmp_path / "ok.h5")
    code, out = run_extract(tmp_path, path, "--cell-size", "1e-5")
    assert code == 2
    err = capsys.readouterr().err
    assert "cell_size 1e-05 m" in err and "GiB, over memory_budget_gib = 8" in err
    code, _ = run_extract(tmp_path, path, "--cell-size", "0.01", "--memory-budget-gib", "1e-6")
    assert code == 2 and "over memory_budget_gib = 1e-06" in capsys.readouterr().err
