"""No-slip walls (physics.wall_friction) against Stokes' first problem; free-slip and symmetry faces conserve momentum."""

import numpy as np
import pytest

from mpfluids.scene import SceneError, scene_from_dict
from mpfluids.sph.simulate import Simulator

NU, T, H = 0.01, 0.1, 0.3  # kinematic viscosity [m^2/s], time [s], layer depth [m]


def sliding_layer(walls, faces=()):
    """A layer of depth H, no gravity, set sliding along the floor at 1 m/s; its mean x velocity after T."""
    sc = scene_from_dict({
        "particle_diameter": 0.02,
        "container": {"shape": "box", "min": [0, 0, 0], "max": [2.0, 0.2, 0.5]},
        "phases": [{"name": "water", "rest_density": 1000.0, "viscosity": NU}],
        "fluid": [{"phase": "water", "shape": "box", "min": [0.3, 0, 0], "max": [1.1, 0.2, H]}],
        "physics": {"gravity": [0, 0, 0], "speed_of_sound": 20.0, "wall_friction": walls,
                    "symmetry_faces": list(faces)},
        "time": {"end": T, "frame_interval": T},
    }, source="sliding-layer")
    sim = Simulator(sc)
    sim.v[:sim.n, 0] = 1.0
    sim.run()
    return float(sim.v[:sim.n, 0].mean())


def test_no_slip_floor_brakes_a_sliding_layer_like_stokes_first_problem():
    # A wall stopped under a fluid moving at U takes 2 U sqrt(nu t / pi) of its momentum per
    # unit area (the side walls are symmetry faces). A single layer of wall particles holds
    # the fluid with a slip of about one spacing: measured 0.64 of that at d = 0.02 m.
    stokes = 2.0 * np.sqrt(NU * T / np.pi) / H
    loss = 1.0 - sliding_layer("no_slip", ("y-", "y+"))
    assert 0.5 * stokes < loss < 1.1 * stokes, (loss, stokes)


@pytest.mark.parametrize("walls, faces", [("free_slip", ()), ("no_slip", ("y-", "y+", "z-"))])
def test_free_slip_walls_and_symmetry_faces_keep_the_momentum(walls, faces):
    assert sliding_layer(walls, faces) == pytest.approx(1.0, abs=1e-4)  # 1e-3 of the no-slip loss


def test_symmetry_faces_need_a_box():
    with pytest.raises(SceneError, match="symmetry_faces"):
        scene_from_dict({
            "particle_diameter": 0.1,
            "container": {"shape": "cylinder", "center": [0, 0], "radius": 1.0, "bottom": 0.0, "height": 1.0},
            "phases": [{"name": "water", "rest_density": 1000.0}],
            "fluid": [{"phase": "water", "shape": "box", "min": [-0.3, -0.3, 0], "max": [0.3, 0.3, 0.5]}],
            "physics": {"speed_of_sound": 20.0, "wall_friction": "no_slip", "symmetry_faces": ["z-"]},
            "time": {"end": 0.1, "frame_interval": 0.1},
        }, source="cylinder")
