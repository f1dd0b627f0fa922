# Stage 3: metrics. One job per extraction (interface defects, free surface, volumes,
# smoothness, cut-away labels), one per scene for the simulation's health over every
# frame (density error, lost particles, separation, spray), one for the density-contrast
# lattice (Figure 2); then the tidy tables, the summary the report quotes and the netCDF
# Dataset.
rule measure_frame:
    input:
        frames=rules.simulate.output[0],
        meshes=rules.extract.output[0],
    output:
        json=f"{OUT}/measure/frames/{{scene}}/{{method}}/{{frame}}.json",
        section=f"{OUT}/measure/frames/{{scene}}/{{method}}/{{frame}}.section.npz",
    params:
        params=PLAN.measure_params,
    threads: 1
    resources:
        mem_mb=6000,
        runtime=60,
    log:
        f"{OUT}/logs/measure/frames/{{scene}}/{{method}}/{{frame}}.log",
    benchmark:
        f"{OUT}/benchmarks/measure_frame/{{scene}}/{{method}}/{{frame}}.tsv"
    script:
        "../scripts/measure_frame.py"


rule measure_health:
    input:
        rules.simulate.output[0],
    output:
        f"{OUT}/measure/health/{{scene}}.csv",
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    log:
        f"{OUT}/logs/measure/health/{{scene}}.log",
    benchmark:
        f"{OUT}/benchmarks/measure_health/{{scene}}.tsv"
    script:
        "../scripts/measure_health.py"


rule measure_density_contrast:
    output:
        f"{OUT}/measure/density_contrast.csv",
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    log:
        f"{OUT}/logs/measure/density_contrast.log",
    benchmark:
        f"{OUT}/benchmarks/measure_density_contrast/all.tsv"
    script:
        "../scripts/measure_density_contrast.py"


# The baselines' gap and overlap against iso (fair baselines, issue 11): on a flat lattice
# interface and on a committed realistic frame of this project's two-phase dam break.
rule measure_iso_sweep:
    input:
        frame=str(PLAN.root / "resources" / "frames" / "dam_break_2phase.h5"),
    output:
        f"{OUT}/measure/iso_sweep.csv",
    params:
        margin=PLAN.measure_params.free_surface_margin,
    threads: 2
    resources:
        mem_mb=4000,
        runtime=30,
    log:
        f"{OUT}/logs/measure/iso_sweep.log",
    benchmark:
        f"{OUT}/benchmarks/measure_iso_sweep/all.tsv"
    script:
        "../scripts/measure_iso_sweep.py"


rule measure_tables:
    input:
        frames=frame_measures,
        health=health_tables,
        contrast=rules.measure_density_contrast.output[0],
        sweep=rules.measure_iso_sweep.output[0],
    output:
        **{name: f"{OUT}/measure/{name}.csv" for name in ("interface", "surfaces", "phases", "health", "summary")},
        dataset=f"{OUT}/measure/metrics.nc",
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    log:
        f"{OUT}/logs/measure/tables.log",
    benchmark:
        f"{OUT}/benchmarks/measure_tables/all.tsv"
    script:
        "../scripts/measure_tables.py"
