"""How many threads numba's parallel kernels use: one switch for the CLI, the rules and the benchmarks."""

from __future__ import annotations

import numba as nb

__all__ = ["set_threads"]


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
