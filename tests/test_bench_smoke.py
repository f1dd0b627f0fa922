"""The extraction benchmark's --smoke mode runs end to end."""

import importlib.util
import json
from pathlib import Path

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_extract.py"


def test_bench_extract_smoke(tmp_path):
    spec = importlib.util.spec_from_file_location("bench_extract", BENCH)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    has_pss = importlib.util.find_spec("pysplashsurf") is not None
    out = tmp_path / "extract.json"
    argv = ["--smoke", "--out", str(out)] + ([] if has_pss else ["--no-splashsurf"])
    assert bench.main(argv) == 0
    data = json.loads(out.read_text())
    (row,) = data["results"]
    for m in ("symmetric", "anisotropic", "multiphase"):
        assert row[m]["seconds"] > 0 and all(t > 0 for t in row[m]["triangles"])
    if has_pss:
        assert row["pysplashsurf"]["seconds"] > 0
