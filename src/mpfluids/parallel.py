"""Numba's threads for our processes: how many the parallel kernels use (one switch for the CLI,
the rules and the benchmarks), the thread pool that runs them, and kernels with a serial and a
prange variant."""

from __future__ import annotations

import itertools
import types
from concurrent.futures import Future, ThreadPoolExecutor

import numba as nb

__all__ = ["set_threads", "for_chunks", "beside", "GRAIN_ELEMENTS", "GRAIN_PARTICLES", "sized_kernel",
           "SizedKernel", "PARALLEL_MIN_PARTICLES"]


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


# The parallel loops of the extraction and the measures are serial ``nogil`` kernels over a range
# [beg, end) of their loop, called on chunks of it by a pool of Python threads (for_chunks), not
# ``parallel=True`` (prange) kernels: numba compiles a prange loop's body a second time as a
# gufunc, with its own typing and parfor passes, so a parallel kernel compiled 2-3 times slower
# than the same loop serial (multilabel._mt 9.7 s against 3.4 s, narrowband._verify 5.8 s against
# 1.7 s), and the first extraction after an install spent most of its minute on that. A call
# costs some 50-100 us more than a prange loop's start (a sleeping thread to wake): nothing for
# the extraction's few dozen calls per frame, too much for the simulation's passes, called every
# step (a 2,000-particle column for 1.6 s ran in 12.2 s against 7.1 s), which are prange kernels
# from PARALLEL_MIN_PARTICLES on and serial below (SizedKernel).
_POOLS: dict[int, ThreadPoolExecutor] = {}
#: Chunks per thread: a few, so that threads that drew chunks of little work take more.
_CHUNKS_PER_THREAD = 4
#: ``grain`` of loops whose iterations take nanoseconds (arithmetic per element): handing a
#: chunk to a thread costs some 30-70 us, so a chunk must hold thousands of them.
GRAIN_ELEMENTS = 8192
#: ``grain`` of loops over particles that sum over their neighbours (about a microsecond each).
GRAIN_PARTICLES = 256


def for_chunks(kernel, n: int, *args, grain: int = 1) -> None:
    """Run ``kernel(beg, end, *args)`` over chunks [beg, end) covering ``range(n)``, in parallel.

    ``kernel`` is a ``nogil`` numba kernel whose iterations are independent (each writes its own
    outputs), so that the result does not depend on the chunks; it runs in the calling thread
    alone when one thread is in use or ``n`` is at most ``grain`` (iterations too few to share).

    Parameters
    ----------
    kernel : numba dispatcher
        Called as ``kernel(beg, end, *args)``.
    n : int
        Iterations of the loop.
    *args
        The kernel's other arguments.
    grain : int
        Fewest iterations worth a chunk of their own.
    """
    n = int(n)
    k = nb.get_num_threads()
    m = min(n // max(int(grain), 1), _CHUNKS_PER_THREAD * k)
    if k == 1 or m <= 1:
        kernel(0, n, *args)
        return
    pool = _POOLS.get(k)
    if pool is None:
        # k - 1 workers: the calling thread takes chunks too.
        pool = _POOLS[k] = ThreadPoolExecutor(max_workers=k - 1, thread_name_prefix="mpfluids")
    bounds = [n * i // m for i in range(m + 1)]
    ticket = itertools.count()  # next() of a count is atomic: each chunk is taken once
    jobs = [pool.submit(_take_chunks, kernel, bounds, ticket, args) for _ in range(min(k, m) - 1)]
    _take_chunks(kernel, bounds, ticket, args)
    # Every chunk is taken: a job still queued (its worker busy with another caller's chunks,
    # a thread running beside this one) would find none, so it is dropped, not waited for.
    for job in jobs:
        if not job.cancel():
            job.result()


def _take_chunks(kernel, bounds, ticket, args) -> None:
    """Run the next chunk not yet taken until none is left."""
    m = len(bounds) - 1
    while (i := next(ticket)) < m:
        kernel(bounds[i], bounds[i + 1], *args)


_BESIDE: list = []


def beside(function, *args) -> Future:
    """``function(*args)`` in a thread beside the calling one, as a Future (run at once in the
    calling thread when the kernels use one thread). For work independent of what the caller
    does meanwhile, whose kernels release the GIL (their :func:`for_chunks` calls share the pool)."""
    if nb.get_num_threads() == 1:
        done = Future()
        done.set_result(function(*args))
        return done
    if not _BESIDE:
        _BESIDE.append(ThreadPoolExecutor(max_workers=1, thread_name_prefix="mpfluids-beside"))
    return _BESIDE[0].submit(function, *args)


#: Fewest particles for which a :class:`SizedKernel` runs its ``parallel=True`` (prange) variant.
#: numba compiles a prange loop's body twice (the kernel and its gufunc), so the parallel variant
#: of the simulation's passes compiled 2.3 times slower than the serial one (29 s against 12.5 s
#: of CPU for a first simulate); below this count a scene's whole run is shorter than that
#: difference, above it the passes' second thread pays for it.
PARALLEL_MIN_PARTICLES = 4096


class SizedKernel:
    """A loop kernel as two numba dispatchers of one function: serial for small calls, prange for large.

    The prange loop of ``py_func`` is a plain ``range`` in the serial variant; each iteration
    writes its own outputs, so both give the same bits. Each variant compiles on its first call
    only (a small scene never compiles the parallel one) and has its own cache index (numba's
    cache key does not tell the two apart).

    Parameters
    ----------
    py_func : function
        The kernel; its first argument is the loop's length n unless called through :meth:`for_size`.
    **options
        numba.njit options of both variants (``parallel`` is set here).
    """

    def __init__(self, py_func, **options):
        serial = types.FunctionType(py_func.__code__, py_func.__globals__, py_func.__name__, py_func.__defaults__,
                                    py_func.__closure__)
        serial.__qualname__ = py_func.__qualname__ + "_serial"  # its own cache files
        serial.__doc__ = py_func.__doc__
        self.serial = nb.njit(**options)(serial)
        self.parallel = nb.njit(parallel=True, **options)(py_func)
        self.py_func = py_func
        self.__doc__ = py_func.__doc__

    def for_size(self, n: int):
        """The variant for a loop over ``n`` particles."""
        return self.parallel if n >= PARALLEL_MIN_PARTICLES else self.serial

    def __call__(self, n, *args):
        return self.for_size(n)(n, *args)


def sized_kernel(**options):
    """Decorator: ``@sized_kernel(cache=True, ...)`` makes a :class:`SizedKernel` of a prange kernel."""
    return lambda py_func: SizedKernel(py_func, **options)
