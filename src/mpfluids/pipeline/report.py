"""The report stage, file to file: metrics tables, figures, benchmark files -> ``report.md`` and ``claims.csv``.

Every output is written atomically.
"""

from __future__ import annotations

import datetime as _dt
import math
import json
import shutil
from pathlib import Path

import pandas as pd

from ..io.atomic import atomic_file
from ..metrics.params import MeasureParams
from ..report.build import claims_table, report_markdown
from ..report.machine import machine_info, package_versions

__all__ = ["stage_runtimes", "run_span", "build_report"]


#: The rule that writes the report: its own benchmark file (written after it) is not part of
#: the run the report describes, so a rerun gives the same report.
REPORT_RULE = "report"


def _benchmark_files(benchmark_dir, files):
    """The ``.tsv`` files under ``benchmark_dir`` (all, or those of ``files`` that exist), sorted."""
    bdir = Path(benchmark_dir)
    if files is None:
        return sorted(bdir.rglob("*.tsv"))
    return sorted(p for p in map(Path, files) if p.is_file())


def stage_runtimes(benchmark_dir, *, files=None) -> pd.DataFrame:
    """Per rule: jobs, total and largest wall time from Snakemake's ``benchmark:`` files.

    Parameters
    ----------
    benchmark_dir : path-like
        ``{rule}/.../{job}.tsv`` files; a malformed file is skipped.
    files : iterable of path-like, optional, keyword-only
        Only these files under ``benchmark_dir`` (the jobs of the run described; a file left
        from a frame or scene no longer planned is not counted), those missing skipped;
        default every file there.

    Returns
    -------
    pandas.DataFrame
        rule, jobs, total_s, max_s [s], max_rss_mb [MB]; empty without files.
    """
    rows = []
    bdir = Path(benchmark_dir)
    for p in _benchmark_files(bdir, files):
        rule = p.relative_to(bdir).parts[0]
        if rule == REPORT_RULE:
            continue
        try:
            df = pd.read_csv(p, sep="\t")
        except Exception:  # noqa: BLE001 - a malformed benchmark file is skipped, not fatal
            continue
        if len(df):
            rows.append(dict(rule=rule, job=str(p.relative_to(bdir).with_suffix("")), seconds=float(df["s"].iloc[-1]),
                             max_rss_mb=float(df["max_rss"].iloc[-1]) if "max_rss" in df else float("nan")))
    df = pd.DataFrame(rows, columns=["rule", "job", "seconds", "max_rss_mb"])
    if df.empty:
        return pd.DataFrame(columns=["rule", "jobs", "total_s", "max_s", "max_rss_mb"])
    return df.groupby("rule").agg(jobs=("seconds", "size"), total_s=("seconds", "sum"), max_s=("seconds", "max"),
                                  max_rss_mb=("max_rss_mb", "max")).reset_index()


def run_span(benchmark_dir, *, files=None) -> dict:
    """Wall-clock span of the run whose ``benchmark:`` files are in ``benchmark_dir``.

    A benchmark file is written when its job ends, so a job ran from its file's
    modification time minus its seconds to that time; the run spans the earliest start
    to the latest end. Files kept from an earlier run (a partial rerun) widen that span by
    the hours between the runs, so ``busy_s`` is the time in which at least one job ran
    (the length of the union of the jobs' intervals): the whole run's wall time where all
    files come from one run, and without the idle time between runs where not.

    Parameters
    ----------
    benchmark_dir : path-like
    files : iterable of path-like, optional, keyword-only
        As in :func:`stage_runtimes`.

    Returns
    -------
    dict
        ``start``, ``end`` (POSIX seconds), ``wall_s`` (end - start) and ``busy_s`` [s]; NaN
        without files.
    """
    starts, ends = [], []
    for p in _benchmark_files(benchmark_dir, files):
        if p.relative_to(benchmark_dir).parts[0] == REPORT_RULE:
            continue
        try:
            seconds = float(pd.read_csv(p, sep="\t")["s"].iloc[-1])
        except Exception:  # noqa: BLE001 - a malformed benchmark file is skipped, not fatal
            continue
        end = p.stat().st_mtime
        starts.append(end - seconds)
        ends.append(end)
    if not ends:
        return dict(start=float("nan"), end=float("nan"), wall_s=float("nan"), busy_s=float("nan"))
    busy, reach = 0.0, -math.inf
    for start, end in sorted(zip(starts, ends)):
        if end > reach:
            busy += end - max(start, reach)
            reach = end
    return dict(start=min(starts), end=max(ends), wall_s=max(ends) - min(starts), busy_s=busy)


def build_report(tables_dir, figures: dict, out_dir, *, config: dict, scenes: dict, benchmark_dir,
                 benchmark_files=None, renders: dict | None = None) -> Path:
    """Write ``report.md``, ``claims.csv`` and ``figures/*.png`` into ``out_dir``.

    Parameters
    ----------
    tables_dir : path-like
        Folder with summary.csv, interface.csv and health.csv (:func:`mpfluids.pipeline.measure.combine`).
    figures : dict
        Name -> PNG path, copied to ``out_dir/figures/{name}.png``.
    out_dir : path-like
    config : dict
        The pipeline config (shown in the report; its ``measure`` section gives the
        measure parameters stated in the definitions).
    scenes : dict
        Scene name -> mpfluids.scene.Scene as run (scale applied).
    benchmark_dir : path-like
        Folder of the Snakemake benchmark TSV files (:func:`stage_runtimes`).
    benchmark_files : iterable of path-like, optional
        The benchmark files of the run's jobs there (default all the folder's).
    renders : dict, optional
        Scene name -> the ``render.json`` of its figure's panels
        (:func:`mpfluids.pipeline.render.render_scene_figure`: engine, settings, seconds).

    Returns
    -------
    pathlib.Path
        ``out_dir / "report.md"``.
    """
    tables_dir, out_dir = Path(tables_dir), Path(out_dir)
    summary = pd.read_csv(tables_dir / "summary.csv", keep_default_na=False, na_values=[""])
    summary["method"] = summary["method"].fillna("")
    figs = {}
    for name, src in figures.items():
        with atomic_file(out_dir / "figures" / f"{name}.png") as tmp:
            shutil.copyfile(src, tmp)
        figs[name] = f"figures/{name}.png"
    md, claims = report_markdown(
        summary, pd.read_csv(tables_dir / "interface.csv"), pd.read_csv(tables_dir / "health.csv"), figures=figs,
        config=config, scenes=scenes, runtimes=stage_runtimes(benchmark_dir, files=benchmark_files),
        run_span=run_span(benchmark_dir, files=benchmark_files),
        renders={s: json.loads(Path(path).read_text()) for s, path in (renders or {}).items()},
        measure=MeasureParams.from_mapping(config.get("measure"), where="config: measure"), machine=machine_info(),
        packages=package_versions(), generated=_dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"))
    report = out_dir / "report.md"
    with atomic_file(report) as tmp:
        Path(tmp).write_text(md)
    with atomic_file(out_dir / "claims.csv") as tmp:
        claims_table(claims).to_csv(tmp, index=False)
    return report
