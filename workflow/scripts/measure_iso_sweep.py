"""Adapter: flat lattice + realistic frame -> the baselines' gap and overlap against iso."""

from mpfluids.parallel import set_threads
from mpfluids.pipeline.measure import write_iso_sweep

sm = snakemake  # noqa: F821
set_threads(sm.threads)
with open(sm.log[0], "w") as log:
    print(write_iso_sweep(sm.input.frame, sm.output[0], free_surface_margin=sm.params.margin).to_string(), file=log)
