"""Robust tuning: a design that meets every hard goal on every scenario it was tuned for.

``tuning.robust: {samples: M, yield: 0.95}`` (see :mod:`nestdesign.spec.uncertainty`):

1. tune the nominal spec (:func:`nestdesign.tuning.tune`);
2. analyse the design on its nominal plants and on ``M`` scenario plant sets (draws ``0..M-1`` of
   seed ``robust.seed``, or, with ``source: measurements``, one plant set per listed sweep);
3. margin back-off: per hard goal, the scenarios' departures from the design's own nominal value
   (``delta = nominal - scenario`` for a PM/GM/modulus limit, ``log(ugf / ugf_nominal)`` for a UGF
   range) give the shortfall to guard against, the larger of the worst departure seen and a
   one-sided normal prediction bound ``mean + t_{q, M-1} sqrt(1 + 1/M) sd`` at the per-goal
   quantile ``q = 1 - (1 - aim) / k`` (``k`` goals at risk, ``aim = 1 - (1 - yield) / 2``, half the
   allowed failures kept for the verification's own sampling spread); a goal whose nominal value
   is closer to its limit than that is tightened by ``BACKOFF_FACTOR`` x the gap and the nominal
   spec re-tuned with the tightened goals, warm-started from the previous design
   (``retune_starts`` local solves; the spec's ``starts`` when that fails);
4. scenario augmentation: a design that meets every scenario is analysed on ``augment`` fresh
   draws (seed ``robust.seed + 2``, a new block of indices each time); when their yield is below
   the aim, the failed draws join the scenarios (their departures count in the worst case, not in
   the normal bound) and step 3 repeats; at most ``MAX_ROUNDS`` re-tunes;
5. verify both designs, nominal and robust, by the Monte-Carlo yield on ``verify_samples`` fresh
   draws (seed ``robust.seed + 1``, used by nothing else), with its binomial interval.

The tuner itself is unchanged (a scenario-constrained problem solved by back-off, not a new
solver): the tightened goals are an ordinary spec, so verification, repairs and raw-data checks
all apply.
"""

from __future__ import annotations

import inspect
import math
import time
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np
from scipy.stats import t as student_t

from nestdesign.analysis.params import block_labels, param_key, tunable_parameters
from nestdesign.errors import TuningError
from nestdesign.robust.engine import local_scheduler, run_draws
from nestdesign.robust.evaluate import DrawOutcome, Job, evaluate
from nestdesign.robust.stats import yield_interval
from nestdesign.robust.uncertainty import Uncertainty, build_uncertainty
from nestdesign.spec.load import load_spec_dict
from nestdesign.spec.schema import Spec
from nestdesign.tuning.core import tune
from nestdesign.tuning.result import TuningResult

__all__ = ["RobustTuneResult", "robust_tune", "MAX_ROUNDS", "BACKOFF_FACTOR", "prediction_shortfall"]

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
    augmented: int = 0
    augment_yield: dict[str, Any] | None = None
    design_s: float = 0.0
    verify_s: float = 0.0
    history: list[dict[str, Any]] = field(default_factory=list)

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
            "augmented_scenarios": self.augmented, "augment_yield": self.augment_yield,
            "backoff": self.backoff, "target_yield": self.target_yield, "history": self.history,
            "verification": {"samples": self.verify_samples, "seed": self.verify_seed,
                             "nominal": {"yield": self.yield_nominal, "failed_goals": self.failed_nominal,
                                         "params": self.nominal.params},
                             "robust": {"yield": self.yield_robust, "failed_goals": self.failed_robust,
                                        "params": self.robust.params}},
            "wall_s": self.wall_s, "tune_s": self.tune_s, "design_s": self.design_s, "verify_s": self.verify_s,
        }


def _tightened(spec: Spec, backoff: Mapping[str, Mapping[str, Any]],
               start: Mapping[str, float] | None = None) -> Spec:
    """The spec with each loop's goals tightened by ``backoff``, no ``tuning.robust``, and (with
    ``start``) every tunable parameter starting from ``start`` (clipped into its bounds)."""
    d = spec.to_yaml_dict()
    d["tuning"].pop("robust", None)
    if start:
        tun = {t.key: t for t in tunable_parameters(spec)}
        for lname in spec.loop_names():
            a, _, n = lname.partition(".")
            blocks = d["axes"][a][n].get("compensator", [])
            for label, bd in zip(block_labels(spec.loop(lname).compensator), blocks, strict=True):
                for pname, v in bd.items():
                    key = param_key(lname, label, pname)
                    if isinstance(v, dict) and key in start and key in tun:
                        v["value"] = float(np.clip(start[key], tun[key].lower, tun[key].upper))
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


def prediction_shortfall(unbiased: list[float], extra: list[float], q: float) -> float:
    """The departure to guard against: the larger of the worst one seen (``unbiased`` and ``extra``)
    and the one-sided normal prediction bound of one more draw at probability ``q`` from the
    unbiased sample, ``mean + t_{q, n-1} sqrt(1 + 1/n) sd`` (n >= 3); never below 0.

    Parameters
    ----------
    unbiased : list of float
        Departures on the scenario draws (a random sample).
    extra : list of float
        Departures on added failed draws (a selected tail: worst case only).
    q : float
        Probability that one more draw departs by less.
    """
    seen = unbiased + extra
    worst = max(seen) if seen else 0.0
    x = np.asarray(unbiased, dtype=float)
    bound = -math.inf
    if x.size >= 3:
        bound = float(x.mean() + student_t.ppf(q, x.size - 1) * math.sqrt(1.0 + 1.0 / x.size) * x.std(ddof=1))
    return max(worst, bound, 0.0)


def _metric(o: DrawOutcome, lname: str, metric: str) -> float:
    v = o.metrics.get(lname, {}).get(metric, math.nan) if o.error is None else math.nan
    return float(v) if v is not None and math.isfinite(v) else math.nan


def _departures(nom: DrawOutcome, outs: list[DrawOutcome], lname: str, metric: str, sign: float,
                log: bool) -> list[float]:
    """Per scenario, how much worse than the design's nominal value (``sign`` picks the side)."""
    v0 = _metric(nom, lname, metric)
    out = []
    for o in outs:
        v = _metric(o, lname, metric)
        if math.isfinite(v) and math.isfinite(v0) and (not log or (v > 0 and v0 > 0)):
            out.append(sign * (math.log(v / v0) if log else v0 - v))
    return out


def _update_backoff(spec: Spec, backoff: dict[str, dict[str, Any]], nom: DrawOutcome,
                    unbiased: list[DrawOutcome], extra: list[DrawOutcome], aim: float) -> bool:
    """Grow the back-off of every goal whose nominal value is closer to its limit than the
    shortfall to guard against (module docstring, step 3); True when something changed."""
    risks: list[tuple[str, str, str, float]] = []  # (loop, key, side, gap)
    for _ in range(2):  # pass 1 counts the goals at risk (k), pass 2 sizes them with q(k)
        k = max(len(risks), 1)
        q = 1.0 - (1.0 - aim) / k
        risks = []
        for lname in spec.loop_names():
            goals = spec.loop(lname).goals
            for key, (metric, kind) in _GOALS.items():
                limit = getattr(goals, key, None)
                v0 = _metric(nom, lname, metric)
                if limit is None or not math.isfinite(v0):
                    continue
                if kind == "min":
                    need = prediction_shortfall(_departures(nom, unbiased, lname, metric, 1.0, False),
                                                _departures(nom, extra, lname, metric, 1.0, False), q)
                    gap = float(limit) + need - v0
                    if gap > 0:
                        risks.append((lname, key, "min", gap))
                    continue
                lo, hi = limit.bounds()
                for side, sign, bound in (("hi", 1.0, hi), ("lo", -1.0, lo)):
                    if not (math.isfinite(bound) and bound > 0):
                        continue
                    need = prediction_shortfall(_departures(nom, unbiased, lname, metric, sign, True),
                                                _departures(nom, extra, lname, metric, sign, True), q)
                    gap = sign * math.log(v0 / bound) + need
                    if gap > 0:
                        risks.append((lname, key, side, gap))
    for lname, key, side, gap in risks:
        b = backoff.setdefault(lname, {})
        if side == "min":
            b[key] = b.get(key, 0.0) + BACKOFF_FACTOR * gap + 1e-6
            continue
        lo, hi = spec.loop(lname).goals.ugf_hz.bounds()
        cur_lo, cur_hi = b.get(key, (lo, hi))
        if side == "hi":
            cur_hi = cur_hi * math.exp(-BACKOFF_FACTOR * gap)
        else:
            cur_lo = cur_lo * math.exp(BACKOFF_FACTOR * gap)
        if cur_lo >= cur_hi:
            raise TuningError(f"{lname}: the UGF range {lo:g}-{hi:g} Hz is narrower than the UGF spread over "
                              "the scenarios: no robust design meets it")
        b[key] = (cur_lo, cur_hi)
    return bool(risks)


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


def _yield(outcomes: list[DrawOutcome]) -> dict[str, Any]:
    return yield_interval(sum(o.hard_goals_met for o in outcomes), len(outcomes))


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
    aim = 1.0 - (1.0 - rb.yield_) / 2.0
    aug_seed, vseed = rb.seed + 2, rb.seed + 1
    tune_s = 0.0
    history: list[dict[str, Any]] = []
    with local_scheduler(engine, workers, scheduler) as (eng, address):

        def run_tune(s: Spec, warm: bool) -> TuningResult:
            nonlocal tune_s
            t = time.perf_counter()
            kw = dict(tune_kwargs)
            if warm:
                kw["starts"] = rb.retune_starts
            r = tune(s, **kw)
            if warm and r.status != "met" and rb.retune_starts < int(tune_kwargs.get("starts") or s.tuning.starts):
                r = tune(s, **tune_kwargs)  # the warm start missed: the spec's own multistart
            tune_s += time.perf_counter() - t
            return r

        def draws(params: Mapping[str, float], seed: int, indices: list[int]) -> list[DrawOutcome]:
            return _evaluate_all(Job(spec, unc, seed, dict(params), {}), indices, eng, workers, address)

        nominal = run_tune(_tightened(spec, {}), False)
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
                return draws(params, rb.seed, list(range(rb.samples)))

        def nominal_outcome(params: Mapping[str, float]) -> DrawOutcome:
            return evaluate(Job(spec, unc, rb.seed, dict(params), {}), unc.nominal())

        backoff: dict[str, dict[str, Any]] = {}
        extra_idx: list[int] = []  # failed augmentation draws (seed aug_seed) kept as scenarios
        aug_next, aug_y = 0, None
        design, rounds = nominal, 0
        while True:
            outs = scenarios(design.params)
            extra = draws(design.params, aug_seed, extra_idx) if extra_idx else []
            met = all(o.hard_goals_met for o in outs + extra)
            step: dict[str, Any] = {"round": rounds, "scenarios": len(outs) + len(extra),
                                    "scenarios_failed": sum(not o.hard_goals_met for o in outs + extra)}
            if met and rb.augment and rb.source == "draws":
                aug = draws(design.params, aug_seed, list(range(aug_next, aug_next + rb.augment)))
                aug_next += rb.augment
                aug_y = _yield(aug)
                step["augment_yield"] = aug_y
                if aug_y["value"] < aim:
                    met = False
                    extra_idx += [o.index for o in aug if not o.hard_goals_met]
                    extra += [o for o in aug if not o.hard_goals_met]
            history.append(step)
            if met or rounds >= MAX_ROUNDS:
                break
            if not _update_backoff(spec, backoff, nominal_outcome(design.params), outs, extra, aim):
                break  # failures that back-off of the margins cannot address (stability, pointing, bounds)
            rounds += 1
            design = run_tune(_tightened(spec, backoff, design.params), True)
        scen_met = all(o.hard_goals_met for o in outs + extra)
        design_s = time.perf_counter() - t0
        fresh = list(range(n_verify))
        ver_nom = draws(nominal.params, vseed, fresh)  # verdicts only: no envelopes
        ver_rob = ver_nom if design is nominal else draws(design.params, vseed, fresh)
    wall_s = time.perf_counter() - t0
    return RobustTuneResult(nominal, design, rounds, len(outs) + len(extra), rb.source, scen_met,
                            {k: {g: (list(v) if isinstance(v, tuple) else v) for g, v in b.items()}
                             for k, b in backoff.items()},
                            _yield(ver_nom), _yield(ver_rob), rb.yield_, n_verify, vseed,
                            wall_s, tune_s, _failed(ver_nom), _failed(ver_rob),
                            augmented=len(extra_idx), augment_yield=aug_y, design_s=design_s,
                            verify_s=wall_s - design_s, history=history)
