rule extract:
    input:
        f"{OUT}/simulate/{{scene}}.h5",
    output:
        directory(f"{OUT}/extract/{{scene}}/{{method}}/{{frame}}"),
    params:
        options=lambda w: PLAN.extract_options(w.method),
    threads: 1
    resources:
        mem_mb=4000,
        runtime=60,
    log:
        f"{OUT}/logs/extract/{{scene}}/{{method}}/{{frame}}.log",
    shell:
        "mpfluids extract {input} --method {wildcards.method} --frame {wildcards.frame} --out {output} "
        "{params.options} > {log} 2>&1"
