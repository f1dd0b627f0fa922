"""Numba's set-up for our processes: how many threads the parallel kernels use (one switch for the
CLI, the rules and the benchmarks), and a CPU target set up without what no kernel of ours uses."""

from __future__ import annotations

import sys

import numba as nb

__all__ = ["set_threads", "start_numba_target"]


def set_threads(n: int | None) -> int:
    """Let the numba kernels use ``n`` threads, at most the ``NUMBA_NUM_THREADS`` numba started with.

    Parameters
    ----------
    n : int or None
        Threads wanted, >= 1; None: all of them.

    Returns
    -------
    int
        The thread count now in use (frames do not depend on it).
    """
    cap = int(nb.config.NUMBA_NUM_THREADS)
    if n is not None and int(n) < 1:
        raise ValueError(f"threads: {n!r} must be a positive integer (at most {cap} here)")
    k = cap if n is None else min(int(n), cap)
    nb.set_num_threads(k)
    return k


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
