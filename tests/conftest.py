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
