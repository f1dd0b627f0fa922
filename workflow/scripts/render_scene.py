"""Adapter: a scene's meshes -> PyVista panels and the labelled figure (both written atomically)."""

import pyvista as pv

from mpfluids.io.atomic import atomic_dir, atomic_file
from mpfluids.render.figures import render_scene_figure

pv.OFF_SCREEN = True
sm = snakemake  # noqa: F821
lay = sm.params.layout
with open(sm.log[0], "w") as log:
    dirs = dict(zip([(m, f) for m in lay["all_methods"] for f in lay["frames"]], sm.input.meshes))
    with atomic_dir(sm.output.panels) as panels, atomic_file(sm.output.figure) as figure:
        render_scene_figure(sm.input.frames, dirs, methods=lay["methods"], frames=lay["frames"], rows=lay["rows"],
                            out_png=figure, panels_dir=panels, title=lay["title"])
    print(sm.output.figure, file=log)
