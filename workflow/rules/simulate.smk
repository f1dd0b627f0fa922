rule simulate:
    input:
        scene=lambda w: PLAN.scene_file(w.scene),
    output:
        f"{OUT}/simulate/{{scene}}.h5",
    params:
        scale=lambda w: PLAN.scene(w.scene)["scale"],
        end=lambda w: PLAN.end_time(w.scene),
    threads: 2
    resources:
        mem_mb=4000,
        runtime=600,
    log:
        f"{OUT}/logs/simulate/{{scene}}.log",
    shell:
        "mpfluids simulate {input.scene} --out {output} --scale {params.scale} --end {params.end} "
        "--threads {threads} --quiet > {log} 2>&1"
