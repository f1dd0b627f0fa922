"""A process's start-up (mpfluids.startup): compiling ahead on the spare cores, the manifests current."""

from __future__ import annotations

import gc
import os
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from mpfluids import startup

ROOT = Path(__file__).resolve().parents[1]
VTK = ROOT / "tests" / "data" / "splishsplash" / "vtk"
MANIFESTS = sorted(p.stem for p in startup.MANIFEST_DIR.glob("*.json"))


def test_every_method_of_extract_has_a_manifest():
    from mpfluids.surface.params import METHODS

    assert {f"extract-{m}" for m in METHODS} <= set(MANIFESTS)


@pytest.mark.parametrize("name", MANIFESTS)
def test_manifest_entries_are_our_kernels_with_numba_types(name):
    import numba
    from numba.core import types

    entries = startup.load_manifest(name)
    assert entries, name
    for e in entries:
        f = startup._dispatcher(e)
        assert isinstance(f, numba.core.registry.CPUDispatcher), e
        assert bool(f.targetoptions.get("parallel")) == bool(e.get("parallel")), e
        assert all(isinstance(startup._numba_type(a), types.Type) for a in e["args"]), e


def test_parts_keep_the_order_and_share_the_compile_time():
    entries = [{"module": "m", "function": f"f{k}", "args": [], "seconds": s} for k, s in
               enumerate([4.0, 1.0, 1.0, 1.0, 1.0, 2.0, 2.0])]
    parts = startup.manifest_parts(entries, 2)
    assert [e for p in parts for e in p] == entries
    assert [sum(e["seconds"] for e in p) for p in parts] == [6.0, 6.0]
    assert startup.manifest_parts(entries, 1) == [entries]


def test_no_helpers_on_one_core_or_when_switched_off(monkeypatch):
    assert len(startup.start("extract-partition", cores=1)) == 0
    assert len(startup.start("no-such-manifest", cores=8)) == 0
    monkeypatch.setenv("MPFLUIDS_COMPILE_AHEAD", "0")
    assert len(startup.start("extract-partition", cores=8)) == 0


#: Runs `mpfluids extract` in this process and prints how many of our kernels it compiled.
_COUNT = """
import sys
from numba.core import event
from mpfluids.cli import main
n = []
class L(event.Listener):
    def on_start(self, ev): pass
    def on_end(self, ev):
        if ev.data["dispatcher"].py_func.__module__.startswith("mpfluids"):
            n.append(ev.data["dispatcher"].py_func.__qualname__)
event.register("numba:compile", L())
assert main(sys.argv[1:]) == 0
print("compiled", len(n), n)
"""


@pytest.mark.slow
@pytest.mark.parametrize("method", ["partition", "symmetric"])
def test_after_the_helpers_compiled_the_manifest_the_command_compiles_nothing(tmp_path, method):
    """A manifest that no longer matches the kernels (a new kernel, a changed argument type)
    would leave the command compiling what the helpers did not: the manifest is current when
    the command, after all of it was compiled into an empty cache, compiles nothing."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), MPFLUIDS_COMPILE_AHEAD="0",
               PYTHONPATH=os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]))
    helper = subprocess.run([sys.executable, "-m", "mpfluids.startup", f"extract-{method}", "0", "1"],
                            env=env, capture_output=True, text=True)
    assert helper.returncode == 0, helper.stderr[-2000:]
    args = ["extract", f"heavy={VTK}/ParticleData_heavy_{{}}.vtk", f"light={VTK}/ParticleData_light_{{}}.vtk",
            "--particle-radius", "0.05", "--up", "y", "--frame", "5", "--method", method, "--out",
            str(tmp_path / "meshes"), "--quiet"]
    run = subprocess.run([sys.executable, "-c", _COUNT, *args], env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "compiled 0 []" in run.stdout, (
        f"{run.stdout.strip()}: the manifest extract-{method} is stale; record it again with "
        "`python benchmarks/cold_start.py --record`")


def test_stopping_helpers_does_not_wait_for_their_compile_and_they_leave_no_half_written_cache_file(
        tmp_path, monkeypatch):
    import time

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("MPFLUIDS_COMPILE_AHEAD", raising=False)
    helpers = startup.start("extract-partition", cores=3)
    assert len(helpers) == 2
    time.sleep(4.0)  # past the imports, into the compiles
    processes = list(helpers.processes)
    pids = [p.pid for p in processes]
    assert all(p.poll() is None for p in processes)  # still compiling: the case to test
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")  # as the command records its warnings to print them
        helpers.stop()
        del processes
        gc.collect()
    assert len(helpers) == 0
    # (The command prints every warning: Popen's "subprocess N is still running" is not one.)
    assert not [w for w in caught if "still running" in str(w.message)]
    processes = [p for p in startup._ENDING if p.pid in pids]
    assert len(processes) == 2
    # Each ends after the kernel it is compiling (the longest recorded takes about 4 s of
    # CPU), not after its share of the manifest (about 14 s each).
    for p in processes:
        p.wait(timeout=60)
    assert not list((tmp_path / "cache").rglob("*.tmp.*"))


def test_run_skips_the_teardown_only_when_no_hdf5_file_is_open(monkeypatch, tmp_path):
    import h5py

    from mpfluids import cli

    exits = []
    monkeypatch.setattr(cli, "main", lambda **how: 3)
    monkeypatch.setattr(startup.os, "_exit", lambda code: exits.append(code))
    cli.run()
    assert exits == [3]  # the command's code, at once
    with h5py.File(tmp_path / "open.h5", "w"):
        with pytest.raises(SystemExit) as e:
            cli.run()  # an open HDF5 file: the usual exit, so that HDF5 closes it
    assert e.value.code == 3 and exits == [3]


def test_the_command_sets_up_numba_without_scipy_blas_and_linear_algebra_still_compiles():
    # A fresh interpreter, as the ``mpfluids`` script has: the target is set up without
    # importing scipy.linalg or cffi, and a kernel calling BLAS (np.dot) compiles afterwards.
    probe = (
        "import sys\n"
        "from mpfluids.startup import start_numba_target\n"
        "start_numba_target()\n"
        "print(sorted(n for n in ('scipy.linalg', 'scipy.linalg.cython_blas', 'cffi') if n in sys.modules))\n"
        "import numba, numpy as np\n"
        "dot = numba.njit(lambda a, b: np.dot(a, b))\n"
        "a = np.arange(6.0).reshape(2, 3)\n"
        "print(dot(a, a.T).tolist())\n"
    )
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    before, product = r.stdout.splitlines()
    assert before == "[]"
    assert product == "[[5.0, 14.0], [14.0, 50.0]]"
