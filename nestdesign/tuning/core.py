"""``tune(spec)``: multi-start, verified tuning of every loop of a spec.

Strategy
    Loops are grouped per axis (the tuner's loop model is diagonal, so axes decouple exactly; the
    verification analyses coupled stages as they are).  Each group is solved jointly (outer loops
    see the inner loops closed symbolically), or, with ``sequential``, loop by loop inner -> outer
    followed by a joint polish of the group.  Every stage runs ``starts`` local solves: the current
    design first, then uniform random points of the log-scaled box from ``numpy.random.default_rng``
    seeded by ``(seed, group, stage)``.  Candidates are verified in objective order; the first one
    whose hard goals the verification confirms wins.  Independent groups run side by side: each
    round, the local solves of every group go to the worker pool together (:func:`_drive`); a
    spec with a stage coupled by non-diagonal matrices tunes its groups one after the other
    (a coupled stage's fixed part depends on the other axes' design).
Repair
    When no candidate verifies (the tuning grid or a smooth surrogate missed something between
    grid points), the frequencies the verification found critical are added to the tuning grid,
    the failing goals are tightened a little and the stage is re-solved from its best candidate.
Best effort
    If a group still has unmet hard goals, every hard goal is relaxed by one shared slack that is
    minimised (systune's hard-goal phase); the verified design with the smallest worst violation
    is returned with status ``best_effort`` (``infeasible`` when :mod:`.diagnose` proves it).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Generator, Mapping, Sequence

import numpy as np

from nestdesign.analysis.loops import NestedSystem
from nestdesign.analysis.params import tunable_parameters
from nestdesign.analysis.requirements import gain_peaks_above
from nestdesign.errors import TuningError, error_context
from nestdesign.spec.load import load_spec
from nestdesign.spec.schema import LOOP_ORDER, Spec
from nestdesign.tuning.casadi_backend import CasadiSolver
from nestdesign.tuning.cvxpy_backend import tune_groups_cvxpy
from nestdesign.tuning.diagnose import diagnose
from nestdesign.tuning.problem import compile_problem
from nestdesign.tuning.pool import StartPool
from nestdesign.tuning.result import GoalResult, SolverStats, StartRecord, TuningResult
from nestdesign.tuning.verify import ACTIVE_TOL, Verification, verify_design

__all__ = ["tune", "groups_independent", "DEFAULT_TIGHTEN", "BACKENDS"]

BACKENDS = ("auto", "casadi", "cvxpy")

#: safety margins the constraints add to every goal (deg, dB or relative), so that a design
#: that sits exactly on a limit on the tuning grid still verifies on the fine grid
DEFAULT_TIGHTEN = {"ugf_hz": 2e-4, "pm_min_deg": 0.02, "gm_min_db": 0.02, "modulus_margin_min": 1e-3,
                   "s_peak_max_db": 0.01, "s_bounds": 0.01, "l_bounds": 0.01, "gain_stabilised_min_db": 0.02}
#: extra tightening per repair round
REPAIR_STEP = {"ugf_hz": 2e-3, "pm_min_deg": 0.3, "gm_min_db": 0.2, "modulus_margin_min": 0.01,
               "s_peak_max_db": 0.2, "s_bounds": 0.2, "l_bounds": 0.2, "gain_stabilised_min_db": 0.2}

#: random draws screened per random start (see ``_Stage._screened_starts``)
SCREEN_PER_START = 24
#: violations (log units) below this count as feasible when ranking screened draws
SCREEN_FEASIBLE = 0.05

Progress = Callable[[str, int, int], None]


def _groups(spec: Spec, loops: Sequence[str]) -> list[list[str]]:
    out: dict[str, list[str]] = {}
    for lname in loops:
        out.setdefault(lname.partition(".")[0], []).append(lname)
    return [sorted(g, key=lambda k: LOOP_ORDER.index(k.partition(".")[2])) for g in out.values()]


def groups_independent(system: NestedSystem, groups: Sequence[Sequence[str]]) -> bool:
    """True when the axis groups are independent tuning problems: the tuner's loop model is
    diagonal, so they are unless a stage is coupled by non-diagonal matrices (its fixed part then
    depends on the other axes' design, and the groups are tuned one after the other).

    Parameters
    ----------
    system : NestedSystem
        The spec's system (any parameters: coupling is structural).
    groups : sequence of sequence of str
        Loop names per group.
    """
    return not any(system._stage_is_coupled(k.partition(".")[2]) for g in groups for k in g)


def _critical_freqs(ver: Verification, lname: str) -> list[float]:
    la = ver.loops.get(lname)
    if la is None:
        return []
    m = la.margins
    out = list(m.crossovers_hz) + list(m.phase_crossovers_hz) + [m.modulus_margin_hz, m.s_peak_hz]
    if m.ugf_hz is not None:  # resonance peaks beyond the crossover (gain stabilisation, extra crossovers)
        out.extend(gain_peaks_above(la.f_hz, la.L, m.ugf_hz)[0])
    # a cluster around each: the critical point moves a little when the stage is re-solved
    pts = [float(x) for x in out if x is not None and np.isfinite(x) and x > 0]
    return sorted({float(v) for x in pts for v in np.geomspace(x / 1.15, x * 1.15, 15)})


@dataclass(frozen=True)
class _Solve:
    """One local solve a stage asks for: ``solver.solve(z0, start=start)``."""

    solver: CasadiSolver
    z0: np.ndarray
    start: int

    def __call__(self) -> Any:
        return self.solver.solve(self.z0, start=self.start)


def _drive(gens: Sequence[Generator[list[_Solve], list[Any], Any]], pool: StartPool) -> list[Any]:
    """Run stage generators (:meth:`_Stage.steps`) side by side: each round, the local solves every
    unfinished generator asks for go to the worker pool in one batch (so independent axis groups
    share the workers instead of waiting for each other), and each generator is sent its own
    results.  Returns each generator's return value.  Every solve is deterministic and
    independent, so the results do not depend on the batching."""
    out: list[Any] = [None] * len(gens)
    pending: dict[int, list[_Solve]] = {}

    def advance(i: int, sent: list[Any] | None) -> None:
        try:
            pending[i] = gens[i].send(sent)
        except StopIteration as stop:
            out[i] = stop.value

    for i in range(len(gens)):
        advance(i, None)
    while pending:
        batch = [(i, job) for i, jobs in pending.items() for job in jobs]
        results = pool.map(lambda item: item[1](), batch)
        asked = list(pending)
        pending = {}
        for i in asked:
            advance(i, [r for (j, _), r in zip(batch, results, strict=True) if j == i])
    return out


class _Stage:
    """One stage (a set of loops solved together) with multi-start, verification and repair."""

    def __init__(self, spec: Spec, loops: list[str], label: str, *, starts: int, rng: np.random.Generator,
                 backend: str, raw: bool, max_repairs: int, ipopt_options: Mapping[str, Any] | None,
                 history: list[StartRecord], stats: SolverStats, progress: Progress | None) -> None:
        self.spec, self.loops, self.label = spec, loops, label
        self.starts, self.rng, self.backend, self.raw = starts, rng, backend, raw
        self.max_repairs, self.ipopt_options = max_repairs, ipopt_options
        self.history, self.stats, self.progress = history, stats, progress

        system = NestedSystem(spec, {})
        self.source = "model" if all(system.has_model_view(k) for k in loops) else "raw"

    def _tighten(self, extra: Mapping[str, Mapping[str, float]]) -> dict[str, dict[str, float]]:
        out = {}
        for k in self.loops:
            t = dict(DEFAULT_TIGHTEN)
            for g, v in extra.get(k, {}).items():
                t[g] = t.get(g, 0.0) + v
            out[k] = t
        return out

    def steps(self, params: dict[str, float], *, best_effort: bool = False) -> Generator[
            list[_Solve], list[Any], tuple[dict[str, float], Verification, bool]]:
        """Tune, as a generator: it yields the local solves of each round (:func:`_drive` runs them,
        batched with those of other stages) and is sent their results; it returns
        ``(params, verification, verified)``."""

        extra_t: dict[str, dict[str, float]] = {}
        extra_f: dict[str, list[float]] = {}
        best: tuple[float, dict[str, float], Verification] | None = None
        if best_effort:
            ver0 = verify_design(self.spec, params, self.loops, raw=self.raw)
            if ver0.hard_met:
                return params, ver0, True
            best = (ver0.worst_violation(), params, ver0)
        z_seed: list[np.ndarray] | None = None
        at = params  # the design the problem is compiled at: the incoming one, then the last verified one
        for repair in range(self.max_repairs + 1):
            prob = compile_problem(self.spec, loops=self.loops, params=at, extra_freqs=extra_f,
                                   tighten=self._tighten(extra_t), wide_crossover=best_effort,
                                   source=self.source)
            solver = CasadiSolver(prob, best_effort=best_effort, ipopt_options=self.ipopt_options)
            self.stats.build_s += solver.build_s
            self.stats.constraints = max(self.stats.constraints, solver.n_constraints)
            if z_seed is None:
                z_seed = [prob.z_of(params)] + self._screened_starts(solver, prob.n)
            results = []
            solved = yield [_Solve(solver, z, i) for i, z in enumerate(z_seed)]
            for i, r in enumerate(solved):
                self.stats.record(r.solver_status, iterations=r.iterations, wall_s=r.wall_s)
                results.append(r)
                if self.progress:
                    self.progress(f"{self.label}{' (repair)' if repair else ''}: start {i + 1}/{len(z_seed)}", 1, 0)
            feasible = [r for r in results if r.max_violation is not None and r.max_violation < 1e-5]
            order = sorted(feasible, key=lambda r: r.objective) + sorted(
                [r for r in results if r not in feasible], key=lambda r: (r.max_violation or np.inf))
            verdicts: dict[int, tuple[bool | None, float | None]] = {}
            winner = None
            for r in order[:3]:  # verify the three best local solves at most
                cand = self._candidate(prob, params, r.z)
                ver = verify_design(self.spec, cand, self.loops, raw=self.raw)
                verdicts[r.start] = (ver.hard_met, ver.worst_violation())
                if ver.hard_met:
                    winner = (cand, ver)
                    break
                if best is None or ver.worst_violation() < best[0]:
                    best = (ver.worst_violation(), cand, ver)
            for r in results:
                ok, worst = verdicts.get(r.start, (None, None))
                self._record(r, repair, self._candidate(prob, params, r.z), ok, worst)
            if winner is not None:
                return winner[0], winner[1], True
            # repair: tighten failing goals and refine the grid around what verification found (only
            # useful when the optimiser believed a candidate feasible that the verification refuted)
            if not feasible:
                break
            _, cand, ver = best
            for lname, g in ver.failing():
                if lname not in self.loops:
                    continue
                key = g.id.name
                if key in REPAIR_STEP:
                    extra_t.setdefault(lname, {})[key] = extra_t.get(lname, {}).get(key, 0.0) + REPAIR_STEP[key]
            for lname in self.loops:
                extra_f[lname] = sorted(set(extra_f.get(lname, [])) | set(_critical_freqs(ver, lname)))
            # the next round is compiled at (and starts from) the last verified candidate
            at = cand
            z_seed = [prob.z_of(cand)] + ([prob.z_of(params)] if repair == 0 else [])
        # the incoming design is the fallback: a stage never returns anything worse
        ver0 = verify_design(self.spec, params, self.loops, raw=self.raw)
        if best is None or ver0.worst_violation() <= best[0]:
            return params, ver0, ver0.hard_met
        return best[1], best[2], False

    def _screened_starts(self, solver: CasadiSolver, n: int) -> list[np.ndarray]:
        """``starts - 1`` random start points: the best of ``SCREEN_PER_START`` seeded uniform draws
        each, ranked by the full numeric model (feasible ones by objective, then by violation)."""
        if self.starts <= 1:
            return []
        pool = self.rng.uniform(size=(SCREEN_PER_START * (self.starts - 1), n))
        scores = solver.screen(pool)
        order = sorted(range(len(pool)), key=lambda i: (max(scores[i][0], SCREEN_FEASIBLE), scores[i][1]))
        return [pool[i] for i in order[: self.starts - 1]]

    @staticmethod
    def _candidate(prob: Any, params: Mapping[str, float], z: np.ndarray) -> dict[str, float]:
        keys = {v.key for v in prob.variables}
        return {**params, **{k: v for k, v in prob.params(z).items() if k in keys}}

    def _record(self, r: Any, repair: int, cand: dict[str, float], ok: bool | None, worst: float | None) -> None:
        stage = self.label + (f" repair {repair}" if repair else "")
        self.history.append(StartRecord(
            group=self.label.split(":")[0], start=r.start, stage=stage, solver_status=r.solver_status,
            success=r.success, objective=r.objective, iterations=r.iterations, wall_s=r.wall_s, verified=ok,
            worst_violation=worst, params={k: v for k, v in cand.items() if ".".join(k.split(".")[:2]) in self.loops},
        ))


def _goal_results(ver: Verification) -> list[GoalResult]:
    out = []
    for lname, gs in ver.goals.items():
        for g in gs:
            norm = float(g.normalized)
            out.append(GoalResult(lname, g.goal, g.value, g.limit, norm, 1.0 - norm, bool(g.met), bool(g.hard),
                                  bool(np.isfinite(norm) and abs(norm - 1.0) <= ACTIVE_TOL and g.goal != "stable"),
                                  g.note))
    return out


def tune(
    spec: Spec | str | Path,
    *,
    backend: str | None = None,
    starts: int | None = None,
    seed: int | None = None,
    sequential: bool | None = None,
    loops: Sequence[str] | None = None,
    raw: bool = True,
    max_repairs: int = 2,
    ipopt_options: Mapping[str, Any] | None = None,
    progress: Progress | None = None,
    jobs: int | None = None,
    extra_plants: Mapping[str, Sequence[Any]] | None = None,
    pool: StartPool | None = None,
) -> TuningResult:
    """Tune the compensators of a spec against its goals and objective.

    Parameters
    ----------
    spec : Spec or path
        The spec (tunable parameters are ``{value, min, max}`` compensator parameters).
    backend : {"auto", "casadi", "cvxpy"}, optional
        Default ``spec.tuning.backend``.  ``auto`` picks casadi when every tuned loop has a model
        view, else cvxpy (raw FRD data).
    starts : int, optional
        Local solves per stage (default ``spec.tuning.starts``); the first starts from the spec.
    seed : int, optional
        Seed of the random starts (default ``spec.tuning.seed``); recorded in the result.
    sequential : bool, optional
        Tune inner -> outer loop by loop, then polish jointly (default ``spec.tuning.sequential``).
    loops : sequence of str, optional
        Loops to tune (default every loop with tunable parameters).
    raw : bool
        Verify on raw measured data too, where the spec has it.
    max_repairs : int
        Verification-driven repair rounds per stage.
    ipopt_options : mapping, optional
        Extra IPOPT options.
    progress : callable, optional
        ``progress(message, advance, total)`` called after every local solve.
    jobs : int, optional
        Worker processes for the starts of a stage (default: one per CPU, at most ``starts``);
        results do not depend on it.
    extra_plants : mapping, optional
        Per loop, further plant responses (complex arrays on the loop's raw/model grid, the loop
        without its compensator) the cvxpy backend must also satisfy (robust design).
    pool : StartPool, optional
        Worker pool for the starts (default: a :class:`~nestdesign.tuning.pool.StartPool` of
        ``jobs`` processes owned by this call); pass one to share it between runs.

    Returns
    -------
    TuningResult
        Status ``met`` only when the verification confirms every hard goal.

    Raises
    ------
    TuningError
        Nothing to tune, unknown loops or backend.
    """
    t_start = time.perf_counter()
    if not isinstance(spec, Spec):
        spec = load_spec(spec)
    with error_context(spec.source_path, "tuning"):  # every error names the spec file and a key path
        tcfg = spec.tuning
        backend = tcfg.backend if backend is None else backend
        if backend not in BACKENDS:
            raise TuningError(f"backend={backend!r}: expected one of {BACKENDS}")
        starts = int(tcfg.starts if starts is None else starts)
        if starts < 1:
            raise TuningError(f"starts={starts}: expected at least 1")
        seed = int(tcfg.seed if seed is None else seed)
        jobs = max(1, int(os.cpu_count() or 1) if jobs is None else int(jobs))
        sequential = bool(tcfg.sequential if sequential is None else sequential)
        tun = tunable_parameters(spec)
        with_tunables = [k for k in spec.loop_names() if any(t.loop == k for t in tun)]
        if loops is not None:
            bad = [k for k in loops if k not in spec.loop_names()]
            if bad:
                raise TuningError(f"loops {bad} not in the spec (have {spec.loop_names()})")
            with_tunables = [k for k in with_tunables if k in loops]
        if not with_tunables:
            raise TuningError(f"{spec.source_path or 'spec'}: no tunable parameters (write a compensator parameter "
                              "as {value, min, max})")

        system = NestedSystem(spec, {})
        init_cvxpy = False
        if backend == "auto":
            # raw-only loops: the convex data-driven iteration first, then the casadi polish on the raw data
            init_cvxpy = not all(system.has_model_view(k) for k in with_tunables)
            backend = "casadi+cvxpy" if init_cvxpy else "casadi"
        params = {t.key: t.value for t in tun}
        history: list[StartRecord] = []
        stats = SolverStats(backend)
        pool = StartPool(jobs) if pool is None else pool
        groups = _groups(spec, with_tunables)
        if progress:
            per_stage = starts
            n_stages = sum((len(g) + 1 if sequential and len(g) > 1 else 1) for g in groups)
            progress("tuning", 0, per_stage * n_stages)
        group_ok: dict[str, bool] = {}
        if backend == "cvxpy" or init_cvxpy:

            params, group_ok = tune_groups_cvxpy(spec, groups, params, history=history, stats=stats, raw=raw,
                                                 progress=progress, extra_plants=extra_plants)
        if backend != "cvxpy":
            todo = [(gi, g) for gi, g in enumerate(groups) if not group_ok.get(g[0].partition(".")[0])]
            loop_of = {t.key: t.loop for t in tun}

            def group_steps(gi: int, group: list[str], start: dict[str, float]) -> Generator[Any, Any, tuple[str, dict[str, float], bool]]:
                """One axis group: its stages in order (best effort last), on its own copy of the parameters."""
                gname = group[0].partition(".")[0]
                mine = dict(start)
                stages = ([[k] for k in group] + [group]) if sequential and len(group) > 1 else [group]
                ok = False
                common = {"backend": backend, "raw": raw, "ipopt_options": ipopt_options, "history": history,
                          "stats": stats, "progress": progress}
                for si, st in enumerate(stages):
                    label = f"{gname}:{'+'.join(k.partition('.')[2] for k in st)}"
                    stage = _Stage(spec, st, label, starts=starts, rng=np.random.default_rng([seed, gi, si]),
                                   max_repairs=max_repairs, **common)
                    new, _, ok = yield from stage.steps(mine)
                    mine.update(new)
                if not ok:
                    stage = _Stage(spec, group, f"{gname}:best-effort", starts=max(1, starts),
                                   rng=np.random.default_rng([seed, gi, 99]), max_repairs=0, **common)
                    new, _, ok = yield from stage.steps(mine, best_effort=True)
                    mine.update(new)
                return gname, {k: v for k, v in mine.items() if loop_of.get(k) in group}, ok

            if not groups_independent(system, [g for _, g in todo]):
                done = []
                for gi, g in todo:
                    done += _drive([group_steps(gi, g, params)], pool)
                    params.update(done[-1][1])
            else:
                done = _drive([group_steps(gi, g, params) for gi, g in todo], pool)
            for gname, new, ok in done:
                params.update(new)
                group_ok[gname] = ok
        ver = verify_design(spec, params, None, raw=raw)

        goals = _goal_results(ver)
        diagnosis = None
        if ver.hard_met:
            status = "met"
        else:
            diagnosis = diagnose(spec, params, ver)
            status = "infeasible" if diagnosis.proven or any(not np.isfinite(g.normalized) and g.goal == "stable"
                                                              for g in goals) else "best_effort"
        src = "model" if all(system.has_model_view(k) for k in with_tunables) else "raw"
        full = compile_problem(spec, loops=with_tunables, params=params, source=src, objective_only=True)
        j = float(full.objective_value(full.params(full.z_of(params))))
        objective = {"type": full.objective, "value": full.objective_display(j), "sense": full.objective_sense,
                     "loops": full.objective_loops,
                     "unit": {"max_low_freq_gain": "1 (|L| at f_hz)" if spec.tuning.objective.max_gain_at
                              else "1 (geometric-mean |L| over the band)",
                              "min_pointing_rms": "rad (band-limited rms, root-sum-square over axes)",
                              "min_ttl": "m (band-limited rms of the linear TTL path length)"}[full.objective]}
        if full.objective == "max_low_freq_gain" and spec.tuning.objective.max_gain_at is not None:
            objective["f_hz"] = float(spec.tuning.objective.max_gain_at.f_hz)
        elif full.objective == "max_low_freq_gain":
            objective["band_hz"] = {k: [float(full.plans[k].low_band.f_hz[0]), float(full.plans[k].low_band.f_hz[-1])]
                                    for k in full.objective_loops}
        elif full.objective == "min_pointing_rms" and ver.pointing:
            objective["verified_rms_rad"] = {a: pb.rms_rad for a, pb in ver.pointing.items()}
        return TuningResult(
            status=status, params=dict(params), goals=goals,
            active_goals=[f"{g.loop}:{g.goal}" for g in goals if g.active],
            objective=objective, history=history, solver=stats, wall_s=time.perf_counter() - t_start, seed=seed,
            starts=starts, backend=backend, diagnosis=diagnosis, warnings=list(dict.fromkeys(ver.warnings)), analysis=ver,
        )
