"""File-to-file stages shared by ``mpfluids`` (cli.py) and the Snakemake scripts.

Each stage reads its inputs with :mod:`mpfluids.io`, calls the library (arrays in, arrays
and dataclasses out) and writes its outputs atomically. The command line and the workflow
call the same function, so they write the same bits.
"""

from __future__ import annotations

import numba

__all__ = ["use_threads"]


def use_threads(n: int | None) -> int:
    """Run numba's parallel kernels on ``n`` threads (a rule's ``threads``; None or 0: all).

    Returns the number of threads now in use. Capped at numba's pool size, so asking a
    1-core job for 2 threads does not fail.
    """
    pool = numba.config.NUMBA_NUM_THREADS
    numba.set_num_threads(max(1, min(int(n or pool), pool)))
    return numba.get_num_threads()
