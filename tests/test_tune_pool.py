"""The tuner's worker pool: results in input order, independent of the number of workers."""

from __future__ import annotations

import os
import time

import pytest

from nestdesign.errors import TuningError
from nestdesign.tuning.pool import StartPool


def _work(x: tuple[int, float]) -> tuple[int, int]:
    i, pause = x
    time.sleep(pause)
    return i * i, os.getpid()


def test_pool_results_in_order_and_shared_on_demand():
    # one long item first, then short ones: the other worker takes every short item meanwhile
    items = [(0, 0.6)] + [(i, 0.01) for i in range(1, 8)]
    pool = StartPool(2)
    assert pool.parallel  # Linux: the fork start method
    out = pool.map(_work, items)
    assert [v for v, _ in out] == [i * i for i, _ in items]
    assert pool.forks == 2
    pids = [p for _, p in out]
    assert len(set(pids)) == 2 and os.getpid() not in pids
    assert all(p != pids[0] for p in pids[1:])  # the long item's worker never got to a short one
    assert StartPool(1).map(_work, items[1:3]) == [(1, os.getpid()), (4, os.getpid())]


def _fail(x: int) -> int:
    if x == 3:
        raise RuntimeError("boom at 3")
    return x


def test_pool_reports_a_worker_failure():
    pool = StartPool(2)
    with pytest.raises(TuningError, match="boom at 3"):
        pool.map(_fail, list(range(6)))
