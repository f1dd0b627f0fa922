"""MeasureParams: defaults, ranges and the errors a config section gets."""

import dataclasses

import pytest

from mpfluids.metrics.params import MeasureParams


def test_defaults_are_the_documented_ones_and_every_field_carries_its_metadata():
    p = MeasureParams()
    assert (p.free_surface_margin, p.subsamples, p.contact_level, p.min_interface_area) == (1.0, 4, 0.2, 1.0)
    specs = MeasureParams.specs()
    assert list(specs) == [f.name for f in dataclasses.fields(MeasureParams)]
    for name, spec in specs.items():
        assert spec.help and spec.unit and spec.flag == "--" + name.replace("_", "-"), name
        assert spec.default == getattr(p, name) and spec.minimum is not None, name
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.subsamples = 2


def test_a_misspelt_key_is_refused_naming_where_the_key_and_the_allowed_ones():
    with pytest.raises(ValueError) as e:
        MeasureParams.from_mapping({"free_surface_margn": 1.0}, where="config.yaml: measure")
    msg = str(e.value)
    assert "config.yaml: measure" in msg and "free_surface_margn" in msg
    assert all(f.name in msg for f in dataclasses.fields(MeasureParams))


@pytest.mark.parametrize("key, value, words", [("free_surface_margin", -0.5, ">= 0"),
                                               ("subsamples", 0, ">= 1 and <= 16"), ("subsamples", 17, ">= 1 and <= 16"),
                                               ("contact_level", 1.5, ">= 0 and <= 1"),
                                               ("subsamples", 2.5, "integer"),
                                               ("free_surface_margin", float("nan"), "finite")])
def test_out_of_range_values_name_the_key_and_the_range(key, value, words):
    with pytest.raises(ValueError) as e:
        MeasureParams.from_mapping({key: value}, where="config: measure")
    assert key in str(e.value) and words in str(e.value) and "config: measure" in str(e.value)


def test_a_section_overrides_only_its_keys():
    p = MeasureParams.from_mapping({"free_surface_margin": 2, "subsamples": 8.0}, where="x")
    assert p == MeasureParams(free_surface_margin=2.0, subsamples=8)
    assert isinstance(p.subsamples, int) and isinstance(p.free_surface_margin, float)
    assert MeasureParams.from_mapping(None, where="x") == MeasureParams()
