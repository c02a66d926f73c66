"""Loop analysis of a spec: margins on the model and on raw data, goals, pointing-error budget.

For every loop ``axis.loop`` of a spec:

* the **designated** margins are computed on the sampled-data view of the model (discrete controller
  at ``fs_hz`` with hold and computation delay; see :mod:`nestdesign.loops`) on a grid that is dense
  near resonances and crossovers and ends exactly at the loop's Nyquist frequency;
* the continuous view is analysed too (what the tuner optimises), and, where the loop's plant has
  measurement files, the **raw** view on the measured frequencies — reported side by side;
* goals are evaluated on the designated margins (:func:`nestdesign.requirements.check_goals`).

The pointing-error ASD budget propagates each requirement source through its closed-loop path
(``through: [S.dws, S.aocs]`` for attitude jitter, ``[T.dws]`` for DWS noise, ...), sums in quadrature,
compares with the mask ``level * NSF(f)`` on its band (worst margin in dB and where) and integrates
the band-limited rms of the paper's eq. (3).
"""

from __future__ import annotations

import math

import warnings
from dataclasses import dataclass, field
from datetime import datetime, timezone
from typing import Any, Mapping

import numpy as np
from numpy.typing import NDArray

from nestdesign._version import __version__
from nestdesign.analysis.budget import PointingBudget, fsm_only_budgets, pointing_budget
from nestdesign.analysis.loops import NestedSystem
from nestdesign.analysis.margins import Margins, compute_margins
from nestdesign.analysis.params import loop_key
from nestdesign.analysis.open_loop_poles import (
    integrators,
    open_loop_unstable_poles,
    rational_open_loop,
    sampled_loop_model,
)
from nestdesign.analysis.requirements import GoalCheck, check_goals
from nestdesign.analysis.sampled import margin_deltas
from nestdesign.analysis.stability_verdict import count_start_hz
from nestdesign.analysis.stage_stability import apply_stage_verdict, stage_verdict
from nestdesign.errors import AnalysisError, DiscretizationWarning, MarginWarning, error_context
from nestdesign.lti.grid import loop_grid
from nestdesign.spec.schema import Spec

__all__ = ["LoopAnalysis", "PointingBudget", "AnalysisResult", "analyze", "analyze_loop", "pointing_budget",
           "fsm_only_budgets",
           "Margins"]



ANALYSIS_SCHEMA = "nestdesign-analysis"
ANALYSIS_SCHEMA_VERSION = 1

#: model and raw-data margins that differ by more than this warn
RAW_MODEL_UGF_REL_TOL = 0.05
RAW_MODEL_PM_TOL_DEG = 5.0


@dataclass
class LoopAnalysis:
    """Analysis of one loop."""

    name: str
    fs_hz: float | None
    view: str
    margins: Margins
    margins_continuous: Margins | None
    margins_raw: Margins | None
    goals: list[GoalCheck]
    f_hz: NDArray
    L: NDArray
    L_continuous: NDArray | None = None
    raw_f_hz: NDArray | None = None
    raw_L: NDArray | None = None
    compensator: Any = None
    warnings: list[str] = field(default_factory=list)

    @property
    def goals_met(self) -> bool:
        """True when every goal (hard and soft) is met."""
        return all(g.met for g in self.goals)

    @property
    def hard_goals_met(self) -> bool:
        """True when every hard goal is met."""
        return all(g.met for g in self.goals if g.hard)

    def discretization(self) -> dict[str, Any] | None:
        """Sampled-data minus continuous-design margins (UGF relative, PM deg, GM dB), or None."""
        if self.margins_continuous is None or self.view != "sampled":
            return None

        d_ugf, d_pm, d_gm, msgs = margin_deltas(self.margins_continuous, self.margins)

        def fin(x: float) -> float | None:
            return float(x) if np.isfinite(x) else None

        return {"delta_ugf_rel": fin(d_ugf), "delta_pm_deg": fin(d_pm), "delta_gm_db": fin(d_gm),
                "exceeded": msgs}

    def to_dict(self) -> dict[str, Any]:
        """The ``analyze --json`` entry of this loop: designated margins at top level."""
        d = self.margins.to_dict()
        d.update(
            {
                "discretization": self.discretization(),
                "view": self.view,
                "fs_hz": self.fs_hz,
                "goals": [g.to_dict() for g in self.goals],
                "goals_met": self.goals_met,
                "continuous": None if self.margins_continuous is None else self.margins_continuous.to_dict(),
                "raw": None if self.margins_raw is None else self.margins_raw.to_dict(),
                "warnings": list(self.warnings),
            }
        )
        return d


@dataclass
class AnalysisResult:
    """Analysis of every loop of a spec plus the pointing budgets."""

    spec_name: str
    spec_sha256: str | None
    loops: dict[str, LoopAnalysis]
    pointing: dict[str, PointingBudget]
    params: dict[str, float]
    warnings: list[str]
    date: str
    pointing_is_goal: bool = False
    pointing_fsm_only: dict[str, PointingBudget] = field(default_factory=dict)

    def _pointing_dict(self, axis: str) -> dict[str, Any]:
        """The nested budget of ``axis``, with the FSM-only one and the gain between them."""
        d = self.pointing[axis].to_dict()
        fo = self.pointing_fsm_only.get(axis)
        d["fsm_only"] = None if fo is None else fo.to_dict()
        rn, rf = d.get("rms_rad"), None if fo is None else fo.rms_rad
        d["nested_vs_fsm_only_db"] = 20 * math.log10(rf / rn) if rn and rf else None
        return d

    @property
    def pointing_met(self) -> bool:
        """Every axis's pointing-error ASD below the mask on its band."""
        return all(pb.meets_mask for pb in self.pointing.values())

    @property
    def all_goals_met(self) -> bool:
        """Every loop goal met and (when the pointing requirement is a goal) the mask met."""
        ok = all(la.goals_met for la in self.loops.values())
        return ok and (self.pointing_met or not self.pointing_is_goal)

    def to_dict(self) -> dict[str, Any]:
        """The ``analyze --json`` document."""
        return {
            "schema": ANALYSIS_SCHEMA,
            "schema_version": ANALYSIS_SCHEMA_VERSION,
            "nestdesign_version": __version__,
            "date": self.date,
            "spec": {"name": self.spec_name, "sha256": self.spec_sha256},
            "params": dict(self.params),
            "loops": {k: v.to_dict() for k, v in self.loops.items()},
            "pointing": {k: self._pointing_dict(k) for k in self.pointing},
            "pointing_is_goal": self.pointing_is_goal,
            "pointing_met": self.pointing_met,
            "all_goals_met": self.all_goals_met,
            "warnings": list(self.warnings),
        }


_integrators = integrators  # kept for benchmarks/tune_bench.py


def unstable_closed_loop_count(m: Margins) -> int | None:
    """Closed-loop unstable poles implied by a verdict (None when ``P`` was unknown)."""
    if not m.open_loop_poles_known:
        return None
    if m.stable:
        return 0
    return max(int(m.open_loop_rhp_poles - (m.encirclements or 0)), 1)


def _inner_counter(system: NestedSystem):
    """``inner(name, view, source)``: closed-loop unstable poles of an inner loop (analysed on
    demand and remembered in ``system.closed_loop_unstable``)."""
    def inner(name: str, view: str, source: str) -> int | None:
        if system.spec.loop(name).fs_hz is None:
            view = "continuous"
        key = (name, view, source if system.has_model_view(name) is False else "model")
        if key not in system.closed_loop_unstable:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                analyze_loop(system, name, raw=source == "raw")
        return system.closed_loop_unstable.get(key)
    return inner


def _nudge_exact_zeros(f: NDArray, L_func) -> tuple[NDArray, NDArray]:
    """Evaluate ``L`` on ``f``, moving any point where ``L`` is exactly 0 (an ideal notch or a
    Tustin zero) by 1 ppm so the margin computation, which works on log |L|, sees a finite value."""
    L = L_func(f)
    bad = np.flatnonzero(L == 0)
    for _ in range(3):
        if bad.size == 0:
            break
        f = f.copy()
        f[bad] *= 1.0 - 1e-6
        L[bad] = L_func(f[bad])
        bad = bad[L[bad] == 0]
    return f, L


def loop_grid_for(system: NestedSystem, lname: str, points_per_decade: int = 200) -> NDArray:
    """The verification grid of a loop (dense near features; to Nyquist for sampled loops)."""
    loop = system.spec.loop(lname)
    f_min, f_max = system.loop_band(lname)
    feats: list = list(system.resonance_features(lname))
    if loop.goals.ugf_hz is not None:
        lo, hi = loop.goals.ugf_hz.bounds()
        feats.extend(x for x in (lo, hi) if np.isfinite(x) and f_min < x < f_max)
    feats = [x for x in feats if f_min < x < f_max]
    if loop.fs_hz is not None:
        return loop_grid(f_min, None, points_per_decade=points_per_decade, nyquist_hz=loop.fs_hz / 2.0,
                         features_hz=feats)
    return loop_grid(f_min, f_max, points_per_decade=points_per_decade, features_hz=feats)


def _remember(system: NestedSystem, lname: str, view: str, source: str, m: Margins, count,
              warn_list: list[str] | None) -> None:
    """Store the loop's closed-loop unstable count for outer loops; warn on an unknown P."""
    system.closed_loop_unstable[(lname, view, source)] = unstable_closed_loop_count(m)
    if warn_list is not None and count.count is None:
        warn_list.append(f"{lname}: {count.describe()}: the stability verdict assumes P = 0")
    if warn_list is not None and m.stability_method == "disagree":
        warn_list.append(f"{lname}: {m.stability_detail}")


def _stage_raw_grid(system: NestedSystem, stage: str) -> NDArray | None:
    """The stage's loops' raw grids merged, within their common range (None: an axis has none)."""
    grids = [system.raw_grid(f"{a}.{stage}") for a in system.axis_names]
    if any(g is None or g.size == 0 for g in grids):
        return None
    lo, hi = max(g[0] for g in grids), min(g[-1] for g in grids)
    fs = system.spec.loop(f"{system.axis_names[0]}.{stage}").fs_hz
    if fs is not None:
        hi = min(hi, fs / 2.0)
    f = np.unique(np.concatenate(grids))
    f = f[(f >= lo) & (f <= hi)]
    return f if f.size >= 2 else None


def _with_stage_verdict(system: NestedSystem, lname: str, view: str, m: Margins, inner,
                        warn_list: list[str] | None, source: str = "model") -> Margins:
    """Fold the coupled stage's generalised Nyquist verdict into a loop's margins (model or raw
    view; the raw view on the stage's merged measurement grid)."""
    stage = lname.partition(".")[2]
    if not system._stage_is_coupled(stage):
        return m
    key = (stage, view) if source == "model" else (stage, view, source)
    if key not in system.stage_verdicts:
        if source == "model":
            grids = [loop_grid_for(system, f"{a}.{stage}") for a in system.axis_names]
            f = np.unique(np.concatenate(grids))
        else:
            f = _stage_raw_grid(system, stage)
        system.stage_verdicts[key] = None if f is None else stage_verdict(
            system, stage, f, view=view, inner=inner, source=source)
    sv = system.stage_verdicts[key]
    if sv is None:
        return m
    out = apply_stage_verdict(m, sv)
    if warn_list is not None and out is not m and out.stable != m.stable:
        warn_list.append(f"{lname}{'' if source == 'model' else ' (raw data)'}: {out.stability_detail}")
    return out


def analyze_loop(system: NestedSystem, lname: str, *, raw: bool = True, continuous: bool = True) -> LoopAnalysis:
    """Analyse one loop of a :class:`~nestdesign.loops.NestedSystem` (``continuous=False`` skips
    the continuous-design margins of a sampled loop).  Every :class:`NestDesignError` raised names
    the spec file and the loop's key path (or a deeper one: block, goals, discretisation)."""
    with error_context(system.spec.source_path, loop_key(lname)):
        return _analyze_loop(system, lname, raw=raw, continuous=continuous)


def _analyze_loop(system: NestedSystem, lname: str, *, raw: bool, continuous: bool) -> LoopAnalysis:
    loop = system.spec.loop(lname)
    warn_list: list[str] = []
    f = loop_grid_for(system, lname)
    ugf_hint = system.prewarp_hz(lname)
    n_int = integrators(system, lname)
    view = "sampled" if loop.fs_hz is not None else "continuous"
    inner = _inner_counter(system)
    m_cont = None
    L_cont = None
    if system.has_model_view(lname):
        # the designated view
        def L_func(ff: NDArray, _view: str = view) -> NDArray:
            return system.loop_response(lname, np.atleast_1d(ff), view=_view).L

        f, L = _nudge_exact_zeros(f, L_func)
        count = open_loop_unstable_poles(system, lname, view=view, inner=inner)
        rational = sampled_loop_model(system, lname) if view == "sampled" else None
        if rational is None:
            rational = rational_open_loop(system, lname)
        f_start = count_start_hz(rational)
        m = compute_margins(f, L, L_func=L_func, ugf_hint_hz=ugf_hint, integrators=n_int,
                            discrete_fs_hz=loop.fs_hz if view == "sampled" else None, rational=rational,
                            open_loop_rhp_poles=count.count)
        m = _with_stage_verdict(system, lname, view, m, inner, warn_list)
        _remember(system, lname, view, "model", m, count, warn_list)
        if view == "sampled" and continuous:
            def Lc_func(ff: NDArray) -> NDArray:
                return system.loop_response(lname, np.atleast_1d(ff), view="continuous").L

            f_c, L_cont = _nudge_exact_zeros(f, Lc_func)  # f_c differs from f by 1 ppm at most
            count_c = open_loop_unstable_poles(system, lname, view="continuous", inner=inner)
            m_cont = compute_margins(f_c, L_cont, L_func=Lc_func, ugf_hint_hz=ugf_hint, integrators=n_int,
                                     open_loop_rhp_poles=count_c.count, count_from_hz=f_start)
            _remember(system, lname, "continuous", "model", m_cont, count_c, None)
        designated_f, designated_L = f, L
    else:
        m = None
    m_raw = None
    raw_f = raw_L = None
    if raw and system.raw_paths(lname):
        raw_f = system.raw_grid(lname)
        if loop.fs_hz is not None:
            raw_f = raw_f[raw_f <= loop.fs_hz / 2.0]
        raw_L = system.loop_response(lname, raw_f, view=view, source="raw").L
        count_r = open_loop_unstable_poles(system, lname, view=view, source="raw", inner=inner)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            m_raw = compute_margins(raw_f, raw_L, ugf_hint_hz=ugf_hint, integrators=n_int,
                                    open_loop_rhp_poles=count_r.count)
            m_raw = _with_stage_verdict(system, lname, view, m_raw, inner, warn_list if m is None else None,
                                        source="raw")
        warn_list.extend(f"{lname} (raw data): {w.message}" for w in caught)
        _remember(system, lname, view, "raw", m_raw, count_r, warn_list if m is None else None)
    if m is None:
        if m_raw is None:
            raise AnalysisError(f"loop {lname}: no model view and no raw data to analyse")
        m, designated_f, designated_L = m_raw, raw_f, raw_L
        view = "raw"
    elif m_raw is not None:
        ok_ugf = (m.ugf_hz is not None and m_raw.ugf_hz is not None
                  and abs(m_raw.ugf_hz / m.ugf_hz - 1) <= RAW_MODEL_UGF_REL_TOL)
        ok_pm = (m.phase_margin_deg is not None and m_raw.phase_margin_deg is not None
                 and abs(m_raw.phase_margin_deg - m.phase_margin_deg) <= RAW_MODEL_PM_TOL_DEG)
        if not (ok_ugf and ok_pm):
            msg = (f"{lname}: model and raw-data margins disagree: UGF {m.ugf_hz} vs {m_raw.ugf_hz} Hz, "
                   f"PM {m.phase_margin_deg} vs {m_raw.phase_margin_deg} deg")
            warn_list.append(msg)
            warnings.warn(msg, MarginWarning, stacklevel=2)
    S = 1.0 / (1.0 + designated_L)
    with error_context(system.spec.source_path, f"{loop_key(lname)}.goals"):
        goals = check_goals(loop.goals, m, designated_f, S, L=designated_L)
    return LoopAnalysis(
        name=lname, fs_hz=loop.fs_hz, view=view, margins=m, margins_continuous=m_cont, margins_raw=m_raw,
        goals=goals, f_hz=designated_f, L=designated_L, L_continuous=L_cont, raw_f_hz=raw_f, raw_L=raw_L,
        compensator=system.compensator(lname), warnings=warn_list,
    )


def analyze(spec: Spec, *, params: Mapping[str, float] | None = None, raw: bool = True,
            continuous: bool = True, plants: Mapping[str, Any] | None = None,
            matrices: Mapping[str, Any] | None = None, coupling_tol: float = 1e-12,
            system: NestedSystem | None = None, fsm_only: bool = True) -> AnalysisResult:
    """Analyse every loop of a spec and its pointing budgets.

    Parameters
    ----------
    spec : Spec
        A loaded spec (:func:`nestdesign.spec.load_spec`).
    params : mapping, optional
        Compensator parameter values by dotted key, overriding the spec's start values.
    raw : bool
        Also analyse the raw-data view where measurements exist.
    continuous : bool
        Also compute the continuous-design margins of sampled loops (the discretisation deltas).
    plants, matrices : mapping, optional
        Plant models by spec path and physical matrix values by name used instead of the spec's
        files (a drawn plant set; see :class:`~nestdesign.analysis.loops.NestedSystem`).
    coupling_tol : float
        Matrices diagonal to this relative tolerance leave a stage per axis (NestedSystem).
    system : NestedSystem, optional
        The system to analyse, built by the caller (e.g. :meth:`NestedSystem.sibling` of a
        nominal system, a Monte-Carlo draw); ``params``, ``plants``, ``matrices`` and
        ``coupling_tol`` are then ignored (the system's own are used, the FSM-only budgets included).
    fsm_only : bool
        Also compute the FSM-only pointing budgets (``pointing_fsm_only``).

    Returns
    -------
    AnalysisResult
    """
    if system is None:
        system = NestedSystem(spec, dict(params or {}), plants=dict(plants or {}), matrices=dict(matrices or {}),
                              coupling_tol=coupling_tol)
    elif system.spec is not spec:
        raise AnalysisError("analyze: system= must be a NestedSystem of the same spec")
    all_warnings: list[str] = []
    loops: dict[str, LoopAnalysis] = {}
    for lname in spec.loop_names():
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            la = analyze_loop(system, lname, raw=raw, continuous=continuous)
        for w in caught:
            msg = str(w.message)
            msg = msg if msg.startswith(lname) else f"{lname}: {msg}"
            if msg not in la.warnings:
                la.warnings.append(msg)
        disc = la.discretization()
        for m in (disc or {}).get("exceeded", []):
            msg = f"{lname}: discretisation at fs = {la.fs_hz} Hz: {m}"
            la.warnings.append(msg)
            warnings.warn(msg, DiscretizationWarning, stacklevel=2)
        loops[lname] = la
        all_warnings.extend(la.warnings)
    pointing = {}
    with error_context(spec.source_path, "requirements.pointing"):
        for axis in spec.axes:
            pb = pointing_budget(system, axis)
            if pb is not None:
                pointing[axis] = pb
        fsm = (fsm_only_budgets(spec, system.params, plants=system.plants, matrices=system.matrices,
                                coupling_tol=system.coupling_tol) if fsm_only else {})
    return AnalysisResult(
        spec_name=spec.name, spec_sha256=spec.resolved_sha256, loops=loops, pointing=pointing,
        pointing_fsm_only=fsm,
        params=dict(system.params), warnings=all_warnings,
        date=datetime.now(timezone.utc).isoformat(timespec="seconds"),
        pointing_is_goal=bool(spec.requirements.pointing and spec.requirements.pointing.goal),
    )
