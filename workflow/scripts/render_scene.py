"""Adapter: a scene's meshes -> panels (PyVista or Cycles, as the config's ``render.engine``) and the labelled figure."""

import os

sm = snakemake  # noqa: F821
# Mesa's software rasteriser starts its own threads: as many as the rule was given.
os.environ["LP_NUM_THREADS"] = str(sm.threads)

from mpfluids.parallel import set_threads  # noqa: E402
from mpfluids.pipeline.render import render_scene_figure  # noqa: E402

set_threads(sm.threads)
lay = sm.params.layout
with open(sm.log[0], "w") as log:
    dirs = {(m, f): sm.input[f"{m}_{f}"] for m in lay["all_methods"] for f in lay["frames"]}
    print(render_scene_figure(sm.input.frames, dirs, methods=lay["methods"], frames=lay["frames"], rows=lay["rows"],
                              out_png=sm.output.figure, panels_dir=sm.output.panels, title=lay["title"],
                              engine=sm.params.engine, params=sm.params.render, threads=sm.threads,
                              log=log), file=log)
