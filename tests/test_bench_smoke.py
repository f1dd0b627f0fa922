"""The benchmarks' smoke modes run end to end (the benchmarks themselves are not in CI)."""

import importlib.util
import json
import shutil
from pathlib import Path

import pytest


def _load(name):
    path = Path(__file__).resolve().parents[1] / "benchmarks" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_bench_sph_smoke():
    bench = _load("bench_sph")
    (row,) = bench.main(["--sizes", "2000", "--steps", "3", "--warmup", "1", "--no-peer", "--smoke"])
    nx, ny, nz = bench.block_dims(1000)
    for key in ("ours_tension_off", "ours_tension_on"):
        assert row[key]["particle_steps_per_s"] > 0
        assert row[key]["n_particles"] == 2 * nx * ny * nz
    # the time-to-solution run (ours, in this process: two steps of the dfsph solver)
    tts = bench.run_ours_tts(2000, 0.5, 0.01, 0.03)
    assert tts["steps"] >= 2 and tts["wall_s"] > 0 and tts["n_particles"] == 2 * nx * ny * nz
    assert 0 <= tts["max_density_error"] <= 0.05


def test_bench_surface_smoke(tmp_path):
    bench = _load("bench_surface")
    has_pss = importlib.util.find_spec("pysplashsurf") is not None
    out = tmp_path / "surface.json"
    argv = ["--smoke", "--out", str(out)] + ([] if has_pss else ["--no-splashsurf"])
    assert bench.main(argv) == 0
    data = json.loads(out.read_text())
    assert data["meta"]["numba_threads"] >= 1 and "packages" in data["meta"]["machine"]
    assert [r["name"].split("_")[0] for r in data["results"]] == ["block", "splash"]
    for res in data["results"]:
        runs = res["runs"]
        for name in ("symmetric", "symmetric_1", "anisotropic", "multiphase",
                     "symmetric_3", "anisotropic_3", "multiphase_3"):
            assert runs[name]["seconds"] > 0 and all(t > 0 for t in runs[name]["triangles"]), name
            assert runs[name]["peak_memory_mib"] is not None
        assert len(runs["multiphase_3"]["triangles"]) == 3 and len(runs["symmetric_1"]["triangles"]) == 1
        if has_pss:
            assert runs["pysplashsurf"]["seconds"] > 0 and len(runs["pysplashsurf"]["triangles"]) == 2
            assert runs["pysplashsurf_1"]["triangles"][0] > 0
            assert res["ratios"]["symmetric_over_pysplashsurf"] > 0


def test_bench_scaling_smoke():
    rows = _load("bench_scaling").main(["--smoke", "--no-extract"])
    assert [r["n_particles"] for r in rows] == sorted(r["n_particles"] for r in rows)
    assert all(r["ns_per_particle_step"] > 0 and r["peak_rss_mb"] > 0 for r in rows)


@pytest.mark.slow
def test_bench_surface_process_smoke(tmp_path):
    """Whole commands (`mpfluids extract`, `pysplashsurf reconstruct`) on a small block, timed and stored."""
    bench = _load("bench_surface")
    has_pss = shutil.which("pysplashsurf") is not None and importlib.util.find_spec("pysplashsurf") is not None
    out = tmp_path / "surface.json"
    out.write_text(json.dumps({"results": ["kept"]}))
    argv = ["--process", "--smoke", "--out", str(out)] + ([] if has_pss else ["--no-splashsurf"])
    assert bench.main(argv) == 0
    data = json.loads(out.read_text())
    assert data["results"] == ["kept"]  # the in-process results stay
    proc = data["process"]
    assert proc["n_particles"] > 1000 and len(proc["load_average_before"].split()) == 3
    names = ({"mpfluids_symmetric", "mpfluids_default", "mpfluids_symmetric_3", "mpfluids_partition_3"}
             | ({"pysplashsurf"} if has_pss else set()))
    assert set(proc["seconds"]) == names and all(t > 0 for t in proc["seconds"].values())
    assert proc["ratios"]["partition_3_over_symmetric_3"] > 0
