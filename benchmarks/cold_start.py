"""Which kernels a first `mpfluids` command compiles, and how long each takes.

    python benchmarks/cold_start.py extract 'heavy=tests/data/splishsplash/vtk/ParticleData_heavy_{}.vtk' \
        'light=tests/data/splishsplash/vtk/ParticleData_light_{}.vtk' --particle-radius 0.05 --up y --frame 5 \
        --out /tmp/cold --quiet

runs the command in this process with an empty numba cache of its own (a temporary
``NUMBA_CACHE_DIR``), as the first run after an install does, and prints the whole time and,
per compiled function, the seconds numba spent compiling it (its ``numba:compile`` events;
a kernel's time includes the functions it calls, which are listed too). ``[par]`` marks
``parallel=True`` kernels.
"""

from __future__ import annotations

import collections
import os
import sys
import tempfile
import time


def main(argv: list[str]) -> int:
    os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="mpfluids_cold_")
    from numba.core import event

    seconds = collections.defaultdict(float)
    started = {}

    class Compiles(event.Listener):
        def on_start(self, ev):
            started[id(ev.data["dispatcher"]), str(ev.data["args"])] = time.perf_counter()

        def on_end(self, ev):
            d = ev.data["dispatcher"]
            t0 = started.pop((id(d), str(ev.data["args"])), None)
            if t0 is not None:
                par = " [par]" if d.targetoptions.get("parallel") else ""
                seconds[f"{d.py_func.__module__}.{d.py_func.__name__}{par}"] += time.perf_counter() - t0

    event.register("numba:compile", Compiles())
    t = time.perf_counter()
    from mpfluids.cli import main as mpfluids

    rc = mpfluids(argv)
    total = time.perf_counter() - t
    print(f"exit {rc}: {total:.1f} s in all, {len(seconds)} functions compiled")
    for name, s in sorted(seconds.items(), key=lambda kv: -kv[1]):
        print(f"{s:7.2f} s  {name}")
    return rc


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
