"""The pipeline's config: bad configs fail at load time naming the key; the cluster profile dry-runs."""

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
from mpfluids.pipeline.plan import Plan  # noqa: E402
from mpfluids.surface import METHODS, ExtractParams  # noqa: E402
from mpfluids.metrics.params import MeasureParams  # noqa: E402


def smoke():
    return yaml.safe_load((ROOT / "config" / "smoke.yaml").read_text())


def bad_configs():
    unknown_scene = smoke()
    unknown_scene["scenes"]["nope"] = {"file": "config/scenes/nope.yaml", "scale": 0.01, "extract_times": [0.1]}
    unknown_method = smoke()
    unknown_method["methods"] = ["symmetric", "marching_squares"]
    late = smoke()
    late["scenes"]["cylinder_3phase"]["extract_times"] = [0.1, 5.0]
    extract_typo = smoke()
    extract_typo["extract"] = {"multiphase": {"epss": 0.02}}
    extract_range = smoke()
    extract_range["extract"] = {"symmetric": {"iso": 1.5}}
    measure_typo = smoke()
    measure_typo["measure"] = {"free_surface_margn": 1.0}
    return {"unknown_scene": (unknown_scene, "scenes.nope"), "unknown_method": (unknown_method, "marching_squares"),
            "frame_beyond_end": (late, "scenes.cylinder_3phase.extract_times"),
            "extract_typo": (extract_typo, "extract.multiphase.*epss"),
            "extract_range": (extract_range, "extract.symmetric.*iso"),
            "measure_typo": (measure_typo, "measure.*free_surface_margn")}


@pytest.mark.parametrize("case", ["unknown_scene", "frame_beyond_end", "extract_typo", "extract_range",
                                  "measure_typo"])
def test_plan_rejects_bad_config_naming_the_key(case):
    cfg, key = bad_configs()[case]
    with pytest.raises(ValueError, match=key.replace(".", r"\.").replace(r"\.*", ".*")):
        Plan(cfg, root=ROOT)


def test_misspelt_extract_key_lists_the_allowed_ones():
    cfg, _ = bad_configs()["extract_typo"]
    with pytest.raises(ValueError) as info:
        Plan(cfg, root=ROOT, source="my.yaml")
    text = str(info.value)
    assert "my.yaml" in text and "epss" in text
    assert all(name in text for name in ("eps", "iso", "cell_size"))


def test_plan_passes_the_config_values_to_the_stages():
    cfg = smoke()
    cfg["extract"] = {"multiphase": {"eps": 0.02, "cell_size": 0.05}}
    cfg["measure"] = {"free_surface_margin": 2.0}
    plan = Plan(cfg, root=ROOT)
    assert plan.extract_params("multiphase") == ExtractParams(eps=0.02, cell_size=0.05)
    assert plan.extract_params("symmetric") == ExtractParams()
    assert plan.measure_params == MeasureParams(free_surface_margin=2.0)


def test_plan_rejects_unknown_method():
    cfg, key = bad_configs()["unknown_method"]
    with pytest.raises(ValueError, match="methods.*marching_squares"):
        Plan(cfg, root=ROOT)


def test_plan_frames_from_times():
    plan = Plan(smoke(), root=ROOT)
    assert plan.frames("cylinder_3phase") == [0, 2]


def snakemake_dry(args, tmp_path):
    return subprocess.run([sys.executable, "-m", "snakemake", "-n", "--cores", "1", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=180)


@pytest.mark.parametrize("case", ["unknown_method", "frame_beyond_end", "extract_typo", "measure_typo"])
def test_snakemake_fails_at_load_time_naming_the_key(case, tmp_path):
    """Through the Snakefile: the schema (unknown method) and the Plan (frame beyond the end)."""
    cfg, key = bad_configs()[case]
    cfg["results"] = str(tmp_path / "results")
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(cfg))
    r = snakemake_dry(["--configfile", str(path)], tmp_path)
    out = r.stdout + r.stderr
    assert r.returncode != 0, out
    assert key.split(".")[-1].lstrip("*") in out, out
    assert not (tmp_path / "results").exists()  # nothing ran


def test_slurm_profile_dry_run(tmp_path):
    pytest.importorskip("snakemake_executor_plugin_slurm")
    cfg = smoke()
    cfg["results"] = str(tmp_path / "results")
    path = tmp_path / "smoke.yaml"
    path.write_text(yaml.safe_dump(cfg))
    r = subprocess.run([sys.executable, "-m", "snakemake", "-n", "--profile", "workflow/profiles/slurm",
                        "--configfile", str(path)], cwd=ROOT, capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "simulate" in r.stdout and "report" in r.stdout


def test_profiles_validate():
    import jsonschema

    schema = yaml.safe_load((ROOT / "workflow" / "schemas" / "config.schema.yaml").read_text())
    for name in ("config.yaml", "smoke.yaml", "paper.yaml"):
        cfg = yaml.safe_load((ROOT / "config" / name).read_text())
        jsonschema.validate(cfg, schema)
        Plan(cfg, root=ROOT)


def test_schema_method_enum_matches_the_registry():
    from mpfluids.surface import METHODS

    schema = yaml.safe_load((ROOT / "workflow" / "schemas" / "config.schema.yaml").read_text())
    props = schema["properties"]
    figure = props["scenes"]["additionalProperties"]["properties"]["figure"]["properties"]
    # Every place the schema names the methods, in the registry's order.
    assert props["methods"]["items"]["enum"] == list(METHODS)
    assert figure["methods"]["items"]["enum"] == list(METHODS)
    assert list(props["extract"]["properties"]) == list(METHODS)
    # The parameters' keys and ranges are the specs' own (checked by Plan, not restated in the schema).
    assert props["extract"]["properties"]["partition"] == {"type": "object"} and props["measure"]["type"] == "object"
    assert "minimum" not in str(props["extract"]) + str(props["measure"])
