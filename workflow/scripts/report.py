"""Adapter: metrics tables + figures -> report.md (figures copied beside it) and claims.csv."""

from pathlib import Path

from mpfluids.parallel import set_threads
from mpfluids.pipeline.plan import Plan
from mpfluids.pipeline.report import build_report

sm = snakemake  # noqa: F821
set_threads(sm.threads)

plan = Plan(dict(sm.params.config), root=Path(sm.scriptdir).resolve().parents[1])
figures = {k: v for k, v in sm.input.items() if k.startswith(("figure_", "sections_", "closeups_", "plot_"))}
renders = {k.removeprefix("panels_"): Path(v) / "render.json" for k, v in sm.input.items() if k.startswith("panels_")}
with open(sm.log[0], "w") as log:
    out = build_report(Path(sm.input.summary).parent, figures, Path(sm.output.report).parent,
                       config=dict(sm.params.config), scenes={s: plan.scene_object(s) for s in sm.params.scenes},
                       benchmark_dir=sm.params.benchmarks, benchmark_files=list(sm.params.benchmark_files),
                       renders=renders)
    print(out, file=log)
