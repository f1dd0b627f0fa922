"""The realistic splashing frames of resources/frames/ (the tests' and the workflow's)."""

import functools
from pathlib import Path

from mpfluids.io.h5part import read_container, read_frame
from mpfluids.metrics.health import drop_lost_particles
from mpfluids.pipeline.measure import particle_masses

FRAMES = Path(__file__).resolve().parents[1] / "resources" / "frames"
NAMES = ["dam_break_2phase", "cylinder_3phase"]
#: The dam break as its columns meet: a thin sheet thrown up between them, droplets breaking
#: off it (9,800 particles); with NAMES, the frames every method's meshes are checked on.
SHEET = "dam_break_2phase_sheet"
ALL = NAMES + [SHEET]


@functools.lru_cache(maxsize=None)
def frame(name):
    path = FRAMES / f"{name}.h5"
    fr, _ = drop_lost_particles(read_frame(path, 0), read_container(path))
    return fr, particle_masses(path, fr)


@functools.lru_cache(maxsize=None)
def container(name):
    """The frame's container (the normal noise leaves out the vertices by its walls)."""
    return read_container(FRAMES / f"{name}.h5")


@functools.lru_cache(maxsize=None)
def extraction(name, method, options=()):
    """A frame's extraction by one method (``options``: sorted (key, value) pairs of
    ExtractParams), computed once per test session: the tests only read it."""
    from mpfluids.surface import extract_surfaces

    fr, _ = frame(name)
    return extract_surfaces(fr.positions, fr.phase, fr.rest_density, method=method,
                            particle_diameter=fr.particle_diameter, support_radius=fr.support_radius,
                            **dict(options))
