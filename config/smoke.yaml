# Smoke profile: the whole chain in well under 3 minutes (used by the tests).
results: results/smoke
scenes:
  dam_break_2phase:
    file: config/scenes/dam_break_2phase.yaml
    scale: 0.004
    end: 0.2
    extract_times: [0.1, 0.2]
methods: [symmetric, anisotropic, multiphase]
