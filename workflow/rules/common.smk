# Shared by every rule: the config (validated), the plan of scenes and the input functions.
# Each output path is written once, in its rule; the functions below only expand them.
from pathlib import Path

from snakemake.utils import validate


# The default profile only when none is given: `--configfile` would otherwise be deep-merged
# with it and a smaller profile would inherit the default's scenes.
# (`--config results=...` alone still loads the default: the command-line values are
# applied on top of the config file.)
if "scenes" not in config:

    configfile: "config/config.yaml"


validate(config, "../schemas/config.schema.yaml")

from mpfluids.pipeline.plan import Plan  # noqa: E402

_sources = [str(f) for f in workflow.configfiles] or ["config/config.yaml"]
PLAN = Plan(config, root=Path(workflow.current_basedir).parents[1], source=", ".join(_sources))
OUT = config["results"]
METHODS = list(config["methods"])


def mesh_key(method, frame):
    """Name of one extraction among a rule's inputs (the scripts look inputs up by name)."""
    return f"{method}_{frame}"


def scene_extractions(wildcards):
    """Every extraction of a scene, by method and frame."""
    return {mesh_key(m, f): rules.extract.output[0].format(scene=wildcards.scene, method=m, frame=f)
            for m in METHODS for f in PLAN.frames(wildcards.scene)}


def scene_last_extractions(wildcards):
    """The extractions of a scene's last extracted frame, by method."""
    last = PLAN.frames(wildcards.scene)[-1]
    return {m: rules.extract.output[0].format(scene=wildcards.scene, method=m, frame=last) for m in METHODS}


def scene_sections(wildcards):
    """The cut-away labels of every extraction of a scene, by method and frame."""
    return {mesh_key(m, f): rules.measure_frame.output.section.format(scene=wildcards.scene, method=m, frame=f)
            for m in METHODS for f in PLAN.frames(wildcards.scene)}


def frame_measures(wildcards):
    return [rules.measure_frame.output.json.format(scene=s, method=m, frame=f)
            for s in PLAN.scene_names() for m in METHODS for f in PLAN.frames(s)]


def health_tables(wildcards):
    return expand(rules.measure_health.output[0], scene=PLAN.scene_names())


def report_inputs(wildcards):
    """The tables, the dataset and every figure the report sets beside the claims."""
    files = dict(rules.measure_tables.output.items())
    files["density_contrast"] = rules.measure_density_contrast.output[0]
    files["iso_sweep"] = rules.measure_iso_sweep.output[0]
    for s in PLAN.scene_names():
        files[f"figure_{s}"] = rules.render_scene.output.figure.format(scene=s)
        files[f"panels_{s}"] = rules.render_scene.output.panels.format(scene=s)   # render.json: engine, times
        files[f"sections_{s}"] = rules.render_sections.output[0].format(scene=s)
        files[f"closeups_{s}"] = rules.render_closeups.output[0].format(scene=s)
    files.update({f"plot_{Path(path).stem}": path for path in rules.render_plots.output})
    return files


def run_benchmarks(wildcards):
    """The benchmark file of every job the plan runs but the report's own: the report's runtimes
    (a file left from a frame or scene no longer planned is not counted). Every rule with a
    benchmark counts, once per frame, per scene or once, as its pattern's wildcards say."""
    scenes = PLAN.scene_names()
    frames = [dict(scene=s, method=m, frame=f) for s in scenes for m in METHODS for f in PLAN.frames(s)]
    files = []
    for rule in workflow.rules:
        if not rule.benchmark or rule.name == "report":
            continue
        pattern = str(getattr(rules, rule.name).benchmark)
        if "{frame}" in pattern:
            files += [pattern.format(**job) for job in frames]
        elif "{scene}" in pattern:
            files += [pattern.format(scene=s) for s in scenes]
        else:
            files.append(pattern)
    return files
