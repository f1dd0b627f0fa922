# Default profile: the three paper scenes at a quarter of the paper's particle counts or more
# (Tables 1 and 2, Figure 9), d = 0.15-0.16 m. Meant for `snakemake -j2` on 2 cores in about
# 30 minutes; measured 2026-12-16: 38.3 min, 27.5 of them simulation (dam break 4,765 steps
# in 783 s, cocktail 9,109 in 645 s, cylinder 6,377 in 225 s: 0.33-0.39 M particle-steps/s
# on 2 threads). About 600 M particle-steps in all.
# End times: where the phases lie in layers (wrong-order fraction below 0.1 for good, measured
# at scale 0.05 (cylinder 0.1): dam break from 4 s, cylinder from 4.5 s, cocktail from 8.7 s,
# its pour ends at 8.1 s; see the scene files).
# Frames to extract are given as times [s]; frame = round(t / frame_interval).
profile: default
results: results
scenes:
  dam_break_2phase:
    file: config/scenes/dam_break_2phase.yaml
    scale: 0.26          # 31,768 blue + 31,616 yellow particles, d = 0.157 m
    end: 6.0
    extract_times: [0.5, 1.5, 3.0, 6.0]   # collapsing, mixing, separating, layered
  cylinder_3phase:
    file: config/scenes/cylinder_3phase.yaml
    scale: 0.3           # 3,672 red + 4,131 blue + 4,131 yellow particles, d = 0.149 m
    end: 7.0
    extract_times: [0.0, 0.5, 1.5, 7.0]   # stacked in reverse, collapsing, mixing, layered
  cocktail:
    file: config/scenes/cocktail.yaml
    scale: 0.26          # 7,801 yellow + 28,548 red particles, d = 0.157 m
    end: 12.0
    extract_times: [2.0, 5.0, 12.0]       # yellow poured, red pouring through it, layered
methods: [symmetric, anisotropic, multiphase, partition]
measure: {free_surface_margin: 1.0}       # gap counted deeper than 1 h below the free surface
