"""Adapter: H5Part frames -> health table (every frame)."""

from mpfluids.pipeline import set_threads
from mpfluids.pipeline.measure import write_health

sm = snakemake  # noqa: F821
set_threads(sm.threads)
with open(sm.log[0], "w") as log:
    df = write_health(sm.input[0], sm.output[0], scene=sm.wildcards.scene)
    print(df.groupby("frame").first()[["time", "particles_lost", "wrong_order_fraction"]].to_string(), file=log)
