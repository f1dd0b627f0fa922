# Stage 4: figures. Panels of every scene laid out as the paper's Figures 7 to 9 (methods x
# extract_times, one camera per scene, the scene's phase colours, glass containers), drawn by
# PyVista or ray-traced by Blender's Cycles (`render: {engine: cycles}`), cut-aways with gaps and
# overlaps painted, close-ups of one patch of free surface and one of interface per method, plots.
from mpfluids.pipeline.render import render_settings, require_bpy  # noqa: E402

# Checked when the workflow loads (an unknown engine or key, a value out of range, named; and
# for Cycles, that Blender's Python is there), not when the figures are due after the runs.
RENDER_ENGINE, RENDER_PARAMS = render_settings(config.get("render"), where=f"{', '.join(_sources)}: render")
if RENDER_ENGINE == "cycles":
    require_bpy()


rule render_scene:
    input:
        unpack(scene_extractions),
        frames=rules.simulate.output[0],
    output:
        figure=report(f"{OUT}/render/{{scene}}/figure.png", category="Renders",
                      caption="../report/render_scene.rst"),
        panels=directory(f"{OUT}/render/{{scene}}/panels"),
    params:
        layout=lambda w: PLAN.figure(w.scene),
        engine=RENDER_ENGINE,
        render=RENDER_PARAMS.as_dict(),
    # Cycles renders on every core it is given; PyVista's panels take one.
    threads: 2 if RENDER_ENGINE == "cycles" else 1
    resources:
        mem_mb=4000,
        runtime=60,
    log:
        f"{OUT}/logs/render/{{scene}}.log",
    benchmark:
        f"{OUT}/benchmarks/render_scene/{{scene}}.tsv"
    script:
        "../scripts/render_scene.py"


rule render_sections:
    input:
        unpack(scene_sections),
    output:
        report(f"{OUT}/render/{{scene}}/sections.png", category="Cut-aways", caption="../report/render_sections.rst"),
    params:
        methods=METHODS,
        frames=lambda w: PLAN.frames(w.scene),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    log:
        f"{OUT}/logs/render/{{scene}}_sections.log",
    benchmark:
        f"{OUT}/benchmarks/render_sections/{{scene}}.tsv"
    script:
        "../scripts/render_sections.py"


rule render_closeups:
    input:
        unpack(scene_last_extractions),
        frames=rules.simulate.output[0],
    output:
        report(f"{OUT}/render/{{scene}}/closeups.png", category="Close-ups", caption="../report/render_closeups.rst"),
    params:
        methods=METHODS,
        frame=lambda w: PLAN.frames(w.scene)[-1],
        engine=RENDER_ENGINE,
        render=RENDER_PARAMS.as_dict(),
    threads: 2 if RENDER_ENGINE == "cycles" else 1
    resources:
        mem_mb=4000,
        runtime=10,
    log:
        f"{OUT}/logs/render/{{scene}}_closeups.log",
    benchmark:
        f"{OUT}/benchmarks/render_closeups/{{scene}}.tsv"
    script:
        "../scripts/render_closeups.py"


rule render_plots:
    input:
        surfaces=rules.measure_tables.output.surfaces,
        health=rules.measure_tables.output.health,
        contrast=rules.measure_density_contrast.output[0],
        sweep=rules.measure_iso_sweep.output[0],
    output:
        defects=report(f"{OUT}/render/plots/defects.png", category="Plots", caption="../report/plot_defects.rst"),
        health=report(f"{OUT}/render/plots/health.png", category="Plots", caption="../report/plot_health.rst"),
        contrast=report(f"{OUT}/render/plots/density_contrast.png", category="Plots",
                        caption="../report/plot_contrast.rst"),
        sweep=report(f"{OUT}/render/plots/iso_sweep.png", category="Plots", caption="../report/plot_iso_sweep.rst"),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    log:
        f"{OUT}/logs/render/plots.log",
    benchmark:
        f"{OUT}/benchmarks/render_plots/all.tsv"
    script:
        "../scripts/render_plots.py"
