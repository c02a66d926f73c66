"""Independent re-check of a tuned design with :mod:`nestdesign.analysis`.

The optimiser's own constraints are evaluated on its (coarser) tuning grids and with smooth
surrogates (crossover variable, GM wedge).  A goal is reported met only when this verification
confirms it: the analysis evaluates every loop on its fine grid to the Nyquist frequency, in the
sampled-data view, with refined crossings and the Nyquist stability count (closed-loop poles
where the loop is rational), on the fitted models and on the raw data when present.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from ..analysis import LoopAnalysis, PointingBudget, analyze_loop, pointing_budget
from ..errors import AnalysisError
from ..loops import NestedSystem
from ..requirements import GoalCheck
from ..spec import Spec

__all__ = ["Verification", "verify_design", "ACTIVE_TOL"]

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


def _pointing_goal(pb: PointingBudget) -> GoalCheck:
    norm = float(10 ** (-pb.worst_margin_db / 20.0))
    return GoalCheck("pointing_mask", pb.worst_margin_db, 0.0, norm, norm <= 1.0, True)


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
    system = NestedSystem(spec, dict(params))
    names = list(spec.loop_names() if loops is None else loops)
    out_loops: dict[str, LoopAnalysis] = {}
    goals: dict[str, list[GoalCheck]] = {}
    errors: dict[str, str] = {}
    warn: list[str] = []
    for lname in names:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                la = analyze_loop(system, lname, raw=raw)
            except (AnalysisError, np.linalg.LinAlgError, ValueError, ZeroDivisionError) as exc:
                errors[lname] = str(exc)
                continue
        la.warnings.extend(str(w.message) for w in caught if str(w.message) not in la.warnings)
        warn.extend(la.warnings)
        out_loops[lname] = la
        goals[lname] = list(la.goals)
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
