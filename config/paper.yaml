# Paper profile: scale 1, the paper's particle counts (Tables 1 and 2: 2 x 126,000;
# 3 x 13,325; 30,005 + 109,802), d = 0.1 m, h = 0.2 m. Meant for this 2-core machine:
# `snakemake -j2 --configfile config/paper.yaml`, in at most 2 hours. The simulations are
# about 3.6 G particle-steps to the first ends (6, 7, 12 s; dam break 2.0 G, cocktail 1.3 G,
# cylinder 0.4 G; from runs at scale 0.05-0.25 times n and 1/d); at the 0.34-0.47 M
# particle-steps/s the solver reached in this profile's run (2026-12-16: cylinder 0.336,
# cocktail 0.395, dam break 0.470) that would be 2.2-2.5 hours of simulation alone.
# End times: half a second to a second after the phases lie in layers for good (wrong-order
# fraction below 0.1 from then on), measured at two resolutions: dam break from 4.0 s
# (scale 0.05) and 3.8 s (scale 0.26), cylinder from 4.5 s (0.1) and 4.3 s (0.3), cocktail
# from 8.7 s (0.05) and 9.2 s (0.26), its pour ends at 8.1 s. The settling time hardly moves
# with resolution (the viscosity is a kinematic one, not tied to h), so the paper profile
# ends at 4.5 s, 5 s and 10 s (6, 7 and 12 s before: about 1.25x the particle-steps).
profile: paper
results: results/paper
scenes:
  dam_break_2phase:
    file: config/scenes/dam_break_2phase.yaml
    scale: 1.0
    end: 4.5
    extract_times: [0.5, 1.5, 3.0, 4.5]   # collapsing, mixing, separating, layered
  cylinder_3phase:
    file: config/scenes/cylinder_3phase.yaml
    scale: 1.0
    end: 5.0
    extract_times: [0.0, 0.5, 1.5, 5.0]   # stacked in reverse, collapsing, mixing, layered
  cocktail:
    file: config/scenes/cocktail.yaml
    scale: 1.0
    end: 10.0
    extract_times: [2.0, 5.0, 8.0, 10.0]  # yellow poured, red pouring, pour ended, layered
methods: [symmetric, anisotropic, multiphase, partition]
measure: {free_surface_margin: 1.0}
# Every method on the same grid, cells of d/2 = 0.05 m (partition's default; the others default
# to d/4): a fair comparison, and an 8x smaller grid for the measures at 252k particles
# (measured on a 330k-particle stand-in frame: extract 9 s and measure about 30 s per method
# and frame at d/2 on one thread, against 35 s and 155 s at d/4).
extract:
  symmetric: {cell_size: 0.05}
  anisotropic: {cell_size: 0.05}
  multiphase: {cell_size: 0.05}
