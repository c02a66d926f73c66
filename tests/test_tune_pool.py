"""The tuner's worker pool: results in input order, independent of the number of workers."""

from __future__ import annotations

import multiprocessing
import os

import pytest

from nestdesign.errors import TuningError
from nestdesign.tuning.pool import StartPool


_SHORT_DONE = multiprocessing.get_context("fork").Semaphore(0)
N_SHORT = 7


def _work(i: int) -> tuple[int, int]:
    if i == 0:  # the long item: it ends only once every short item has run (in the other worker)
        for _ in range(N_SHORT):
            if not _SHORT_DONE.acquire(timeout=120):
                raise RuntimeError("the short items did not run while the long one was busy")
    else:
        _SHORT_DONE.release()
    return i * i, os.getpid()


def test_pool_results_in_order_and_shared_on_demand():
    # one long item first, then short ones: the other worker takes every short item meanwhile (a
    # fixed round-robin share would leave items 2, 4, 6 behind the long one and time out)
    items = list(range(N_SHORT + 1))
    pool = StartPool(2)
    assert pool.parallel  # Linux: the fork start method
    out = pool.map(_work, items)
    assert [v for v, _ in out] == [i * i for i in items]
    assert pool.forks == 2
    pids = [p for _, p in out]
    assert len(set(pids)) == 2 and os.getpid() not in pids
    assert all(p != pids[0] for p in pids[1:])  # the long item's worker never got to a short one
    assert StartPool(1).map(lambda i: i + 1, [1, 2]) == [2, 3]


def _fail(x: int) -> int:
    if x == 3:
        raise RuntimeError("boom at 3")
    return x


def test_pool_reports_a_worker_failure():
    pool = StartPool(2)
    with pytest.raises(TuningError, match="boom at 3"):
        pool.map(_fail, list(range(6)))
