"""Scene files: the paper scenes load with the paper's counts; bad files fail naming the key."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from mpfluids.scene import SceneError, load_scene
from mpfluids.sph.initial import fluid_particles

from scene_cases import box_scene

SCENES = Path(__file__).resolve().parents[1] / "config" / "scenes"


@pytest.mark.parametrize("name, fluid_counts, emitted", [
    ("dam_break_2phase", [126_000, 126_000], []),      # Table 1
    ("cylinder_3phase", [13_325, 13_325, 13_325], []),  # Table 2
    ("cocktail", [0, 0], [30_005, 109_802]),            # section 7, Figure 9
])
def test_paper_scenes_have_the_paper_particle_counts(name, fluid_counts, emitted):
    sc = load_scene(SCENES / f"{name}.yaml")
    x, ph = fluid_particles(sc)
    assert np.bincount(ph, minlength=sc.n_phases).tolist() == fluid_counts
    assert [e.max_particles for e in sc.emitters] == emitted
    assert sc.particle_diameter == pytest.approx(0.1) and sc.support_radius == pytest.approx(0.2)
    assert np.all(sc.container.contains(x))


def test_paper_scenes_must_reorder():
    # The heavier fluid starts above (or level with, and beside) the lighter one.
    for name in ("dam_break_2phase", "cylinder_3phase"):
        sc = load_scene(SCENES / f"{name}.yaml")
        x, ph = fluid_particles(sc)
        mean_z = np.array([x[ph == k, 2].mean() for k in range(sc.n_phases)])
        heavy_first = np.argsort(-sc.rest_densities)
        assert mean_z[heavy_first[0]] > mean_z[heavy_first[-1]]


def test_scale_reduces_particles_keeps_geometry():
    sc = load_scene(SCENES / "dam_break_2phase.yaml", overrides={"scale": 1 / 27})
    assert sc.particle_diameter == pytest.approx(0.3)
    assert sc.support_radius == pytest.approx(0.6)
    x, ph = fluid_particles(sc)
    assert len(x) == pytest.approx(252_000 / 27, rel=0.15)
    assert np.allclose(sc.container.bounds()[1], [12, 6, 10])



@pytest.mark.parametrize("scale", [0.2, 0.37, 1.0])
def test_stacked_blocks_continue_one_lattice(scale):
    # The cylinder's three blocks are stacked 1.3 m apart; at a scale where 1.3 m is not a
    # multiple of d each block must still continue the lattice below it: no void at the
    # shared faces, the layers d apart all the way up, and the bottom one d/2 above the floor.
    sc = load_scene(SCENES / "cylinder_3phase.yaml", overrides={"scale": scale})
    d = sc.particle_diameter
    x, ph = fluid_particles(sc)
    levels = np.unique(np.round(x[:, 2] / (1e-6 * d)).astype(np.int64)) * 1e-6 * d
    np.testing.assert_allclose(np.diff(levels), d, rtol=1e-5)
    assert levels[0] == pytest.approx(0.5 * d)
    assert levels[-1] < 3.9 and levels[-1] + d >= 3.9  # the column's height, to within one layer
    # Each layer is one phase, and the phases change where the blocks meet.
    for z in levels:
        assert len(np.unique(ph[np.abs(x[:, 2] - z) < 0.25 * d])) == 1
    assert np.all(sc.container.contains(x, tol=-0.5 * d * (1 - 1e-6)))

def write(tmp_path, data):
    p = tmp_path / "scene.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


BAD = [
    ({"colour": 1}, r"<root>: Additional properties are not allowed \('colour' was unexpected\)"),
    ({"phases": [{"name": "water", "rest_density": -5.0}]}, r"phases\[0\]\.rest_density: -5\.0 is less than or equal to the minimum of 0"),
    ({"support_radius": 0.04}, r"support_radius: 0\.04 must be greater than particle_diameter 0\.05"),
    ({"support_radius": 0.05}, r"support_radius: 0\.05 must be greater than particle_diameter"),
    ({"fluid": [{"phase": "water", "shape": "box", "min": [0, 0, 0], "max": [0.9, 0.5, 0.5]}]}, r"fluid\[0\]: reaches outside the container"),
    ({"fluid": [{"phase": "oil", "shape": "box", "min": [0, 0, 0], "max": [0.2, 0.2, 0.2]}]}, r"fluid\[0\]\.phase: unknown phase 'oil'; the phases are 'water'"),
    ({"container": {"shape": "sphere", "radius": 1}}, r"container\.shape: 'sphere' is not allowed"),
    ({"container": {"shape": "cylinder", "center": [0, 0], "radius": 1, "bottom": 0}}, r"container: 'height' is a required property"),
    ({"physics": {"speed_of_sound": 0}}, r"physics\.speed_of_sound: 0 is less than or equal to the minimum of 0"),
    ({"time": {"end": 1.0}}, r"time: 'frame_interval' is a required property"),
    ({"particle_diameter": "thin"}, r"particle_diameter: 'thin' is not of type 'number'"),
    ({"phases": [{"name": "water", "rest_density": 1000}, {"name": "water", "rest_density": 500}]}, r"phases\[1\]\.name: 'water' is used twice"),
    ({"emitters": [{"phase": "water", "center": [0.2, 0.2, 0.4], "normal": [0, 0, -1], "radius": 0.1, "speed": 1, "start": 0}]}, r"emitters\[0\]: needs a stop time or max_particles"),
    ({"physics": {"speed_of_sound": float("nan")}}, r"physics\.speed_of_sound: nan is not a finite number"),
    ({"particle_diameter": 1e-4}, r"particle_diameter: 0\.0001 m .* would need about .* GiB .* over memory_budget_gib = 16"),
]


@pytest.mark.parametrize("change, message", BAD)
def test_bad_scene_fails_naming_file_and_key(tmp_path, change, message):
    path = write(tmp_path, box_scene(**change))
    with pytest.raises(SceneError, match=message) as info:
        load_scene(path)
    assert str(path) in str(info.value)


def test_unreadable_and_non_mapping(tmp_path):
    with pytest.raises(SceneError, match="cannot read scene file"):
        load_scene(tmp_path / "missing.yaml")
    p = tmp_path / "list.yaml"
    p.write_text("- 1\n- 2\n")
    with pytest.raises(SceneError, match="must be a mapping"):
        load_scene(p)
    p.write_text("a: [1, 2\n")
    with pytest.raises(SceneError, match="not valid YAML"):
        load_scene(p)


def test_bad_scene_fails_before_simulation_starts(tmp_path):
    from mpfluids.cli import main

    path = write(tmp_path, box_scene(support_radius=0.01))
    out = tmp_path / "frames.h5"
    assert main(["simulate", str(path), "--out", str(out), "--quiet"]) == 2
    assert not out.exists()
