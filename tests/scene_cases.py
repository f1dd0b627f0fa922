"""Small scene mappings shared by the simulation tests."""


def box_scene(**over):
    """A small one-phase scene mapping; keyword arguments replace top-level keys."""
    data = {
        "particle_diameter": 0.05,
        "container": {"shape": "box", "min": [0, 0, 0], "max": [0.5, 0.5, 0.5]},
        "phases": [{"name": "water", "rest_density": 1000.0, "viscosity": 0.01}],
        "fluid": [{"phase": "water", "shape": "box", "min": [0, 0, 0], "max": [0.5, 0.5, 0.25]}],
        "physics": {"gravity": [0, 0, -9.81], "speed_of_sound": 30.0, "cfl": 0.4},
        "time": {"end": 0.1, "frame_interval": 0.05},
    }
    data.update(over)
    return data
