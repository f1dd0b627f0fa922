# Stage 5: results/report/report.md (claims, tables, figures copied beside it, runtimes,
# machine, versions, config). `snakemake --report report.html` also collects the figures
# marked with report() in the render rules.
rule report:
    input:
        **PLAN.report_inputs(OUT),
        iso_sweep=f"{OUT}/measure/iso_sweep.csv",
        plot_iso_sweep=f"{OUT}/render/plots/iso_sweep.png",
    output:
        report=f"{OUT}/report/report.md",
        claims=f"{OUT}/report/claims.csv",
    params:
        benchmarks=f"{OUT}/benchmarks",
        config=config,
        scenes=lambda w: PLAN.scene_names(),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
        cpus_per_task=1,
    log:
        f"{OUT}/logs/report.log",
    script:
        "../scripts/report.py"
