"""Adapter: per-job measures -> tidy CSV tables, summary.csv and metrics.nc."""

from pathlib import Path

from mpfluids.parallel import set_threads
from mpfluids.pipeline.measure import combine

sm = snakemake  # noqa: F821
set_threads(sm.threads)
with open(sm.log[0], "w") as log:
    tables = combine(sm.input.frames, sm.input.health, sm.input.contrast, Path(sm.output.summary).parent,
                     sweep_csv=sm.input.sweep)
    print(tables["summary"].to_string(), file=log)
