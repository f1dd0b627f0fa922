"""Adapter: a scene's last extracted frame -> close-ups of free surface and interface, every method (PyVista or Cycles, as the config's ``render.engine``)."""

import os

sm = snakemake  # noqa: F821
# Mesa's software rasteriser starts its own threads: as many as the rule was given.
os.environ["LP_NUM_THREADS"] = str(sm.threads)

from mpfluids.parallel import set_threads  # noqa: E402
from mpfluids.pipeline.render import render_closeup_figure  # noqa: E402

set_threads(sm.threads)
methods = list(sm.params.methods)
with open(sm.log[0], "w") as log:
    print(render_closeup_figure(sm.input.frames, {m: sm.input[m] for m in methods}, methods=methods,
                                frame=int(sm.params.frame), out_png=sm.output[0],
                                title=f"{sm.wildcards.scene}: close-ups", engine=sm.params.engine,
                                params=sm.params.render, threads=sm.threads, log=log), file=log)
