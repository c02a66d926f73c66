"""Robust tuning: a design that meets every hard goal on every scenario it was tuned for.

``tuning.robust: {samples: M, yield: 0.95}`` (see :mod:`nestdesign.spec.uncertainty`):

1. tune the nominal spec (:func:`nestdesign.tuning.tune`);
2. analyse the design on ``M`` scenario plant sets (draws ``0..M-1`` of seed ``robust.seed``, or,
   with ``source: measurements``, one plant set per listed sweep);
3. where a hard goal fails on some scenario, back off its limit by the shortfall seen over the
   scenarios (x1.25; PM/GM/modulus limits raised, a UGF range shrunk by the worst ratio) and
   re-tune the nominal spec with the tightened goals; repeat (at most ``MAX_ROUNDS``) until every
   scenario meets every original hard goal;
4. verify both designs, nominal and robust, by the Monte-Carlo yield on ``verify_samples`` fresh
   draws (seed ``robust.seed + 1``), with its binomial interval.

The tuner itself is unchanged (a scenario-constrained problem with back-off, not a new solver):
the tightened goals are an ordinary spec, so verification, repairs and raw-data checks all apply.
"""

from __future__ import annotations

import inspect
import math
import time
from dataclasses import dataclass, field
from typing import Any, Mapping

from nestdesign.errors import TuningError
from nestdesign.robust.engine import local_scheduler, run_draws
from nestdesign.robust.evaluate import DrawOutcome, Job, evaluate
from nestdesign.robust.montecarlo import envelope_grids
from nestdesign.robust.stats import yield_interval
from nestdesign.robust.uncertainty import Uncertainty, build_uncertainty
from nestdesign.spec.load import load_spec_dict
from nestdesign.spec.schema import Spec
from nestdesign.tuning.core import tune
from nestdesign.tuning.result import TuningResult

__all__ = ["RobustTuneResult", "robust_tune", "MAX_ROUNDS"]

MAX_ROUNDS = 4
BACKOFF_FACTOR = 1.25
#: goal key -> (metric of a draw, kind)
_GOALS = {"pm_min_deg": ("phase_margin_deg", "min"), "gm_min_db": ("gain_margin_db", "min"),
          "modulus_margin_min": ("modulus_margin", "min"), "ugf_hz": ("ugf_hz", "range")}


@dataclass
class RobustTuneResult:
    """Nominal and robust designs side by side."""

    nominal: TuningResult
    robust: TuningResult
    rounds: int
    scenarios: int
    scenario_source: str
    scenarios_met: bool
    backoff: dict[str, dict[str, Any]]
    yield_nominal: dict[str, Any]
    yield_robust: dict[str, Any]
    target_yield: float
    verify_samples: int
    verify_seed: int
    wall_s: float
    tune_s: float
    failed_nominal: dict[str, int] = field(default_factory=dict)
    failed_robust: dict[str, int] = field(default_factory=dict)

    @property
    def status(self) -> str:
        """``met``: the robust design's verification met every hard goal, it met them on every
        scenario, and its Monte-Carlo yield reaches the target; else ``robust_not_met``."""
        ok = self.robust.status == "met" and self.scenarios_met and self.yield_robust["value"] >= self.target_yield
        return "met" if ok else "robust_not_met"

    def to_dict(self) -> dict[str, Any]:
        """JSON summary (``design.json``'s ``robust`` entry)."""
        return {
            "schema": "nestdesign-robust-tuning", "schema_version": 1,
            "status": self.status, "rounds": self.rounds, "scenarios": self.scenarios,
            "scenario_source": self.scenario_source, "scenarios_met": self.scenarios_met,
            "backoff": self.backoff, "target_yield": self.target_yield,
            "verification": {"samples": self.verify_samples, "seed": self.verify_seed,
                             "nominal": {"yield": self.yield_nominal, "failed_goals": self.failed_nominal,
                                         "params": self.nominal.params},
                             "robust": {"yield": self.yield_robust, "failed_goals": self.failed_robust,
                                        "params": self.robust.params}},
            "wall_s": self.wall_s, "tune_s": self.tune_s,
        }


def _tightened(spec: Spec, backoff: Mapping[str, Mapping[str, Any]]) -> Spec:
    """The spec with each loop's goals tightened by ``backoff`` and no ``tuning.robust``."""
    d = spec.to_yaml_dict()
    d["tuning"].pop("robust", None)
    for lname, b in backoff.items():
        a, _, n = lname.partition(".")
        g = d["axes"][a][n]["goals"]
        goals = spec.loop(lname).goals
        for key, v in b.items():
            if key == "ugf_hz":
                g["ugf_hz"] = [float(v[0]), float(v[1])]
            else:
                g[key] = float(getattr(goals, key)) + float(v)
    return load_spec_dict(d, where=f"{spec.source_path or 'spec'} (robust back-off)", source_path=spec.source_path)


def _update_backoff(spec: Spec, backoff: dict[str, dict[str, Any]], outcomes: list[DrawOutcome]) -> bool:
    """Grow the back-off where a scenario fails a hard goal; True when something changed."""
    changed = False
    for lname in spec.loop_names():
        goals = spec.loop(lname).goals
        for key, (metric, kind) in _GOALS.items():
            limit = getattr(goals, key, None)
            if limit is None:
                continue
            vals = [o.metrics.get(lname, {}).get(metric, math.nan) for o in outcomes if o.error is None]
            vals = [v for v in vals if math.isfinite(v)]
            if not vals:
                continue
            b = backoff.setdefault(lname, {})
            if kind == "min":
                short = float(limit) - min(vals)
                if short > 0:
                    b[key] = b.get(key, 0.0) + BACKOFF_FACTOR * short + 1e-3
                    changed = True
            else:
                lo, hi = limit.bounds()
                cur_lo, cur_hi = b.get(key, (lo, hi))
                up, down = max(vals) / hi, min(vals) / lo
                if up <= 1 and down >= 1:
                    continue
                if up > 1:
                    cur_hi = cur_hi / up ** BACKOFF_FACTOR
                if down < 1:
                    cur_lo = cur_lo / down ** BACKOFF_FACTOR
                changed = True
                if cur_lo >= cur_hi:
                    raise TuningError(f"{lname}: the UGF range {lo:g}-{hi:g} Hz is narrower than the UGF spread "
                                      f"over the scenarios ({min(vals):g}-{max(vals):g} Hz): no robust design "
                                      "meets it")
                b[key] = (cur_lo, cur_hi)
        if not backoff.get(lname):
            backoff.pop(lname, None)
    return changed


def _evaluate_all(job: Job, indices: list[int], engine: str, workers: int | None, scheduler: str | None
                  ) -> list[DrawOutcome]:
    res, _ = run_draws(job, indices, engine=engine, workers=workers, scheduler=scheduler, progress=False)
    return [res[i] for i in indices]


def _failed(outcomes: list[DrawOutcome]) -> dict[str, int]:
    out: dict[str, int] = {}
    for o in outcomes:
        for g in o.failed:
            out[g] = out.get(g, 0) + 1
    return dict(sorted(out.items()))


def robust_tune(spec: Spec, *, engine: str = "dask", workers: int | None = None, scheduler: str | None = None,
                uncertainty: Uncertainty | None = None, verify_samples: int | None = None,
                **tune_kwargs: Any) -> RobustTuneResult:
    """Tune ``spec`` robustly over the scenarios of ``spec.tuning.robust`` (see module docstring).

    Parameters
    ----------
    spec : Spec
        With ``tuning.robust`` and some uncertain plant blocks or matrices.
    engine, workers, scheduler :
        Where the scenario analyses and the verification draws run
        (:func:`nestdesign.robust.engine.run_draws`); one local cluster serves the whole call.
    uncertainty : Uncertainty, optional
        Prebuilt (default: :func:`build_uncertainty` of the spec).
    verify_samples : int, optional
        Fresh draws of the yield verification (default ``tuning.robust.verify_samples``).
    **tune_kwargs :
        Passed to :func:`nestdesign.tuning.tune` (``starts``, ``seed``, ``raw``, ...).

    Returns
    -------
    RobustTuneResult
    """
    inspect.signature(tune).bind(spec, **tune_kwargs)  # a misspelt keyword fails here, not after a solve
    t0 = time.perf_counter()
    rb = spec.tuning.robust
    if rb is None:
        raise TuningError(f"{spec.source_path or 'spec'}: tuning.robust: missing (e.g. {{samples: 16, yield: 0.95}})")
    unc = uncertainty if uncertainty is not None else build_uncertainty(spec)
    if unc.empty:
        raise TuningError(f"{spec.source_path or 'spec'}: tuning.robust needs uncertain plants or matrices "
                          "(uncertainty: fit, ranges or measurements on a model block)")
    n_verify = int(verify_samples or rb.verify_samples)
    grid, _ = envelope_grids(spec)
    base = _tightened(spec, {})
    tune_s = 0.0
    with local_scheduler(engine, workers, scheduler) as (eng, address):
        t = time.perf_counter()
        nominal = tune(base, **tune_kwargs)
        tune_s += time.perf_counter() - t
        if nominal.status != "met":
            raise TuningError(f"{spec.source_path or 'spec'}: the nominal design does not meet its goals "
                              f"({nominal.status}); robust tuning starts from a nominal design that does")
        if rb.source == "measurements":
            sets = unc.scenarios_over_measurements()
            if len(sets) < 2:
                raise TuningError(f"{spec.source_path or 'spec'}: tuning.robust.source: measurements needs "
                                  "measurements: [...] on a model block")

            def scenarios(params: Mapping[str, float]) -> list[DrawOutcome]:
                job = Job(spec, unc, rb.seed, dict(params), {})
                return [evaluate(job, ps) for ps in sets]
        else:
            def scenarios(params: Mapping[str, float]) -> list[DrawOutcome]:
                job = Job(spec, unc, rb.seed, dict(params), {})
                return _evaluate_all(job, list(range(rb.samples)), eng, workers, address)

        backoff: dict[str, dict[str, Any]] = {}
        design, outs, rounds = nominal, scenarios(nominal.params), 0
        while not all(o.hard_goals_met for o in outs) and rounds < MAX_ROUNDS:
            if not _update_backoff(spec, backoff, outs):
                break  # failures that back-off of the margins cannot address (stability, bounds)
            rounds += 1
            t = time.perf_counter()
            design = tune(_tightened(spec, backoff), **tune_kwargs)
            tune_s += time.perf_counter() - t
            outs = scenarios(design.params)
        met = all(o.hard_goals_met for o in outs)
        vseed = rb.seed + 1
        fresh = list(range(n_verify))
        ver_nom = _evaluate_all(Job(spec, unc, vseed, dict(nominal.params), grid), fresh, eng, workers, address)
        ver_rob = ver_nom if design is nominal else _evaluate_all(
            Job(spec, unc, vseed, dict(design.params), grid), fresh, eng, workers, address)
    yn = yield_interval(sum(o.hard_goals_met for o in ver_nom), n_verify)
    yr = yield_interval(sum(o.hard_goals_met for o in ver_rob), n_verify)
    return RobustTuneResult(nominal, design, rounds, len(outs), rb.source, met,
                            {k: {g: (list(v) if isinstance(v, tuple) else v) for g, v in b.items()}
                             for k, b in backoff.items()},
                            yn, yr, rb.yield_, n_verify, vseed, time.perf_counter() - t0, tune_s,
                            _failed(ver_nom), _failed(ver_rob))
