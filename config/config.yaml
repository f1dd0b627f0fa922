# Default profile: the three paper scenes at a quarter of the paper's particle counts or more
# (Tables 1 and 2, Figure 9), d = 0.15-0.16 m; for `snakemake -j2` on 2 cores in at most 30
# minutes (results/report/ states each run's time).
# End times: at rest in layers (issue 24; the report's table "At rest in layers"): the dam break
# at 9 s (its walls no-slip and nu = 0.5 since then), the cylinder at 8.5 s, the cocktail, whose
# pour now ends on a ramp, at 14 s; each scene file says why.
# Frames to extract are given as times [s]; frame = round(t / frame_interval).
profile: default
results: results
scenes:
  dam_break_2phase:
    file: config/scenes/dam_break_2phase.yaml
    scale: 0.26          # 31,768 blue + 31,616 yellow particles, d = 0.157 m
    end: 9.0             # at rest in layers (issue 24; the scene file says why and what it costs)
    extract_times: [0.5, 1.5, 3.0, 9.0]   # collapsing, mixing, separating, at rest in layers
  cylinder_3phase:
    file: config/scenes/cylinder_3phase.yaml
    scale: 0.3           # 3,672 red + 4,131 blue + 4,131 yellow particles, d = 0.149 m
    end: 8.5             # at rest in layers (issue 24; the scene file says why and what it costs)
    extract_times: [0.0, 0.5, 1.5, 8.5]   # stacked in reverse, collapsing, mixing, at rest in layers
  cocktail:
    file: config/scenes/cocktail.yaml
    scale: 0.26          # 7,801 yellow + 28,548 red particles, d = 0.157 m
    end: 14.0            # calm (issue 24: the red pour now ends on a ramp at 9.0 s; the scene file says why)
    extract_times: [2.0, 5.0, 8.0, 14.0]  # yellow poured, red pouring, pour tapering, calm in layers
methods: [symmetric, anisotropic, multiphase, partition]
measure: {free_surface_margin: 1.0}       # gap counted deeper than 1 h below the free surface
# Every method on the same grid, cells of 0.075 m, about d/2 (partition's default; the others
# default to d/4), as in the paper profile: a fair comparison, and an 8x smaller grid for the
# measure jobs (about half their time at d/4).
extract:
  symmetric: {cell_size: 0.075}
  anisotropic: {cell_size: 0.075}
  multiphase: {cell_size: 0.075}
  partition: {cell_size: 0.075}
