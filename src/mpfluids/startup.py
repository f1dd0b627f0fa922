"""How a process of ours starts and ends: the start-up measures in one place, each with what it buys.

- :func:`start_numba_target`: numba's CPU target set up without two modules no kernel of ours
  uses (0.4-0.5 s of a 3 s one-frame extraction).
- :func:`is_cached`, :func:`mark_cached`: whether a command's kernels are in numba's cache, by
  a stamp the command leaves there after its first run (numba has no call that answers it
  without compiling). It decides the "compiling kernels" notice and the helpers below.
- :func:`start`: on a cold cache, the command's kernels compiled on the spare cores while the
  command runs (the first default extract of a frame 13.3 s against 19.7 s on 2 cores,
  benchmarks/README.md "Cold start"). numba compiles one kernel at a time on one core. A
  *manifest* (``manifests/<name>.json`` in the package, recorded from a cold run by
  :func:`record`, ``python benchmarks/cold_start.py --record``) lists the kernels one command
  compiles, in the order it compiles them, with their argument types and compile seconds. It is
  cut into parts of about equal compile time; the command keeps the first, and one helper process
  per spare core (``python -m mpfluids.startup NAME PART PARTS``) compiles another into numba's
  cache. The command runs as it always does: a kernel a helper has finished by the time the
  command first calls it is loaded from the cache, any other it compiles itself. So a stale
  manifest costs only the helpers' time, never a result (tests/test_startup.py checks that every
  manifest is current). ``MPFLUIDS_COMPILE_AHEAD=0`` switches the helpers off.
- :func:`exit_without_teardown`: the ``mpfluids`` script's exit, without the interpreter freeing
  numba's compiler state (0.3-0.4 s a process).
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

__all__ = ["start_numba_target", "is_cached", "mark_cached", "start", "Helpers", "load_manifest", "manifest_parts",
           "record", "exit_without_teardown", "MANIFEST_DIR", "MAX_HELPERS"]

MANIFEST_DIR = Path(__file__).resolve().parent / "manifests"
#: Most helper processes: past a few, the parts become single kernels and the command itself
#: is what remains to wait for.
MAX_HELPERS = 3


# Imported by numba when it sets up its CPU target (at the first kernel call), for features no
# kernel of ours uses: scipy's BLAS for np.correlate and np.convolve, cffi for calling cffi
# functions from kernels. Importing them is 0.4-0.5 s of a 3 s one-frame extraction here.
_NOT_USED_BY_KERNELS = ("scipy.linalg.cython_blas", "cffi")


def start_numba_target() -> None:
    """Set up numba's CPU target with the modules of ``_NOT_USED_BY_KERNELS`` hidden.

    For a process that runs nothing but our commands (the ``mpfluids`` script, the
    workflow's rule scripts), before its first kernel call; elsewhere numba sets its
    target up itself at the first kernel, with everything it finds installed.

    A ``None`` entry in ``sys.modules`` makes ``import`` raise ImportError, which numba takes
    as "not installed" (np.correlate then uses its own loop; linear algebra, np.dot included,
    imports scipy's BLAS when a kernel using it is compiled). The entries are removed again
    at once, so that anything imported later sees the modules as they are.
    """
    hidden = [name for name in _NOT_USED_BY_KERNELS if name not in sys.modules]
    for name in hidden:
        sys.modules[name] = None
    try:
        from numba.core.registry import cpu_target

        cpu_target.target_context.refresh()
    except (ImportError, AttributeError):
        pass  # numba's internals moved, or a newer numba needs these: it sets up at the first kernel
    finally:
        for name in hidden:
            if name in sys.modules and sys.modules[name] is None:
                del sys.modules[name]


def _cache_places(src_dir: Path) -> list:
    """Where numba keeps the cache of the modules in ``src_dir``: NUMBA_CACHE_DIR if set, else
    ``__pycache__`` beside them or, if that is not writable, the user-wide cache (numba's
    naming, ``numba.core.caching``)."""
    import numba

    sub = f"{src_dir.name}_{hashlib.sha1(str(src_dir).encode()).hexdigest()}"
    if numba.config.CACHE_DIR:
        return [Path(numba.config.CACHE_DIR) / sub]
    return [src_dir / "__pycache__", Path.home() / ".cache" / "numba" / sub]


def _stamp(name: str) -> Path | None:
    """The stamp of ``name`` in the cache place of the package's top-level kernels (a place
    with numba's index files in it, so that clearing the cache clears the stamp too)."""
    for place in _cache_places(Path(__file__).resolve().parent):
        if place.is_dir() and any(place.glob("*.nbi")) and os.access(place, os.W_OK):
            return place / f"mpfluids-{name}.stamp"
    return None


def is_cached(name: str, sources) -> bool:
    """Whether the command ``name`` has run (:func:`mark_cached`) since any of ``sources``
    (the files of its kernels) last changed."""
    stamp = _stamp(name)
    if stamp is None or not stamp.exists():
        return False
    t = stamp.stat().st_mtime
    return all(Path(src).stat().st_mtime <= t for src in sources if Path(src).exists())


def mark_cached(name: str) -> None:
    """Leave the stamp of ``name`` (after the command's first kernels ran, so they are cached)."""
    stamp = _stamp(name)
    if stamp is not None:
        stamp.write_text("the kernels of this command are in numba's cache\n")


def manifest_path(name: str) -> Path:
    return MANIFEST_DIR / f"{name}.json"


def load_manifest(name: str) -> list[dict]:
    """The entries of manifest ``name`` (``module``, ``function``, ``args``: numba type names,
    ``seconds``: compile CPU seconds when recorded); [] where there is none."""
    try:
        return json.loads(manifest_path(name).read_text())["kernels"]
    except (OSError, ValueError, KeyError):
        return []


def manifest_parts(entries: list[dict], parts: int) -> list[list[dict]]:
    """``entries`` cut, in order, into ``parts`` runs of about equal recorded compile time."""
    total = sum(float(e.get("seconds", 1.0)) for e in entries) or 1.0
    out = [[] for _ in range(parts)]
    done = 0.0
    for e in entries:
        k = min(parts - 1, int(parts * done / total))
        out[k].append(e)
        done += float(e.get("seconds", 1.0))
    return out


#: Helpers asked to end and maybe still compiling: held until the process exits, so that
#: their Popen objects are not collected while they run (Popen's finaliser then warns
#: "subprocess N is still running", which the command would print among its warnings).
_ENDING: list = []


class Helpers:
    """The helper processes :func:`start` started; :meth:`stop` ends them (their finished
    kernels stay in the cache)."""

    def __init__(self, processes: list):
        self.processes = processes

    def __len__(self) -> int:
        return len(self.processes)

    def stop(self) -> None:
        """Ask every helper to end, without waiting for it.

        A helper inside an LLVM compile sees the signal only when that kernel is done, up
        to seconds later on a loaded machine; the command need not wait for it: the helper
        then ends by itself, and numba drops the cache file it was writing.
        """
        _ENDING[:] = [p for p in _ENDING if p.poll() is None]  # (poll reaps the ones that have ended)
        for p in self.processes:
            if p.poll() is None:
                p.terminate()
                _ENDING.append(p)
        self.processes = []


def start(name: str, *, cores: int | None = None) -> Helpers:
    """Start the helpers for manifest ``name`` (none with one core, no manifest, or
    ``MPFLUIDS_COMPILE_AHEAD=0``). Call it only when the command's kernels are not cached."""
    entries = load_manifest(name)
    cores = (len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1) \
        if cores is None else int(cores)
    n = min(MAX_HELPERS, cores - 1, max(0, len(entries) - 1))
    if n <= 0 or os.environ.get("MPFLUIDS_COMPILE_AHEAD", "1") == "0":
        return Helpers([])
    src = str(Path(__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (src, os.environ.get("PYTHONPATH", "")) if p))
    procs = [subprocess.Popen([sys.executable, "-m", "mpfluids.startup", name, str(k), str(n + 1),
                               str(os.getpid())], env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
             for k in range(1, n + 1)]
    return Helpers(procs)


def _numba_type(name: str):
    from numba.core import types

    namespace = dict(vars(types))
    namespace["bool"] = types.boolean
    return eval(name, {"__builtins__": {}}, namespace)  # noqa: S307 (our own manifest: numba type reprs)


def _dispatcher(entry: dict):
    """The numba dispatcher an entry names (of a SizedKernel, the variant it names)."""
    import importlib

    f = importlib.import_module(entry["module"])
    *outer, name = entry["function"].split(".")
    for attr in outer:
        f = getattr(f, attr)
    if not hasattr(f, name) and name.endswith("_serial"):  # the serial variant of a SizedKernel
        return getattr(f, name[: -len("_serial")]).serial
    f = getattr(f, name)
    return f.parallel if hasattr(f, "parallel") and hasattr(f, "serial") else f


def compile_part(name: str, part: int, parts: int, parent: int | None = None) -> int:
    """Compile part ``part`` of ``parts`` of manifest ``name`` into numba's cache; stops early
    when the process ``parent`` has gone. Returns the number of kernels compiled or loaded."""
    import signal

    stopping = []

    def stop(signum, frame):
        # Raised inside the compile: numba removes a cache file it was writing (os.replace of
        # a temporary one); the flag ends the loop whatever numba makes of the exception.
        stopping.append(signum)
        raise _Stopped

    signal.signal(signal.SIGTERM, stop)
    start_numba_target()  # the command's own set-up: the same compiled code, the same cache entries
    done = 0
    for e in manifest_parts(load_manifest(name), parts)[part]:
        if stopping or (parent is not None and os.getppid() != parent):
            break
        try:
            _dispatcher(e).compile(tuple(_numba_type(a) for a in e["args"]))
            done += 1
        except Exception:  # a stale entry: the command compiles that kernel itself
            continue
    return done


class _Stopped(Exception):
    """SIGTERM in a helper (:meth:`Helpers.stop`)."""


def record(name: str, command, *, command_name: str = "") -> list[dict]:
    """Run ``command()`` in this process and write what it compiled of ours as manifest
    ``name``; returns the entries. Run it where numba's cache is empty (``NUMBA_CACHE_DIR``
    set to an empty folder before numba is imported), or the cached kernels are left out."""
    import time

    from numba.core import event

    entries, started = [], {}

    class Compiles(event.Listener):
        def on_start(self, ev):
            started[id(ev.data["dispatcher"]), str(ev.data["args"])] = time.process_time()

        def on_end(self, ev):
            d = ev.data["dispatcher"]
            t0 = started.pop((id(d), str(ev.data["args"])), None)
            if d.py_func.__module__.split(".")[0] == "mpfluids" and t0 is not None:
                entries.append({"module": d.py_func.__module__, "function": d.py_func.__qualname__,
                                "args": [repr(t) for t in ev.data["args"]],
                                **({"parallel": True} if d.targetoptions.get("parallel") else {}),
                                "seconds": round(time.process_time() - t0, 3)})

    listener = Compiles()
    event.register("numba:compile", listener)
    try:
        command()
    finally:
        event.unregister("numba:compile", listener)
    MANIFEST_DIR.mkdir(exist_ok=True)
    tmp = manifest_path(name).with_suffix(".tmp")
    lines = ",\n".join(json.dumps(e) for e in entries)  # one kernel a line: diffs show what changed
    tmp.write_text(f'{{"command": {json.dumps(command_name)},\n"kernels": [\n{lines}\n]}}\n')
    tmp.replace(manifest_path(name))
    return entries


def _hdf5_files_open() -> bool:
    h5py = sys.modules.get("h5py")
    return h5py is not None and len(h5py.h5f.get_obj_ids(types=h5py.h5f.OBJ_FILE)) > 0


def exit_without_teardown(code: int) -> None:
    """Exit with ``code`` once the streams are flushed, skipping the interpreter's teardown.

    When a command returns, everything it wrote is closed and in place (written to a
    temporary name, then renamed); what is left is the interpreter freeing numba's compiler
    state, about 0.3-0.4 s per process here (0.39 s after one kernel call, 0.06 s with
    numpy alone), a tenth of a one-frame extraction. Unless an HDF5 file is still open: then
    the usual exit, so that HDF5 closes it.
    """
    sys.stdout.flush()
    sys.stderr.flush()
    if _hdf5_files_open():
        sys.exit(code)
    os._exit(code)


if __name__ == "__main__":
    sys.exit(0 if compile_part(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]),
                               int(sys.argv[4]) if len(sys.argv) > 4 else None) >= 0 else 1)
