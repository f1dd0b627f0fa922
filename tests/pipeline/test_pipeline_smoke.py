"""The smoke profile's whole chain inside pytest: files, claims table, numbers equal the metrics tables."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import xarray as xr
import yaml

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow

N_CLAIMS = 7  # the paper's six and this project's partition


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("smoke")
    cfg = yaml.safe_load((ROOT / "config" / "smoke.yaml").read_text())
    cfg["results"] = str(tmp / "results")
    path = tmp / "smoke.yaml"
    path.write_text(yaml.safe_dump(cfg))
    r = subprocess.run([sys.executable, "-m", "snakemake", "-j2", "--configfile", str(path)], cwd=ROOT,
                       capture_output=True, text=True, timeout=1500)  # 17 min measured with 5 agents on 2 cores
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-4000:]
    return cfg, Path(cfg["results"]), path


def expected_files(cfg, out):
    from mpfluids.pipeline.plan import Plan

    plan = Plan(cfg, root=ROOT)
    tables = ("interface", "surfaces", "phases", "health", "summary")
    plots = ("defects", "health", "density_contrast", "iso_sweep")
    files = [out / "measure" / f"{t}.csv" for t in tables] + [out / "measure" / "metrics.nc"]
    files += [out / "render" / "plots" / f"{p}.png" for p in plots]
    figures = [f"plot_{p}" for p in plots]
    for s in plan.scene_names():
        files += [out / "render" / s / "figure.png", out / "render" / s / "sections.png",
                  out / "render" / s / "closeups.png"]
        figures += [f"figure_{s}", f"sections_{s}", f"closeups_{s}"]
        files.append(out / "simulate" / f"{s}.h5")
        files.append(out / "measure" / "health" / f"{s}.csv")
        for m in cfg["methods"]:
            for f in plan.frames(s):
                d = out / "extract" / s / m / str(f)
                n_ph = plan.scene_object(s).n_phases
                files += [d / f"phase_{k}.ply" for k in range(n_ph)] + [d / "fields.npz"]
                files += [out / "measure" / "frames" / s / m / f"{f}.json",
                          out / "measure" / "frames" / s / m / f"{f}.section.npz"]
                if m in plan.figure(s)["methods"]:
                    files.append(out / "render" / s / "panels" / f"{m}_{f}.png")
    files += [out / "report" / "report.md", out / "report" / "claims.csv"]
    files += [out / "measure" / "iso_sweep.csv", out / "render" / "plots" / "iso_sweep.png",
              out / "report" / "figures" / "plot_iso_sweep.png"]
    files += [out / "report" / "figures" / f"{k}.png" for k in figures]
    return files


def test_every_expected_file_exists(run):
    cfg, out, _ = run
    missing = [str(p) for p in expected_files(cfg, out) if not p.exists() or p.stat().st_size == 0]
    assert not missing
    assert not list(out.rglob("*.part*")), "a temporary file was left behind"
    for rule in ("simulate", "extract", "measure_frame", "measure_health", "measure_density_contrast",
                 "measure_iso_sweep", "measure_tables", "render_scene", "render_sections", "render_closeups", "render_plots",
                 "report"):
        assert list((out / "benchmarks" / rule).rglob("*.tsv")), rule


def claims_rows(report):
    text = report.read_text()
    section = text.split("## Claims of the paper", 1)[1].split("\n## ", 1)[0]
    rows = [ln for ln in section.splitlines() if re.match(r"^\| \d+ \|", ln)]
    return [[c.strip() for c in ln.strip().strip("|").split(" | ")] for ln in rows]


def test_report_has_one_row_per_claim_with_a_measured_value_and_verdict(run):
    _, out, _ = run
    rows = claims_rows(out / "report" / "report.md")
    assert [int(r[0]) for r in rows] == list(range(1, N_CLAIMS + 1))
    for r in rows:
        assert re.search(r"\d", r[2]), r          # a measured number
        assert r[3].strip("*") in ("confirmed", "partly", "not confirmed"), r


def test_report_numbers_equal_the_metrics_tables(run):
    from mpfluids.report.build import fmt

    _, out, _ = run
    summary = pd.read_csv(out / "measure" / "summary.csv", keep_default_na=False, na_values=[""])
    value = {(r.scene, r.method if isinstance(r.method, str) else "", r.quantity): r.value
             for r in summary.itertuples()}
    claims = pd.read_csv(out / "report" / "claims.csv", keep_default_na=False)
    rows = {int(r[0]): r for r in claims_rows(out / "report" / "report.md")}
    for c in claims.itertuples():
        keys = [tuple(k.split("|")) for k in c.keys.split(";") if k]
        assert keys, c
        for k in keys:
            assert fmt(value[k]) in rows[c.claim][2], (k, value[k], rows[c.claim][2])
    # the summary is itself consistent with the tidy tables
    surf = pd.read_csv(out / "measure" / "surfaces.csv")
    for (s, m), g in surf.groupby(["scene", "method"]):
        for q in ("gap_thickness_d", "overlap_thickness_d", "normal_noise_deg"):
            assert value[(s, m, q)] == pytest.approx(g[q].mean(), nan_ok=True)
    health = pd.read_csv(out / "measure" / "health.csv")
    for s, g in health.groupby("scene"):
        assert value[(s, "", "particles_lost_max")] == g.particles_lost.max()


def test_dataset_has_the_dimensions(run):
    _, out, _ = run
    ds = xr.open_dataset(out / "measure" / "metrics.nc", engine="h5netcdf")
    for dim in ("scene", "method", "frame", "pair"):
        assert dim in ds.dims
    assert ds["gap_thickness_d"].dims == ("scene", "method", "frame", "pair")
    surf = pd.read_csv(out / "measure" / "surfaces.csv")
    r = surf.iloc[0]
    # (a dict: ``method=`` as a keyword would be sel's fill method)
    got = ds["total_gap_volume"].sel({"scene": r.scene, "method": r.method, "frame": r.frame})
    assert float(got) == pytest.approx(r.gap_volume)


def test_snakemake_html_report(run, tmp_path):
    _, _, cfg_path = run
    html = tmp_path / "report.html"
    r = subprocess.run([sys.executable, "-m", "snakemake", "--configfile", str(cfg_path), "--report", str(html)],
                       cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert html.stat().st_size > 10000
