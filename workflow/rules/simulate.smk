# Stage 1: scene file -> H5Part frames. Written to a temporary name and renamed when the
# run is complete, so no later stage reads a half-written file. A killed run (the job, or
# snakemake itself) leaves its completed frames and checkpoint under {output}.part.h5.parts/;
# the rerun continues from there (--resume starts from t = 0 when there is no checkpoint yet).
# The scene file is `ancient`: its content's digest is a parameter, so a changed value re-runs
# the simulation (snakemake's params trigger) and a comment or a newer mtime does not.
rule simulate:
    input:
        scene=ancient(lambda w: PLAN.scene_file(w.scene)),
    output:
        f"{OUT}/simulate/{{scene}}.h5",
    params:
        scale=lambda w: PLAN.scene(w.scene)["scale"],
        end=lambda w: PLAN.end_time(w.scene),
        scene_digest=lambda w: PLAN.scene_digest(w.scene),
    threads: 2
    resources:
        mem_mb=4000,
        runtime=120,
    log:
        f"{OUT}/logs/simulate/{{scene}}.log",
    benchmark:
        f"{OUT}/benchmarks/simulate/{{scene}}.tsv"
    shell:
        "mpfluids simulate {input.scene} --out {output}.part.h5 --scale {params.scale} --end {params.end} "
        "--threads {threads} --resume --quiet > {log} 2>&1 && mv {output}.part.h5 {output}"
