# Default profile: the three paper scenes scaled down to run on 2 cores.
results: results
scenes:
  dam_break_2phase:
    file: config/scenes/dam_break_2phase.yaml
    scale: 0.05
    end: 4.0
    extract_times: [0.5, 1.5, 2.5, 4.0]   # falling, mixing, separating, settling
  cylinder_3phase:
    file: config/scenes/cylinder_3phase.yaml
    scale: 0.3
    end: 4.0
    extract_times: [0.5, 1.5, 4.0]
  cocktail:
    file: config/scenes/cocktail.yaml
    scale: 0.05
    end: 8.0
    extract_times: [2.0, 5.0, 8.0]
methods: [symmetric, anisotropic, multiphase]
