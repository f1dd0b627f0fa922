"""Adapter: metrics tables -> matplotlib plots."""

from mpfluids.parallel import set_threads
from mpfluids.pipeline.render import render_plots

sm = snakemake  # noqa: F821
set_threads(sm.threads)
with open(sm.log[0], "w") as log:
    for out in render_plots(sm.input.surfaces, sm.input.health, sm.input.contrast, sm.input.sweep,
                            defects_png=sm.output.defects, health_png=sm.output.health,
                            contrast_png=sm.output.contrast, sweep_png=sm.output.sweep):
        print(out, file=log)
