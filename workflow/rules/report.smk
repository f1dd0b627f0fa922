# Stage 5: results/report/report.md (claims, tables, figures copied beside it, runtimes,
# machine, versions, config). `snakemake --report report.html` also collects the figures
# marked with report() in the render rules.
rule report:
    input:
        unpack(report_inputs),
    output:
        report=f"{OUT}/report/report.md",
        claims=f"{OUT}/report/claims.csv",
    params:
        benchmarks=f"{OUT}/benchmarks",
        benchmark_files=run_benchmarks,
        config=config,
        scenes=lambda w: PLAN.scene_names(),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    log:
        f"{OUT}/logs/report.log",
    benchmark:
        f"{OUT}/benchmarks/report/all.tsv"
    script:
        "../scripts/report.py"
