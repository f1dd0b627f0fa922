"""Adapter: two-layer lattice -> standard vs modified density profile (Figure 2)."""

from mpfluids.parallel import set_threads
from mpfluids.pipeline.measure import write_density_contrast

sm = snakemake  # noqa: F821
set_threads(sm.threads)
with open(sm.log[0], "w") as log:
    print(write_density_contrast(sm.output[0]).to_string(), file=log)
