"""Adapter: metrics tables -> matplotlib plots (written atomically)."""

import pandas as pd

from mpfluids.io.atomic import atomic_file
from mpfluids.render.figures import plot_defects, plot_density_contrast, plot_health

sm = snakemake  # noqa: F821
with open(sm.log[0], "w") as log:
    for plot, table, out in ((plot_defects, sm.input.surfaces, sm.output.defects),
                             (plot_health, sm.input.health, sm.output.health),
                             (plot_density_contrast, sm.input.contrast, sm.output.contrast)):
        with atomic_file(out) as tmp:
            plot(pd.read_csv(table), tmp)
        print(out, file=log)
