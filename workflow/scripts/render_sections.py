"""Adapter: a scene's cut-away labels -> the sections figure."""

from mpfluids.parallel import set_threads
from mpfluids.pipeline.render import render_sections_figure

sm = snakemake  # noqa: F821
set_threads(sm.threads)
methods, frames = list(sm.params.methods), list(sm.params.frames)
with open(sm.log[0], "w") as log:
    sections = {(m, f): sm.input[f"{m}_{f}"] for m in methods for f in frames}
    print(render_sections_figure(sections, methods=methods, frames=frames, out_png=sm.output[0],
                                 title=f"{sm.wildcards.scene}: cut-away at the container's middle (x-z)"), file=log)
