# Paper profile: scale 1, the paper's particle counts (Tables 1 and 2: 2 x 126,000;
# 3 x 13,325; 30,005 + 109,802), d = 0.1 m, h = 0.2 m; for this 2-core machine,
# `snakemake -j2 --configfile config/paper.yaml`, in at most 2 hours (results/paper/report/
# states each run's time). About 3 G particle-steps of simulation in all.
# End times: at rest in layers (issue 24; the report's table "At rest in layers"): the dam break
# at 9 s (no-slip walls, nu = 0.5); the cylinder at 10 s (at 8.5 s, the default's end, its
# wrong-order fraction was still 0.056 at this scale, falling about 0.008 a second); the
# cocktail, its pour ending on a ramp, at 16 s (at 14 s, the default's end, its interface was
# still 1.52x a flat one: yellow drops caught in the red, 1,228 particles more than 0.5 m under
# the interface, 4% of the yellow, in hundreds of drops away from the glass, rising slowly
# through the viscous red; the red-yellow neighbour pairs fell 4.8% a second from 12 s to 14 s).
# Each scene file says why for the default profile.
profile: paper
results: results/paper
scenes:
  dam_break_2phase:
    file: config/scenes/dam_break_2phase.yaml
    scale: 1.0
    end: 9.0
    extract_times: [0.5, 1.5, 3.0, 9.0]   # collapsing, mixing, separating, at rest in layers
  cylinder_3phase:
    file: config/scenes/cylinder_3phase.yaml
    scale: 1.0
    end: 10.0
    extract_times: [0.0, 0.5, 1.5, 10.0]  # stacked in reverse, collapsing, mixing, at rest in layers
  cocktail:
    file: config/scenes/cocktail.yaml
    scale: 1.0
    end: 16.0
    extract_times: [2.0, 5.0, 8.0, 16.0]  # yellow poured, red pouring, pour tapering, calm in layers
methods: [symmetric, anisotropic, multiphase, partition]
measure: {free_surface_margin: 1.0}
# Every method on the same grid, cells of d/2 = 0.05 m (partition's default; the others default
# to d/4): a fair comparison, and an 8x smaller grid for the measures at 252k particles (about
# a fifth of their time at d/4).
extract:
  symmetric: {cell_size: 0.05}
  anisotropic: {cell_size: 0.05}
  multiphase: {cell_size: 0.05}
# Figures 7 to 9 ray-traced as the paper's were: Blender's Cycles on the CPU (the 'blender'
# extra, bpy in a venv of its own), the defaults of mpfluids.render.cycles.RenderParams (16
# samples, denoised). The default profile keeps PyVista's rasterised panels, within its 30 minutes.
render: {engine: cycles}
