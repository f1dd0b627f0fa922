"""Shared fixtures; the tests' own helpers (``surface_cases``, ``scene_cases``, ``mesh_check``, ...) live
beside this file and are importable from every test folder."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
import pytest

from mpfluids.scene import scene_from_dict
from scene_cases import box_scene


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture
def make_scene():
    def make(**over):
        return scene_from_dict(box_scene(**over), source="test-scene")
    return make


def pytest_collection_modifyitems(config, items):
    # The compile test runs first: while numba's cache is still empty (a clean clone, as in CI)
    # its first process compiles the extraction's kernels into the cache every later test loads,
    # instead of into a private cache of its own (about a minute of CI).
    first = [it for it in items if it.name == "test_first_process_says_it_compiles_and_the_second_does_not"]
    items[:] = first + [it for it in items if it not in first]
