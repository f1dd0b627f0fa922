# Smoke profile: the whole chain in well under 3 minutes (used by the tests). The
# three-phase column starts stacked, so its two liquid-liquid interfaces exist from t = 0.
profile: smoke
results: results/smoke
scenes:
  cylinder_3phase:
    file: config/scenes/cylinder_3phase.yaml
    scale: 0.02
    end: 0.2
    extract_times: [0.0, 0.2]
methods: [symmetric, anisotropic, multiphase, partition]
measure: {free_surface_margin: 1.0}
