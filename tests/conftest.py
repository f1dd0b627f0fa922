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


#: Test files that read the same session-wide computations (``realistic_frames``' cached
#: extractions of the splashing frames): under pytest-xdist they run in one worker, which
#: computes each extraction once.
SHARED_WORK = {f"tests/{f}": "realistic frames" for f in (
    "surface/test_surface_realistic.py", "surface/test_mesh_validity.py", "metrics/test_metrics_validity.py")}

#: The files that take longest (a minute or more of CPU each, in this order), started first so
#: that the workers finish together rather than one of them running the last long file alone.
LONGEST_FIRST = ["tests/pipeline/test_pipeline_smoke.py", "tests/sph/test_validation.py",
                 "tests/surface/test_surface_realistic.py", "tests/surface/test_mesh_validity.py",
                 "tests/sph/test_simulate_resume.py", "tests/pipeline/test_pipeline_resume.py"]


def _file_of(nodeid: str) -> str:
    return nodeid.split("::", 1)[0]


def pytest_collection_modifyitems(config, items):
    rank = {f: k for k, f in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda it: rank.get(_file_of(it.nodeid), len(rank)))  # stable: the rest as collected


def pytest_configure(config):
    if hasattr(config.option, "loadscopereorder"):
        config.option.loadscopereorder = False  # keep LONGEST_FIRST's order, not "most tests first"


@pytest.hookimpl(optionalhook=True)  # xdist's hook: absent under -p no:xdist
def pytest_xdist_make_scheduler(config, log):
    from xdist.scheduler import LoadScopeScheduling

    class ByFileSharingWork(LoadScopeScheduling):
        """One work unit per test file (module-scoped fixtures run once), SHARED_WORK's files as one."""

        def _split_scope(self, nodeid):
            return SHARED_WORK.get(_file_of(nodeid), _file_of(nodeid))

    return ByFileSharingWork(config, log)
