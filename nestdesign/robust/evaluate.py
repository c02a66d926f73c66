"""What one Monte-Carlo draw yields: the analysis of the drawn plant set, optionally a simulation.

:class:`Job` is everything a worker needs (shipped to each worker once); :func:`evaluate_batch`
maps a list of draw indices to :class:`DrawOutcome` objects.  An outcome depends on
``(job, index)`` only.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from nestdesign.analysis.core import AnalysisResult, analyze
from nestdesign.analysis.requirements import check_goals
from nestdesign.analysis.loops import NestedSystem
from nestdesign.errors import AnalysisError, NestDesignError
from nestdesign.robust.uncertainty import SIM_STREAM, PlantSet, Uncertainty, draw_seed
from nestdesign.sim.core import simulate
from nestdesign.sim.from_spec import configs_from_spec, jitter_from_spec, ttl_from_spec
from nestdesign.spec.schema import Spec

__all__ = ["Job", "DrawOutcome", "LOOP_METRICS", "POINTING_METRICS", "SIM_METRICS", "evaluate", "evaluate_batch",
           "metrics_of"]

#: per-loop metrics of every draw (margins' attribute names)
LOOP_METRICS = ("ugf_hz", "phase_margin_deg", "gain_margin_db", "modulus_margin", "disk_margin", "delay_margin_s",
                "stable")
#: per-axis pointing-budget metrics
POINTING_METRICS = ("worst_margin_db", "rms_rad")
#: a drawn matrix times the nominal decoupling is I + E with |E| ~ the fit's sigma (~1e-4): below
#: this relative off-diagonal size the stage stays per axis (error ~ |E|^2 in the own-axis loop)
COUPLING_TOL = 1e-3
#: per-axis simulation metrics (nested configuration)
SIM_METRICS = ("pointing_std_nested_rad", "saa_peak_rad")


@dataclass(frozen=True, eq=False)
class Job:
    """A Monte-Carlo run's fixed inputs.

    Attributes
    ----------
    spec : Spec
    uncertainty : Uncertainty
    seed : int
    params : mapping
        Compensator parameter values (a tuned design), by dotted key.
    envelope_hz : mapping
        Per loop, the frequencies at which each draw's open loop is kept (for envelopes).
    simulate_s : float or None
        Length of the per-draw time-domain simulation (None: analysis only).
    """

    spec: Spec
    uncertainty: Uncertainty
    seed: int
    params: Mapping[str, float] = field(default_factory=dict)
    envelope_hz: Mapping[str, NDArray] = field(default_factory=dict)
    simulate_s: float | None = None

    @cached_property
    def system(self) -> NestedSystem:
        """The nominal system at the job's parameters, built once per process: every draw is a
        :meth:`~nestdesign.analysis.loops.NestedSystem.sibling` of it (same controllers, nominal
        files loaded once); not shipped to workers."""
        return NestedSystem(self.spec, dict(self.params), coupling_tol=COUPLING_TOL)

    def __getstate__(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if k != "system"}


@dataclass
class DrawOutcome:
    """One draw's figures.

    ``metrics`` maps ``loop -> metric -> value`` (NaN where undefined), pointing budgets under
    ``pointing.<axis>`` and simulation figures under ``simulation.<axis>``; ``hard_goals_met`` is
    False when any hard goal failed or the analysis itself failed (``error``); ``failed`` names
    the failed goals; ``L`` holds each loop's open loop on the job's envelope grid (complex64),
    ``asd`` each axis's total pointing-error ASD on the budget grid (float32).
    """

    index: int | None
    metrics: dict[str, dict[str, float]]
    hard_goals_met: bool
    failed: list[str]
    L: dict[str, NDArray]
    asd: dict[str, NDArray]
    parameters: dict[str, Any]
    seconds: float
    error: str | None = None


def _num(x: Any) -> float:
    if x is None:
        return math.nan
    if isinstance(x, bool):
        return 1.0 if x else 0.0
    return float(x)


def metrics_of(result: AnalysisResult, spec: Spec | None = None, raw_loops: Sequence[str] = ()
               ) -> tuple[dict[str, dict[str, float]], list[str]]:
    """Per-loop and per-axis figures of an analysis and the names of failed hard goals.

    Loops in ``raw_loops`` (goals from ``spec``) are judged on their raw-data view (margins and
    goals of the measured open loop: a raw sweep stands in for one of their blocks); the others on
    their designated view.
    """
    out: dict[str, dict[str, float]] = {}
    failed: list[str] = []
    for lname, la in result.loops.items():
        margins, goals = la.margins, la.goals
        if lname in raw_loops:
            if la.margins_raw is None:
                raise AnalysisError(f"{lname}: a raw sweep stands in for one of its blocks but the loop has no "
                                    "raw-data view")
            margins = la.margins_raw
            goals = check_goals(spec.loop(lname).goals, margins, la.raw_f_hz, 1.0 / (1.0 + la.raw_L),
                                L=la.raw_L)
        out[lname] = {k: _num(getattr(margins, k)) for k in LOOP_METRICS}
        hard_met = all(g.met for g in goals if g.hard)
        out[lname]["hard_goals_met"] = 1.0 if hard_met else 0.0
        failed += [f"{lname}.{g.goal}" for g in goals if g.hard and not g.met]
    for axis, pb in result.pointing.items():
        out[f"pointing.{axis}"] = {k: _num(getattr(pb, k)) for k in POINTING_METRICS}
        if result.pointing_is_goal and not pb.meets_mask:
            failed.append(f"pointing.{axis}")
    return out, failed


def _raw_loops(spec: Spec, ps: PlantSet) -> list[str]:
    """Loops with a model block whose ``measurement`` a raw sweep of ``ps`` replaces."""
    if not ps.measurements:
        return []
    return [lname for lname in spec.loop_names()
            if any(b.block_type.model_path(b) is not None and b.block_type.raw_path(b) in ps.measurements
                   for b in spec.loop(lname).plant)]


def _simulate(job: Job, ps: PlantSet, system: NestedSystem) -> dict[str, dict[str, float]]:
    seed = int(draw_seed(job.seed, -1 if ps.index is None else ps.index, SIM_STREAM).generate_state(1)[0])
    cfgs = configs_from_spec(job.spec, system=system)
    res = simulate(cfgs, duration_s=job.simulate_s, config="nested", seed=seed, jitter=jitter_from_spec(job.spec),
                   ttl=ttl_from_spec(job.spec))
    return {f"simulation.{ax}": {k: _num(getattr(m, k)) for k in SIM_METRICS} for ax, m in res.metrics.items()}


def evaluate(job: Job, ps: PlantSet) -> DrawOutcome:
    """Analyse (and optionally simulate) one plant set."""
    t0 = time.perf_counter()
    L: dict[str, NDArray] = {}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a draw's suspect margins are counted, not printed
            system = job.system.sibling(ps.plants, ps.matrices, measurements=ps.measurements)
            raw_loops = _raw_loops(job.spec, ps)
            res = analyze(job.spec, system=system, raw=bool(raw_loops), continuous=False, fsm_only=False)
            metrics, failed = metrics_of(res, job.spec, raw_loops)
            asd = {a: pb.total.astype(np.float32) for a, pb in res.pointing.items()}
            for key, f in job.envelope_hz.items():  # "<loop>" and "<loop>@raw" (raw-data grid)
                lname = key.partition("@")[0]
                view = "sampled" if job.spec.loop(lname).fs_hz is not None else "continuous"
                L[key] = system.loop_response(lname, np.asarray(f), view=view).L.astype(np.complex64)
            if job.simulate_s:
                metrics.update(_simulate(job, ps, system))
    except (NestDesignError, np.linalg.LinAlgError, FloatingPointError, ValueError) as exc:
        return DrawOutcome(ps.index, {}, False, ["analysis"], {}, {}, ps.parameters, time.perf_counter() - t0,
                           error=f"{type(exc).__name__}: {exc}")
    return DrawOutcome(ps.index, metrics, not failed, failed, L, asd, ps.parameters, time.perf_counter() - t0)


def evaluate_batch(job: Job, indices: Sequence[int]) -> list[DrawOutcome]:
    """Draw and evaluate each index (the unit of work a worker runs)."""
    return [evaluate(job, job.uncertainty.draw(job.seed, int(i))) for i in indices]
