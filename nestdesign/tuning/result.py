"""Result objects of the tuner: :class:`TuningResult` and its parts."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

__all__ = ["TuningResult", "GoalResult", "StartRecord", "Diagnosis", "SolverStats", "STATUSES"]

#: ``met``: every hard goal verified; ``best_effort``: some hard goal not met, the design minimises the
#: worst violation; ``infeasible``: a diagnosis proves goals incompatible (or no stable design found)
STATUSES = ("met", "best_effort", "infeasible")


def _clean(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if hasattr(x, "item") and not isinstance(x, (str, bytes)):
        try:
            return _clean(x.item())
        except (ValueError, AttributeError):
            return x
    return x


@dataclass(frozen=True)
class GoalResult:
    """One verified goal: value, limit, normalised value (``<= 1`` met), slack ``1 - normalized``."""

    loop: str
    goal: str
    value: Any
    limit: Any
    normalized: float
    slack: float
    met: bool
    hard: bool
    active: bool
    note: str = ""  # what a violation consists of when the value alone does not say (extra crossovers)


@dataclass
class SolverStats:
    """Totals over every local solve of a tuning run (``solver`` in ``design.json``).

    ``socp_solves`` counts the convex backend's SOCPs (None when it did not run); ``statuses``
    counts the solvers' return statuses (IPOPT's ``Solve_Succeeded``, ...).
    """

    backend: str
    build_s: float = 0.0
    solve_s: float = 0.0
    iterations: int = 0
    constraints: int = 0
    statuses: dict[str, int] = field(default_factory=dict)
    socp_solves: int | None = None

    def record(self, status: str, *, iterations: int, wall_s: float, socp_solves: int | None = None) -> None:
        """Add one local solve."""
        self.iterations += int(iterations)
        self.solve_s += float(wall_s)
        self.statuses[status] = self.statuses.get(status, 0) + 1
        if socp_solves is not None:
            self.socp_solves = (self.socp_solves or 0) + int(socp_solves)

    def to_dict(self) -> dict[str, Any]:
        """JSON form (the keys design.json has always had; ``socp_solves`` only when counted)."""
        out = {"backend": self.backend, "build_s": self.build_s, "solve_s": self.solve_s,
               "iterations": self.iterations, "constraints": self.constraints, "statuses": dict(self.statuses)}
        if self.socp_solves is not None:
            out["socp_solves"] = self.socp_solves
        return out


@dataclass(frozen=True)
class StartRecord:
    """One local solve of the multi-start search."""

    group: str
    start: int
    stage: str
    solver_status: str
    success: bool
    objective: float | None
    iterations: int
    wall_s: float
    verified: bool | None
    worst_violation: float | None
    params: dict[str, float]


@dataclass(frozen=True)
class Diagnosis:
    """Why a spec could not be met: the binding goals and reasons where one can be computed."""

    binding: tuple[str, ...]
    reasons: tuple[str, ...]
    proven: bool

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form."""
        return _clean(asdict(self))


@dataclass
class TuningResult:
    """Outcome of :func:`nestdesign.tune.tune`.

    Attributes
    ----------
    status : {"met", "best_effort", "infeasible"}
    params : dict
        Every tunable parameter by dotted key (``h.dws.gain.k``), physical units.
    goals : list of GoalResult
        Verified goals of every loop (and the pointing mask when it is a goal).
    active_goals : list of str
        ``loop:goal`` of the verified goals within 2 % of their limit.
    objective : dict
        ``type``, ``value`` (geometric-mean low-band |L|, or rms in rad / m), ``sense``,
        ``band_hz``.
    history : list of StartRecord
        Every local solve (group, start, stage).
    solver : SolverStats
        Backend name, totals (iterations, build and solve time, constraints), solver statuses.
    wall_s : float
    seed : int
    starts : int
    backend : str
    diagnosis : Diagnosis or None
    analysis : object
        The verification (:class:`nestdesign.tune.verify.Verification`), not serialised.
    """

    status: str
    params: dict[str, float]
    goals: list[GoalResult]
    active_goals: list[str]
    objective: dict[str, Any]
    history: list[StartRecord]
    solver: SolverStats
    wall_s: float
    seed: int
    starts: int
    backend: str
    diagnosis: Diagnosis | None = None
    warnings: list[str] = field(default_factory=list)
    analysis: Any = field(default=None, repr=False, compare=False)

    @property
    def met(self) -> bool:
        """True when every hard goal is verified met."""
        return self.status == "met"

    def goal(self, loop: str, goal: str) -> GoalResult:
        """The verified goal ``goal`` of ``loop``."""
        for g in self.goals:
            if g.loop == loop and g.goal == goal:
                return g
        raise KeyError(f"{loop}:{goal}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form (without the analysis object)."""
        return _clean({
            "status": self.status,
            "params": dict(self.params),
            "goals": [asdict(g) for g in self.goals],
            "active_goals": list(self.active_goals),
            "objective": dict(self.objective),
            "history": [asdict(h) for h in self.history],
            "solver": self.solver.to_dict(),
            "wall_s": self.wall_s,
            "seed": self.seed,
            "starts": self.starts,
            "backend": self.backend,
            "diagnosis": None if self.diagnosis is None else self.diagnosis.to_dict(),
            "warnings": list(self.warnings),
        })
