"""Fuzzing the spec loader and ``analyze`` (issue 17.7): mutated variants of a spec with every block
type and every goal either load (and analyse) or raise a nestdesign error in the project's words
naming the file -- nothing else may escape.

Fast cases run by default (a few seconds); the long run (2,000 specs) is marked slow:

    PYTHONPATH=. python -m pytest -p no:xdist -m slow tests/test_spec_fuzz.py
    PYTHONPATH=. python benchmarks/spec_fuzz.py --n 2000 --seed 17   # same, with counts in a JSON file
"""

from __future__ import annotations

import random
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from spec_fuzz import HOSTILE, campaign, kitchen_sink, leaf_paths, mutate, run_one

BASE = kitchen_sink()
PATHS = leaf_paths(BASE)


class _HypothesisChooser:
    """``random.Random``-like chooser driven by hypothesis (so failures shrink and replay)."""

    def __init__(self, data) -> None:
        self.data = data

    def choice(self, seq):
        return self.data.draw(st.sampled_from(list(seq)))

    def uniform(self, a, b):
        return self.data.draw(st.floats(a, b))

    def randint(self, a, b):
        return self.data.draw(st.integers(a, b))


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_loader_never_lets_anything_else_escape(data):
    spec = mutate(BASE, _HypothesisChooser(data), data.draw(st.integers(1, 3)))
    with tempfile.TemporaryDirectory() as tmp:
        outcome, detail, _ = run_one(spec, Path(tmp), analyse=False, limit_s=20.0)
    assert outcome in ("ok", "refused_load", "skipped"), detail


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(path=st.sampled_from(PATHS), value=st.sampled_from(HOSTILE))
def test_every_key_with_every_hostile_value(path, value):
    import copy

    d = copy.deepcopy(BASE)
    node = d
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = copy.deepcopy(value)
    with tempfile.TemporaryDirectory() as tmp:
        outcome, detail, _ = run_one(d, Path(tmp), analyse=False, limit_s=20.0)
    assert outcome in ("ok", "refused_load", "skipped"), detail


def test_analyze_on_scaled_values_refuses_cleanly_or_runs():
    """A spec with every block type and goal, two numbers scaled by up to 1e+-8: analyse or refuse
    (the long run below and benchmarks/spec_fuzz.py analyse many more)."""
    rnd = random.Random(5)
    small = kitchen_sink()
    del small["axes"]["h"]["aocs"]  # one loop keeps the default suite fast
    small["requirements"]["pointing"]["sources"] = {
        k: v for k, v in small["requirements"]["pointing"]["sources"].items() if "aocs" not in str(v)}
    numeric = [p for p in leaf_paths(small) if isinstance(_get(small, p), (int, float))
               and not isinstance(_get(small, p), bool)]
    outcomes = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(1):
            d = mutate(small, _OnlyScale(rnd, numeric), 2)
            outcome, detail, _ = run_one(d, Path(tmp), analyse=True, limit_s=120.0)
            assert outcome in ("ok", "refused_load", "refused_analyze"), detail
            outcomes.append(outcome)
    assert len(outcomes) == 1


def _get(d, path):
    for p in path:
        d = d[p]
    return d


class _OnlyScale:
    """Chooser that always picks a numeric path and the 'scale' mutation."""

    def __init__(self, rnd: random.Random, numeric) -> None:
        self.rnd, self.numeric, self._next_path = rnd, numeric, True

    def choice(self, seq):
        seq = list(seq)
        if self._next_path and seq and isinstance(seq[0], tuple):
            self._next_path = False
            return self.rnd.choice(self.numeric)
        self._next_path = True
        return "scale" if "scale" in seq else self.rnd.choice(seq)

    def uniform(self, a, b):
        return self.rnd.uniform(a, b)

    def randint(self, a, b):
        return self.rnd.randint(a, b)


@pytest.mark.slow
def test_long_spec_fuzz_run(tmp_path):
    res = campaign(2000, 17, tmp_path, analyse=True, limit_s=60.0, workers=2)
    assert res["over_10s"] == 0, res["over_10s"]
    assert res["counts"].get("escape", 0) == 0, res["escapes"][:5]
    assert res["counts"].get("hang", 0) == 0, res["escapes"][:5]
