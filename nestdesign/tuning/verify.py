"""Independent re-check of a tuned design with :mod:`nestdesign.analysis`.

The optimiser's own constraints are evaluated on its (coarser) tuning grids and with smooth
surrogates (crossover variable, GM wedge).  A goal is reported met only when this verification
confirms it: the analysis evaluates every loop on its fine grid to the Nyquist frequency, in the
sampled-data view, with refined crossings and the Nyquist stability count (closed-loop poles
where the loop is rational), on the fitted models and on the raw data when present.
"""

from __future__ import annotations

import warnings
from collections import OrderedDict
from dataclasses import dataclass, field, replace
from typing import Any, Mapping, Sequence

import numpy as np

from nestdesign.analysis.core import LoopAnalysis, PointingBudget, analyze_loop, pointing_budget
from nestdesign.analysis.loops import NestedSystem
from nestdesign.analysis.params import tunable_parameters
from nestdesign.analysis.requirements import GoalCheck, GoalId, check_goals
from nestdesign.errors import AnalysisError
from nestdesign.spec.schema import Spec

__all__ = ["Verification", "verify_design", "cached_system", "clear_cache", "ACTIVE_TOL"]

#: a verified goal whose normalised value is within this of 1 counts as active (binding)
ACTIVE_TOL = 0.02


@dataclass
class Verification:
    """Verified goals of some loops of a design."""

    loops: dict[str, LoopAnalysis]
    pointing: dict[str, PointingBudget]
    goals: dict[str, list[GoalCheck]]
    errors: dict[str, str] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    @property
    def hard_met(self) -> bool:
        """Every hard goal (and stability) of every verified loop confirmed."""
        return not self.errors and all(g.met for gs in self.goals.values() for g in gs if g.hard)

    @property
    def all_met(self) -> bool:
        """Every goal, hard and soft, confirmed."""
        return not self.errors and all(g.met for gs in self.goals.values() for g in gs)

    def failing(self, hard_only: bool = True) -> list[tuple[str, GoalCheck]]:
        """``(loop, goal)`` pairs not met."""
        return [(k, g) for k, gs in self.goals.items() for g in gs if not g.met and (g.hard or not hard_only)]

    def worst_violation(self) -> float:
        """Largest normalised hard-goal value (``inf`` when unstable or not analysable)."""
        if self.errors:
            return float("inf")
        vals = [g.normalized for gs in self.goals.values() for g in gs if g.hard]
        return float(max(vals)) if vals else 0.0


class _CachedSystem(NestedSystem):
    """A :class:`NestedSystem` that also keeps the loop analyses made at its (fixed) parameters.

    Pure memoisation (compensators are cached by :class:`NestedSystem` itself): stages and the
    verification share one system per parameter vector, so reuse never changes results.
    """

    def __post_init__(self) -> None:
        super().__post_init__()
        self.analyses: dict[tuple[str, bool], LoopAnalysis] = {}  # analyze_loop results at these params


_SYSTEMS: "OrderedDict[tuple, _CachedSystem]" = OrderedDict()
_MAX_SYSTEMS = 8


def clear_cache() -> None:
    """Forget every memoised system (e.g. to time a cold tuning run)."""
    _SYSTEMS.clear()


def cached_system(spec: Spec, params: Mapping[str, float]) -> NestedSystem:
    """A (memoised) system of ``spec`` at ``params``: stages and the verification share it.

    Keyed by the spec object and the complete parameter values, so reuse never changes results.
    """
    full = {t.key: float(params.get(t.key, t.value)) for t in tunable_parameters(spec)}
    key = (id(spec), spec.resolved_sha256, tuple(sorted(full.items())))
    hit = _SYSTEMS.get(key)
    if hit is not None and hit.spec is spec:
        _SYSTEMS.move_to_end(key)
        return hit
    sys_ = _CachedSystem(spec, full)
    donor = next((s for s in reversed(_SYSTEMS.values()) if s.spec is spec), None)
    if donor is not None:
        sys_.adopt_files(donor)
    _SYSTEMS[key] = sys_
    while len(_SYSTEMS) > _MAX_SYSTEMS:
        _SYSTEMS.popitem(last=False)
    return sys_


def _in_band(b: Any, f: np.ndarray) -> bool:
    return bool((b.f_hz is not None and f[0] <= b.f_hz <= f[-1])
                or (b.band_hz is not None and np.any((f >= b.band_hz[0]) & (f <= b.band_hz[1]))))


def _raw_goals(system: NestedSystem, lname: str, la: LoopAnalysis) -> list[GoalCheck]:
    """The loop's goals on its raw measured data (``<goal>@raw``) when the designated view is a model.

    Stability is left to the model view (a measured grid rarely reaches the Nyquist frequency);
    ``s_bounds`` / ``l_bounds`` outside the measured band are skipped.
    """
    if la.margins_raw is None or la.view == "raw" or la.raw_L is None:
        return []
    goals = system.spec.loop(lname).goals
    f = la.raw_f_hz
    kept = {k: [i for i, b in enumerate(getattr(goals, k)) if _in_band(b, f)] for k in ("s_bounds", "l_bounds")}
    sub = goals.model_copy(update={k: tuple(getattr(goals, k)[i] for i in v) for k, v in kept.items()})
    checks = check_goals(sub, la.margins_raw, f, 1.0 / (1.0 + la.raw_L), L=la.raw_L)
    out = []
    for g in checks:
        if g.id.name == "stable":
            continue
        gid = GoalId(g.id.name, kept[g.id.name][g.id.index] if g.id.name in kept else g.id.index, "raw")
        out.append(replace(g, id=gid))
    return out


def _pointing_goal(pb: PointingBudget) -> GoalCheck:
    norm = float(10 ** (-pb.worst_margin_db / 20.0))
    return GoalCheck(GoalId("pointing_mask"), pb.worst_margin_db, 0.0, norm, norm <= 1.0, True)


def verify_design(spec: Spec, params: Mapping[str, float], loops: Sequence[str] | None = None, *,
                  raw: bool = True) -> Verification:
    """Analyse ``loops`` (default all) of ``spec`` at ``params`` and collect their goals.

    Parameters
    ----------
    spec : Spec
    params : mapping
        Dotted parameter values (every tunable; missing ones take the spec's start values).
    loops : sequence of str, optional
        Loops to verify.  The pointing mask (when ``requirements.pointing.goal``) is verified for
        every axis one of these loops belongs to.
    raw : bool
        Also analyse raw measured data where the spec has it.
    """
    system = cached_system(spec, params)
    names = list(spec.loop_names() if loops is None else loops)
    out_loops: dict[str, LoopAnalysis] = {}
    goals: dict[str, list[GoalCheck]] = {}
    errors: dict[str, str] = {}
    warn: list[str] = []
    for lname in names:
        la = getattr(system, "analyses", {}).get((lname, raw))
        if la is None:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                try:
                    la = analyze_loop(system, lname, raw=raw)
                except (AnalysisError, np.linalg.LinAlgError, ValueError, ZeroDivisionError) as exc:
                    errors[lname] = str(exc)
                    continue
            la.warnings.extend(str(w.message) for w in caught if str(w.message) not in la.warnings)
            if hasattr(system, "analyses"):
                system.analyses[(lname, raw)] = la
        warn.extend(la.warnings)
        out_loops[lname] = la
        goals[lname] = list(la.goals) + _raw_goals(system, lname, la)
    pointing: dict[str, PointingBudget] = {}
    req = spec.requirements.pointing
    if req is not None:
        for axis in dict.fromkeys(n.partition(".")[0] for n in names):
            try:
                pb = pointing_budget(system, axis)
            except (AnalysisError, ValueError) as exc:
                errors[f"{axis}:pointing"] = str(exc)
                continue
            if pb is not None:
                pointing[axis] = pb
                if req.goal:
                    goals.setdefault(f"{axis}:pointing", []).append(_pointing_goal(pb))
    return Verification(out_loops, pointing, goals, errors, warn)
