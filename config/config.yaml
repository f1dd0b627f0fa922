# Default profile: the three paper scenes scaled down so that `snakemake -j2` finishes in
# about 6 minutes on 2 cores (measured: see results/report/report.md, "Runtimes").
# Frames to extract are given as times [s]; frame = round(t / frame_interval).
profile: default
results: results
scenes:
  dam_break_2phase:
    file: config/scenes/dam_break_2phase.yaml
    scale: 0.05          # 5,940 + 6,270 particles, d = 0.27 m
    end: 4.0
    extract_times: [0.5, 1.5, 2.5, 4.0]   # falling, mixing, separating, settling
  cylinder_3phase:
    file: config/scenes/cylinder_3phase.yaml
    scale: 0.2           # 8,280 particles, d = 0.17 m
    end: 4.0
    extract_times: [0.0, 0.5, 1.5, 4.0]   # stacked in reverse, collapsing, mixing, settling
  cocktail:
    file: config/scenes/cocktail.yaml
    scale: 0.05          # up to 1,500 yellow + 5,490 red particles
    end: 8.0
    extract_times: [2.0, 5.0, 8.0]        # yellow poured, red pouring, red through the yellow
methods: [symmetric, anisotropic, multiphase, partition]
measure: {free_surface_margin: 1.0}       # gap counted deeper than 1 h below the free surface
