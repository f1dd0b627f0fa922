# Stage 2: one frame -> one closed mesh per phase (phase_<k>.ply) and the grid fields
# (fields.npz), one job per (scene, method, frame); written to DIR.part and renamed.
rule extract:
    input:
        rules.simulate.output[0],
    output:
        directory(f"{OUT}/extract/{{scene}}/{{method}}/{{frame}}"),
    params:
        params=lambda w: PLAN.extract_params(w.method),
    threads: 1
    resources:
        mem_mb=4000,
        runtime=60,
    log:
        f"{OUT}/logs/extract/{{scene}}/{{method}}/{{frame}}.log",
    benchmark:
        f"{OUT}/benchmarks/extract/{{scene}}/{{method}}/{{frame}}.tsv"
    script:
        "../scripts/extract.py"
