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


class _CountingPool(StartPool):
    """A pool that records the size of every batch it is given."""

    def __init__(self, jobs: int) -> None:
        super().__init__(jobs)
        self.batches: list[int] = []

    def map(self, fn, items):  # noqa: ANN001, ANN201 - the parent's signature
        items = list(items)
        self.batches.append(len(items))
        return super().map(fn, items)


def test_independent_axis_groups_share_each_round_and_match_separate_runs():
    """Two uncoupled axes: their local solves go to the pool in shared batches, and each axis ends
    exactly where tuning it alone ends (the groups are independent problems)."""
    from pathlib import Path

    from nestdesign.spec.load import load_spec
    from nestdesign.tuning import tune

    spec = load_spec(Path(__file__).parent / "data" / "tune_nested.yaml")
    both_pool = _CountingPool(2)
    both = tune(spec, starts=2, pool=both_pool)
    assert both.status == "met"
    alone_batches = 0
    for axis in ("h", "v"):
        pool = _CountingPool(2)
        alone = tune(spec, starts=2, pool=pool, loops=[f"{axis}.dws", f"{axis}.aocs"])
        alone_batches += len(pool.batches)
        mine = {k: v for k, v in alone.params.items() if k.startswith(axis + ".")}
        assert mine and all(both.params[k] == v for k, v in mine.items())  # bit-identical
    assert both_pool.batches[0] == 4  # both groups' first rounds in one batch
    assert len(both_pool.batches) < alone_batches


def test_groups_independent_unless_a_stage_is_coupled():
    from pathlib import Path

    from nestdesign.analysis.loops import NestedSystem
    from nestdesign.spec.load import load_spec
    from nestdesign.tuning.core import groups_independent

    root = Path(__file__).parents[1]
    uncoupled = load_spec(root / "tests" / "data" / "tune_nested.yaml")
    groups = [["h.dws", "h.aocs"], ["v.dws", "v.aocs"]]
    assert groups_independent(NestedSystem(uncoupled, {}), groups)
    # the shipped spec's AOCS stage: matrix2^-1 diag(P_h, P_v) matrix2 is not diagonal (P_h != P_v)
    shipped = load_spec(root / "specs" / "grace-fo-nested-tune.yaml")
    assert not groups_independent(NestedSystem(shipped, {}), groups)
    assert groups_independent(NestedSystem(shipped, {}), [["h.dws"], ["v.dws"]])  # M then M^-1: SISO
