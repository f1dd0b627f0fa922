"""Adapter: H5Part frames -> health table (every frame: density error, lost, separation, spray)."""

from mpfluids.parallel import set_threads
from mpfluids.pipeline.measure import write_health

sm = snakemake  # noqa: F821
set_threads(sm.threads)
with open(sm.log[0], "w") as log:
    df = write_health(sm.input[0], sm.output[0], scene=sm.wildcards.scene)
    cols = ["time", "particles_lost", "wrong_order_fraction", "spray_fraction"]
    print(df.groupby("frame").first()[cols].to_string(), file=log)
