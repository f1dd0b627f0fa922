# Paper profile: scale 1, the paper's particle counts (Tables 1 and 2: 2 x 126,000;
# 3 x 13,325; 30,005 + 109,802), d = 0.1 m, h = 0.2 m. Meant for a cluster
# (see README.md, "Cluster"): `snakemake --profile workflow/profiles/slurm --configfile config/paper.yaml`.
profile: paper
results: results/paper
scenes:
  dam_break_2phase:
    file: config/scenes/dam_break_2phase.yaml
    scale: 1.0
    end: 10.0
    extract_times: [0.5, 1.5, 3.0, 6.0, 10.0]   # falling, mixing, separating, settling, settled
  cylinder_3phase:
    file: config/scenes/cylinder_3phase.yaml
    scale: 1.0
    end: 10.0
    extract_times: [0.5, 1.5, 4.0, 10.0]
  cocktail:
    file: config/scenes/cocktail.yaml
    scale: 1.0
    end: 14.0
    extract_times: [2.0, 5.0, 9.0, 14.0]
methods: [symmetric, anisotropic, multiphase, partition]
measure: {free_surface_margin: 1.0}
resources:
  simulate: {runtime: 2880}   # minutes; hours to days at 252k particles on one node
  extract: {runtime: 240}
