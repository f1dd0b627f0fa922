# Paper profile: scale 1, the paper's particle counts (Tables 1 and 2: 2 x 126,000;
# 3 x 13,325; 30,005 + 109,802), d = 0.1 m, h = 0.2 m. Meant for this 2-core machine:
# `snakemake -j2 --configfile config/paper.yaml`, in at most 2 hours. The simulations are
# about 3.6 G particle-steps (dam break 2.0 G, cocktail 1.3 G, cylinder 0.4 G; from runs at
# scale 0.05-0.25 times n and 1/d): at the 0.33-0.39 M particle-steps/s the solver reached
# on the default profile's scenes (2026-12-16) that is 2.6-3 hours, so the 2-hour target
# needs a faster solver first.
# End times: where the phases lie in layers (wrong-order fraction below 0.1 for good, measured
# at scale 0.05 (cylinder 0.1): dam break from 4 s, cylinder from 4.5 s, cocktail from 8.7 s,
# its pour ends at 8.1 s; see the scene files).
profile: paper
results: results/paper
scenes:
  dam_break_2phase:
    file: config/scenes/dam_break_2phase.yaml
    scale: 1.0
    end: 6.0
    extract_times: [0.5, 1.5, 3.0, 6.0]   # collapsing, mixing, separating, layered
  cylinder_3phase:
    file: config/scenes/cylinder_3phase.yaml
    scale: 1.0
    end: 7.0
    extract_times: [0.0, 0.5, 1.5, 7.0]   # stacked in reverse, collapsing, mixing, layered
  cocktail:
    file: config/scenes/cocktail.yaml
    scale: 1.0
    end: 12.0
    extract_times: [2.0, 5.0, 8.0, 12.0]  # yellow poured, red pouring, pour ended, layered
methods: [symmetric, anisotropic, multiphase, partition]
measure: {free_surface_margin: 1.0}
resources:                   # cluster requests [min] (workflow/profiles/slurm); not used by -j2
  simulate: {runtime: 120}
  extract: {runtime: 30}
# Every method on the same grid, cells of d/2 = 0.05 m (partition's default; the others default
# to d/4): a fair comparison, and an 8x smaller grid for the measures at 252k particles
# (measured on a 330k-particle stand-in frame: extract 9 s and measure about 30 s per method
# and frame at d/2 on one thread, against 35 s and 155 s at d/4).
extract:
  symmetric: {cell_size: 0.05}
  anisotropic: {cell_size: 0.05}
  multiphase: {cell_size: 0.05}
