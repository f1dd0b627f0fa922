"""ExtractParams: the one parameter struct of extraction (defaults, ranges, refusing bad keys) and the registry."""

import dataclasses

import numpy as np
import pytest

import surface_cases as sc
from mpfluids.surface import METHODS, PARAM_SPECS, ExtractParams, extract_surfaces

WHERE = "config.yaml: extract: multiphase"


def test_unknown_key_is_refused_naming_where_the_key_and_the_allowed_ones():
    with pytest.raises(ValueError) as err:
        ExtractParams.from_mapping({"cel_size": 0.01}, where=WHERE)
    msg = str(err.value)
    assert WHERE in msg and "cel_size" in msg
    assert all(f.name in msg for f in dataclasses.fields(ExtractParams))


@pytest.mark.parametrize("key, value, allowed", [
    ("cell_size", 0.0, "> 0"), ("iso", 1.0, "< 1"), ("lambda_", 1.5, "<= 1"), ("k_r", 0.5, ">= 1"),
    ("k_s", -1.0, "> 0"), ("k_n", 0.0, "> 0"), ("n_eps", 2.5, "integer"), ("eps", 0.2, "<= 0.1"),
    ("eps", 0.0, "> 0"), ("phase_order", [0, 0], "permutation"), ("narrow_band", 1, "true or false"),
    ("memory_budget_gib", -1, "> 0"), ("k_r", "four", ">= 1"),
])
def test_out_of_range_or_wrong_type_names_key_value_and_range(key, value, allowed):
    with pytest.raises(ValueError) as err:
        ExtractParams.from_mapping({key: value}, where=WHERE)
    msg = str(err.value)
    assert WHERE in msg and key in msg and repr(value) in msg and allowed in msg


def test_the_struct_validates_itself_and_is_frozen():
    with pytest.raises(ValueError, match="k_n"):
        ExtractParams(k_n=0.0)
    p = ExtractParams(phase_order=[1, 0])
    assert p.phase_order == (1, 0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.iso = 0.5  # type: ignore[misc]
    assert p.replace(iso=0.3).iso == 0.3 and p.iso is None


def test_every_field_is_documented_with_unit_range_methods_and_flag():
    rows = ExtractParams.describe()
    assert [r[0] for r in rows] == [f.name for f in dataclasses.fields(ExtractParams)] == list(PARAM_SPECS)
    flags = [spec.flag for spec in PARAM_SPECS.values()]
    assert len(set(flags)) == len(flags) and all(f.startswith("--") for f in flags)
    for name, spec in PARAM_SPECS.items():
        assert spec.name == name and spec.help and spec.range_text(), name
        assert spec.methods is None or set(spec.methods) <= set(METHODS), name
        # An optional parameter's help says what None resolves to (its help prints no default).
        assert not spec.optional or "default" in spec.help, name


def test_every_method_has_its_code_and_the_partition_cell_fraction_is_partitions_own():
    from mpfluids.surface import EXTRACTORS
    from mpfluids.surface.methods import partition

    assert list(EXTRACTORS) == list(METHODS)
    # partition/__init__ still keeps CELL_FRACTION of its own (for partition_surfaces): the same value.
    assert METHODS["partition"].cell_fraction == partition.CELL_FRACTION == 0.5
    assert METHODS["symmetric"].cell_fraction == 0.25


def test_specs_keep_class_attribute_access_to_the_defaults():
    # Other modules read the defaults as class attributes (ExtractParams.smoothing_weight, ...).
    assert (ExtractParams.smoothing_weight, ExtractParams.centre_smoothing, ExtractParams.relabel_rounds) == (0.75, 0.5, 24)
    assert ExtractParams.cell_size is None and ExtractParams.narrow_band is True
    assert ExtractParams().as_dict() == {name: spec.default for name, spec in PARAM_SPECS.items()}


def test_registry_names_a_paper_and_a_description_per_method():
    assert set(METHODS) == {"symmetric", "anisotropic", "multiphase", "partition"}
    for name, m in METHODS.items():
        assert m.name == name and m.description and m.paper
    assert "2003" in METHODS["symmetric"].paper and "2013" in METHODS["anisotropic"].paper
    assert "2019" in METHODS["multiphase"].paper


def test_loose_keywords_and_the_struct_give_the_same_extraction():
    case = sc.flat_interface((8, 8, 6))
    args = dict(method="multiphase", particle_diameter=case.d, support_radius=case.h, compute_meshes=False)
    a = extract_surfaces(case.positions, case.phase, case.rest_density, cell_size=case.d / 3, eps=0.02, **args)
    b = extract_surfaces(case.positions, case.phase, case.rest_density,
                         params=ExtractParams(cell_size=case.d / 3, eps=0.02), **args)
    assert a.params == b.params and a.params["eps"] == 0.02 and a.grid.spacing == pytest.approx(case.d / 3)
    np.testing.assert_array_equal(a.inside, b.inside)
    with pytest.raises(ValueError, match="cel_size"):
        extract_surfaces(case.positions, case.phase, case.rest_density, cel_size=0.01, **args)
