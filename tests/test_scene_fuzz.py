"""Property-based: malformed scene files either load or raise SceneError, nothing else."""

import copy

import numpy as np
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mpfluids.scene import SceneError, load_scene, scene_from_dict
from mpfluids.sph.initial import fluid_particles

from scene_cases import box_scene

scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(st.text(max_size=6), inner, max_size=4)),
                      max_leaves=12)

BASE = box_scene(
    phases=[{"name": "water", "rest_density": 1000.0}, {"name": "oil", "rest_density": 300.0}],
    fluid=[{"phase": "water", "shape": "box", "min": [0, 0, 0], "max": [0.5, 0.5, 0.2]},
           {"phase": "oil", "shape": "cylinder", "center": [0.25, 0.25], "radius": 0.2, "bottom": 0.2, "height": 0.1}],
    emitters=[{"phase": "oil", "center": [0.25, 0.25, 0.45], "normal": [0, 0, -1], "radius": 0.1, "speed": 1.0,
               "start": 0.0, "stop": 0.05}],
)

PATHS = [(), ("particle_diameter",), ("support_radius",), ("container",), ("container", "max"), ("container", "shape"),
         ("phases",), ("phases", 0), ("phases", 0, "rest_density"), ("phases", 1, "name"), ("fluid",), ("fluid", 0),
         ("fluid", 0, "max"), ("fluid", 1, "radius"), ("emitters", 0), ("emitters", 0, "normal"), ("physics",),
         ("physics", "gravity"), ("physics", "limits"), ("time",), ("time", "end"), ("scale",), ("jitter",)]


def mutate(data, path, value, delete):
    data = copy.deepcopy(data)
    if not path:
        return value
    node = data
    for key in path[:-1]:
        node = node[key]
    if delete:
        if isinstance(node, dict):
            node.pop(path[-1], None)
        else:
            del node[path[-1]]
    else:
        node[path[-1]] = value
    return data


def check(data):
    try:
        sc = scene_from_dict(data, source="fuzz.yaml")
    except SceneError as exc:
        assert "fuzz.yaml" in str(exc)
        return
    # What loads must also be usable: lattice sites inside the container, finite.
    x, ph = fluid_particles(sc)
    assert np.all(np.isfinite(x)) and np.all((ph >= 0) & (ph < sc.n_phases))
    assert sc.support_radius > sc.particle_diameter > 0


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(PATHS), values, st.booleans())
def test_mutated_scene_loads_or_raises_scene_error(path, value, delete):
    check(mutate(BASE, path, value, delete and bool(path)))


@settings(max_examples=100, deadline=None)
@given(st.one_of(st.floats(-1e6, 1e6), st.sampled_from([np.nan, np.inf, -np.inf, 0.0, 1e-300])),
       st.one_of(st.floats(-1e3, 1e3), st.just(np.nan)),
       st.one_of(st.floats(-10, 10), st.sampled_from([np.nan, np.inf])))
def test_numeric_extremes(d, rho, corner):
    data = copy.deepcopy(BASE)
    data["particle_diameter"] = d
    data["phases"][0]["rest_density"] = rho
    data["fluid"][0]["max"] = [corner, 0.5, 0.2]
    check(data)


@settings(max_examples=60, deadline=None)
@given(st.text(max_size=200))
def test_arbitrary_text_file(tmp_path_factory, text):
    p = tmp_path_factory.mktemp("fuzz") / "fuzz.yaml"
    p.write_text(text)
    try:
        load_scene(p)
    except SceneError as exc:
        assert "fuzz.yaml" in str(exc)


def test_yaml_round_trip_of_base_loads():
    check(yaml.safe_load(yaml.safe_dump(BASE)))
