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


def test_independent_axis_groups_share_each_round_with_the_same_results(monkeypatch):
    """Two uncoupled axes: their local solves go to the pool in shared batches, and the design is
    bit-identical to tuning the groups one after the other (independent problems)."""
    from pathlib import Path

    import nestdesign.tuning.core as core
    from nestdesign.spec.load import load_spec
    from nestdesign.tuning import tune

    spec = load_spec(Path(__file__).parent / "data" / "tune_nested.yaml")
    shared_pool = _CountingPool(2)
    shared = tune(spec, starts=2, pool=shared_pool)
    monkeypatch.setattr(core, "groups_independent", lambda system, groups: False)
    one_by_one_pool = _CountingPool(2)
    one_by_one = tune(spec, starts=2, pool=one_by_one_pool)
    assert shared.status == one_by_one.status == "met"
    assert shared.params == one_by_one.params  # bit-identical
    def per_group(r):  # the records of each group in order (the groups interleave in the shared run)
        return sorted([(h.stage, h.start, h.objective) for h in r.history], key=lambda x: x[0].partition(":")[0])

    assert per_group(shared) == per_group(one_by_one)
    assert shared_pool.batches[0] == 4 and one_by_one_pool.batches[0] == 2  # both groups' first rounds at once
    assert len(shared_pool.batches) < len(one_by_one_pool.batches)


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
