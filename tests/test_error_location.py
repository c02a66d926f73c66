"""Errors raised deep in analyze / tune name the spec file and the key path they concern (issue 17).

Each case is a spec that loads but that analysis or tuning refuses; the message must read
``<spec file>: <key path>: ...`` with the key path of the loop, block, goal or setting concerned.
"""

from __future__ import annotations

import tempfile
import warnings
from pathlib import Path

import pytest

from nestdesign.analysis import analyze
from nestdesign.errors import AnalysisError, NestDesignError, SpecError, error_context
from nestdesign.spec import load_spec
from nestdesign.tuning import tune

ROOT = Path(__file__).resolve().parents[1]
SINGLE = ROOT / "specs" / "single-loop.yaml"
NESTED = ROOT / "specs" / "grace-fo-nested.yaml"

ANALYZE_CASES = [
    (SINGLE, ["axes.h.dws.goals.s_bounds=[{f_hz: 1.0e7, max_db: -30}]"], "axes.h.dws.goals: s_bounds[0].f_hz"),
    (SINGLE, ["axes.h.dws.discretization={prewarp_hz: 15000}"], "axes.h.dws.discretization: prewarp_hz=15000.0"),
    (SINGLE, [f"axes.h.dws.plant=[{{type: model, path: {ROOT / 'plants' / 'matrix1_dws.yaml'}}}]"],
     "axes.h.dws: "),
    (SINGLE, [f"axes.h.dws.plant=[{{type: measurement, path: {ROOT / 'plants' / 'dws_fsm_h.txt'}}}]",
              "axes.h.dws.goals.s_bounds=[{f_hz: 1.0e-9, max_db: -30}]"], "axes.h.dws: loop h.dws: no model view"),
    (NESTED, ["axes.h.aocs.goals.s_bounds=[{f_hz: 100.0, max_db: -3}]"], "axes.h.aocs.goals: s_bounds[0].f_hz"),
    (NESTED, ["axes.v.dws.discretization={prewarp_hz: 12000}"], "axes.v.dws.discretization: "),
]


def _where(spec) -> str:
    return str(spec.source_path)


@pytest.mark.parametrize("path,overrides,key", ANALYZE_CASES)
def test_analysis_errors_name_file_and_key(path, overrides, key):
    spec = load_spec(path, overrides=overrides)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(NestDesignError) as ei:
            analyze(spec, raw=False, continuous=False)
    assert str(ei.value).startswith(f"{_where(spec)}: {key}"), str(ei.value)


@pytest.mark.parametrize("overrides,key", [
    (["axes.h.dws.goals.ugf_hz=[9000, 9700]"], "axes.h.dws.goals.ugf_hz: UGF goal"),
    (["tuning.objective.type=min_ttl"], "tuning.objective.type: objective min_ttl needs requirements.pointing"),
    (["tuning.objective.type=max_low_freq_gain", "tuning.objective.max_gain_at={f_hz: 1.0e-6}"],
     "tuning.objective.max_gain_at.f_hz: 1e-06 Hz is outside loop h.dws"),
])
def test_tuning_errors_name_file_and_key(overrides, key):
    spec = load_spec(SINGLE, overrides=overrides)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(NestDesignError) as ei:
            tune(spec, starts=1, jobs=1)
    assert str(ei.value).startswith(f"{_where(spec)}: {key}"), str(ei.value)


def test_the_fuzzed_specs_refused_in_analysis_are_located():
    """The 6 specs of the 2,000-spec fuzz (seed 17) that load but fail in analyze were the sample
    of issue 17's "only 25 of 155 name the file"; each now names file and key path (the fuzz
    itself counts an unlocated analysis error as an escape)."""
    from spec_fuzz import mutated_specs, run_one

    specs = mutated_specs(1943, 17)
    with tempfile.TemporaryDirectory() as tmp:
        for i in (214, 891, 1032, 1781, 1937, 1942):
            outcome, detail, _ = run_one(specs[i], Path(tmp), limit_s=60.0)
            assert outcome == "refused_analyze", (i, outcome, detail)


def test_error_context_keeps_type_and_deeper_keys():
    with pytest.raises(SpecError) as ei:
        with error_context("f.yaml", "axes.h.dws"):
            with error_context("f.yaml", "axes.h.dws.plant.0"):
                raise SpecError("bad value")
    assert str(ei.value) == "f.yaml: axes.h.dws.plant.0: bad value"
    with pytest.raises(AnalysisError) as ei:
        with error_context("f.yaml", "tuning"):
            raise AnalysisError("tuning.objective.type: needs x")
    assert str(ei.value) == "f.yaml: tuning.objective.type: needs x"
    with pytest.raises(AnalysisError) as ei:
        with error_context(None, "axes.h.dws"):
            raise AnalysisError("boom")
    assert str(ei.value) == "spec: axes.h.dws: boom"
    with pytest.raises(KeyError):  # other exceptions pass untouched
        with error_context("f.yaml", "axes.h.dws"):
            raise KeyError("x")


def _raise_located(x):
    if x == 2:
        raise SpecError("f.yaml: axes.h.dws.compensator.0: bad value")
    return x


def test_errors_in_tuning_workers_come_back_as_raised():
    """A NestDesignError in a forked start worker reaches the caller with its type and its
    located message (it used to become 'a tuning worker process failed' with a traceback)."""
    from nestdesign.tuning.pool import StartPool

    pool = StartPool(2)
    if not pool.parallel:
        pytest.skip("no fork start method")
    with pytest.raises(SpecError, match=r"^f\.yaml: axes\.h\.dws\.compensator\.0: bad value$"):
        pool.map(_raise_located, [0, 1, 2, 3])
    assert pool.map(_raise_located, [0, 1, 3]) == [0, 1, 3]
