"""Adapter: a scene's cut-away labels -> the sections figure (written atomically)."""

from mpfluids.io.atomic import atomic_file
from mpfluids.render.figures import render_sections_figure

sm = snakemake  # noqa: F821
methods, frames = list(sm.params.methods), list(sm.params.frames)
with open(sm.log[0], "w") as log:
    sections = dict(zip([(m, f) for m in methods for f in frames], sm.input))
    with atomic_file(sm.output[0]) as out:
        render_sections_figure(sections, methods=methods, frames=frames, out_png=out,
                               title=f"{sm.wildcards.scene}: cut-away at the container's middle (x-z)")
    print(sm.output[0], file=log)
