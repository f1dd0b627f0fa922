"""The report's runtime facts from Snakemake benchmark files of known times."""

import os

import pytest

from mpfluids.pipeline.report import run_span, stage_runtimes

HEADER = "s\th:m:s\tmax_rss\n"


def _benches(folder, jobs):
    """Benchmark files of jobs (rule/file, seconds, end [POSIX s]), each modified at its job's end."""
    for name, seconds, end in jobs:
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(HEADER + f"{seconds}\t0:00:00\t100.0\n")
        os.utime(path, (end, end))


def test_run_span_is_first_start_to_last_end(tmp_path):
    # simulate 0 -> 600 s, two extracts in parallel 600 -> 640 and 600 -> 660, report inputs done at 700
    _benches(tmp_path, [("simulate/dam.tsv", 600.0, 1_000_600.0), ("extract/a.tsv", 40.0, 1_000_640.0),
                        ("extract/b.tsv", 60.0, 1_000_660.0), ("measure_frame/a.tsv", 40.0, 1_000_700.0)])
    span = run_span(tmp_path)
    assert span["wall_s"] == pytest.approx(700.0, abs=1e-3)
    assert span["start"] == pytest.approx(1_000_000.0, abs=1e-3)
    assert span["busy_s"] == pytest.approx(700.0, abs=1e-3)  # no idle time: the span
    rt = stage_runtimes(tmp_path).set_index("rule")
    assert rt.loc["extract", "jobs"] == 2 and rt.loc["extract", "total_s"] == pytest.approx(100.0)
    assert rt["total_s"].sum() == pytest.approx(740.0)  # more than the wall time: jobs overlapped


def test_run_span_without_files_is_nan(tmp_path):
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "bad.tsv").write_text("not a benchmark\n")
    assert run_span(tmp_path)["wall_s"] != run_span(tmp_path)["wall_s"]  # NaN


def test_busy_time_leaves_out_the_idle_time_between_a_run_and_a_partial_rerun(tmp_path):
    # the first run: simulate 0 -> 600 s, extract 600 -> 640; a day later one extract rerun for 50 s
    # while a measure job overlaps its last 20 s
    _benches(tmp_path, [("simulate/dam.tsv", 600.0, 1_000_600.0), ("extract/a.tsv", 40.0, 1_000_640.0),
                        ("extract/b.tsv", 50.0, 1_086_450.0), ("measure_frame/b.tsv", 30.0, 1_086_460.0)])
    span = run_span(tmp_path)
    assert span["wall_s"] == pytest.approx(86_460.0, abs=1e-3)
    assert span["busy_s"] == pytest.approx(640.0 + 60.0, abs=1e-3)


def test_render_line_states_the_engine_settings_and_the_median_panel_time():
    from mpfluids.report.build import render_line

    cycles = {"engine": "cycles", "window_size": [246, 360], "samples": 16, "threads": 2, "denoiser": "OPENIMAGEDENOISE",
              "panel_seconds": {"a_0": 3.0, "a_1": 1.0, "b_0": 10.0, "b_1": 2.0},
              "panel_cpu_seconds": {"a_0": 6.0, "a_1": 2.0, "b_0": 20.0, "b_1": 4.0}, "seconds": 30.5}
    line = render_line(cycles)
    # median of 1, 2, 3, 10 s is 2.5 s; of the CPU seconds 5
    for part in ("Cycles", "2 threads", "246 x 360 pixels", "16 samples", "OPENIMAGEDENOISE", "4 panels",
                 "2.5 s each", "longest 10 s", "5 CPU-s", "30.5 s for the figure"):
        assert part in line, (part, line)
    assert "not denoised" in render_line({**cycles, "denoiser": None})
    line = render_line({"engine": "pyvista", "window_size": [246, 360], "seconds": 13.7})
    assert "PyVista" in line and "246 x 360" in line and "13.7 s" in line


def test_only_the_planned_jobs_files_count(tmp_path):
    # a frame extracted by an earlier plan (extract/old.tsv, 500 s a day before) is not part of this run
    _benches(tmp_path, [("simulate/dam.tsv", 600.0, 1_086_600.0), ("extract/a.tsv", 40.0, 1_086_640.0),
                        ("extract/old.tsv", 500.0, 1_000_000.0)])
    planned = [tmp_path / "simulate/dam.tsv", tmp_path / "extract/a.tsv", tmp_path / "render_scene/not_yet.tsv"]
    rt = stage_runtimes(tmp_path, files=planned).set_index("rule")
    assert rt.loc["extract", "jobs"] == 1 and rt.loc["extract", "total_s"] == pytest.approx(40.0)
    span = run_span(tmp_path, files=planned)
    assert span["wall_s"] == pytest.approx(640.0, abs=1e-3) and span["busy_s"] == pytest.approx(640.0, abs=1e-3)
    assert stage_runtimes(tmp_path).set_index("rule").loc["extract", "jobs"] == 2  # default: every file
