"""mpfluids.parallel.for_chunks: every iteration runs exactly once, also when two threads share the pool."""

import threading

import numba as nb
import numpy as np

from mpfluids.parallel import GRAIN_ELEMENTS, beside, for_chunks, set_threads


@nb.njit(nogil=True)
def _count_visits(beg, end, visits):
    for i in range(beg, end):
        visits[i] += 1


def test_every_iteration_once_with_two_callers_sharing_the_pool():
    """Two threads call for_chunks at once, so each one's queued job may wait behind the other's
    chunks (and is then dropped once its caller has taken every chunk itself): no chunk may be
    lost or run twice."""
    before = set_threads(None)
    try:
        set_threads(2)
        n = 40 * GRAIN_ELEMENTS + 17
        results, errors = [], []

        def caller():
            try:
                for _ in range(200):
                    visits = np.zeros(n, dtype=np.int64)
                    for_chunks(_count_visits, n, visits, grain=GRAIN_ELEMENTS)
                    results.append(visits)
            except Exception as exc:  # noqa: BLE001 (reported below)
                errors.append(exc)

        threads = [threading.Thread(target=caller) for _ in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        set_threads(before)
    assert not errors
    assert len(results) == 400
    for visits in results:
        assert (visits == 1).all()


def test_beside_runs_in_another_thread_and_gives_the_result():
    before = set_threads(None)
    try:
        for threads in (1, 2):
            set_threads(threads)
            job = beside(lambda a, b: (a + b, threading.get_ident()), 2, 3)
            total, ident = job.result()
            assert total == 5
            assert (ident == threading.get_ident()) == (threads == 1)
    finally:
        set_threads(before)
