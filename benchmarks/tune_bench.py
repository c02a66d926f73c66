"""Tuner benchmark: nestdesign.tune vs a brute-force global search on the same structure and goals.

For every problem (the shipped nested two-axis example and generated single loops with different
plants, delays and compensator structures):

* ``tune`` (casadi backend, default settings) -> verified design, objective, wall time;
* scipy ``differential_evolution`` over the same log-scaled box, large budget, on the same loop
  model (the tuner's problem evaluated numerically on its grids) with the goals evaluated by
  ``nestdesign.analysis.margins.compute_margins`` + ``nestdesign.analysis.requirements.check_goals`` (exactly the
  verification's goal semantics) and a penalty for every violated hard goal; its best point is then
  verified with the full analysis like the tuner's.

Reports per problem: both objectives (|L| over the low band or at one frequency, higher is better), their ratio
(tuned / brute force) and the tuned design against the best verified one in dB, whether every hard goal is verified,
both wall times and the speed-up.  Run::

    python benchmarks/tune_bench.py [--quick] [--only G7] [--out benchmarks/tune_bench.md]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from nestdesign.analysis.core import _integrators  # noqa: E402
from nestdesign.analysis.margins import compute_margins  # noqa: E402
from nestdesign.analysis.requirements import check_goals  # noqa: E402
from nestdesign.spec import load_spec  # noqa: E402
from nestdesign.tuning import tune  # noqa: E402
from nestdesign.tuning.problem import compile_problem  # noqa: E402
from nestdesign.tuning.verify import clear_cache, verify_design  # noqa: E402

FS_DWS = 19531.25
FS_AOCS = 2.384185791015625


def _loop(plant, comp, goals, fs=None, delay_samples=0.5, **extra):
    d = {"plant": plant, "compensator": comp, "goals": goals, **extra}
    if fs is not None:
        d["fs_hz"] = fs
        d["computation_delay_samples"] = delay_samples
    return d


def generated_specs() -> dict[str, dict]:
    """Single-loop problems: different plants, delays and structures."""
    T = lambda v, lo, hi: {"value": v, "min": lo, "max": hi}  # noqa: E731
    resonant = (  # plant and compensator of G7/G8
        [{"type": "zpk", "poles_hz": [{"f_hz": 1600.0, "q": 17.0}], "k": 101064749.06715503, "delay_s": 1e-4}],
        [{"type": "gain", "k": T(500.0, 10.0, 5000.0)}, {"type": "integrator"},
         {"type": "lead_lag", "f_zero_hz": T(60.0, 10.0, 500.0), "f_pole_hz": T(400.0, 100.0, 5000.0)}])
    probs = {
        "G1 integrator x 1 ms delay (continuous, k)": _loop(
            [{"type": "delay", "delay_s": 1e-3}],
            [{"type": "gain", "k": T(400.0, 10.0, 5000.0)}, {"type": "integrator"}],
            {"ugf_hz": [50.0, 200.0], "pm_min_deg": 45, "gm_min_db": 5}, f_min_hz=0.1, f_max_hz=1e5),
        "G2 FSM 838 Hz + 348 us, 19.5 kHz (k, lowpass)": _loop(
            [{"type": "zpk", "poles_hz": [{"f_hz": 838.0, "q": 0.9615}], "k": 27723600.0, "delay_s": 3.478e-4}],
            [{"type": "gain", "k": T(700.0, 50.0, 5000.0)}, {"type": "integrator"},
             {"type": "lowpass", "f_hz": T(3000.0, 500.0, 9000.0)}],
            {"ugf_hz": [90.0, 115.0], "pm_min_deg": 45, "gm_min_db": 6, "modulus_margin_min": 0.5}, fs=FS_DWS),
        "G3 FSM 838 Hz + 150 us, lead (k, lead zero/pole)": _loop(
            [{"type": "zpk", "poles_hz": [{"f_hz": 838.0, "q": 0.9615}], "k": 27723600.0, "delay_s": 1.5e-4}],
            [{"type": "gain", "k": T(900.0, 50.0, 20000.0)}, {"type": "integrator"},
             {"type": "lead_lag", "f_zero_hz": T(150.0, 20.0, 1000.0), "f_pole_hz": T(600.0, 100.0, 5000.0)}],
            {"ugf_hz": [150.0, 250.0], "pm_min_deg": 50, "gm_min_db": 8}, fs=FS_DWS),
        "G4 hexapod/AOCS: CIC4, 0.1 s, lag 0.2 Hz, 2.38 Hz (k, lead)": _loop(
            [{"type": "decimator", "kind": "cic", "order": 4, "fs_hz": FS_AOCS}, {"type": "delay", "delay_s": 0.1},
             {"type": "lowpass", "params": {"f_hz": 0.2056}}],
            [{"type": "gain", "k": T(0.4, 0.01, 10.0)}, {"type": "integrator"},
             {"type": "lead_lag", "f_zero_hz": T(0.05, 0.005, 0.5), "f_pole_hz": T(0.2, 0.02, 1.0)}],
            {"ugf_hz": [0.055, 0.070], "pm_min_deg": 45, "gm_min_db": 6}, fs=FS_AOCS, delay_samples=0.0),
        "G5 double integrator + 300 Hz Q=20 mode, 10 kHz (k, lead, notch f/q, lowpass)": _loop(
            [{"type": "integrator", "params": {"n": 2}},
             {"type": "zpk", "zeros_hz": [{"f_hz": 330.0, "q": 20.0}], "poles_hz": [{"f_hz": 300.0, "q": 20.0}],
              "k": 0.826446, "delay_s": 1e-4}],
            [{"type": "gain", "k": T(2.6e4, 1e3, 1e6)},
             {"type": "lead_lag", "f_zero_hz": T(15.0, 3.0, 60.0), "f_pole_hz": T(150.0, 60.0, 600.0)},
             {"type": "notch", "f_hz": T(300.0, 250.0, 360.0), "q": T(5.0, 1.0, 25.0), "depth": 0.05},
             {"type": "lowpass", "f_hz": T(1500.0, 400.0, 4500.0)}],
            {"ugf_hz": [30.0, 60.0], "pm_min_deg": 40, "gm_min_db": 6, "modulus_margin_min": 0.5}, fs=10000.0),
        "G7 resonant FSM: Q=17 mode at 1.6 kHz + 100 us, 19.5 kHz (k, lead/lag); every crossover in range": _loop(
            *resonant, {"ugf_hz": [80.0, 150.0], "pm_min_deg": 45, "gm_min_db": 6}, fs=FS_DWS),
        "G8 resonant FSM as G7, gain-stabilised by 6 dB (gain_stabilised_min_db: 6)": _loop(
            *resonant, {"ugf_hz": [80.0, 150.0], "pm_min_deg": 45, "gm_min_db": 6, "gain_stabilised_min_db": 6},
            fs=FS_DWS),
        "G9 AOCS chain as G4, objective max_gain_at 5 mHz (k, PI zero, lead)": _loop(
            [{"type": "decimator", "kind": "cic", "order": 4, "fs_hz": FS_AOCS}, {"type": "delay", "delay_s": 0.1},
             {"type": "lowpass", "params": {"f_hz": 0.2056}}],
            [{"type": "gain", "k": T(0.4, 0.01, 10.0)}, {"type": "integrator"},
             {"type": "pi", "f_zero_hz": T(0.005, 0.0005, 0.05)},
             {"type": "lead_lag", "f_zero_hz": T(0.05, 0.005, 0.5), "f_pole_hz": T(0.2, 0.02, 1.0)}],
            {"ugf_hz": [0.055, 0.070], "pm_min_deg": 45, "gm_min_db": 6}, fs=FS_AOCS, delay_samples=0.0,
            objective={"max_gain_at": {"f_hz": 0.005}}),
        "G6 first-order 5 Hz + 2 ms, continuous (k, PI zero, lowpass; |S(0.5 Hz)| <= -30 dB)": _loop(
            [{"type": "zpk", "poles_hz": [5.0], "k": 31.4159265, "delay_s": 2e-3}],
            [{"type": "gain", "k": T(2.0, 0.05, 100.0)}, {"type": "pi", "f_zero_hz": T(3.0, 0.3, 30.0)},
             {"type": "lowpass", "f_hz": T(200.0, 30.0, 2000.0)}],
            {"ugf_hz": [10.0, 30.0], "pm_min_deg": 55, "gm_min_db": 8,
             "s_bounds": [{"f_hz": 0.5, "max_db": -30}]}, f_min_hz=0.01, f_max_hz=1e4),
    }
    out = {}
    for name, lp in probs.items():
        objective = lp.pop("objective", None)
        out[name] = {"schema": "nestdesign-spec", "schema_version": 1, "name": name.split()[0],
                     "axes": {"h": {"dws": lp}}, "tuning": {"starts": 4, "seed": 0}}
        if objective is not None:
            out[name]["tuning"]["objective"] = objective
    return out


def _goal_penalty(problem, pv) -> float:
    pen = 0.0
    for lname, plan in problem.plans.items():
        L = problem.loop_L(lname, plan.grid, pv)
        f = plan.grid.f_hz
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                f_m, L_m = f, L
                if plan.fs_hz is not None:
                    f_m = f.copy()
                    f_m[-1] = plan.fs_hz / 2
                hint = problem.system.ugf_goal_centre_hz(lname)
                m = compute_margins(f_m, L_m, integrators=_integrators(problem.system, lname),
                                    discrete_fs_hz=plan.fs_hz, ugf_hint_hz=hint)
            except Exception:  # noqa: BLE001 - a brute-force probe through -1 is just infeasible
                return 1e6
        for g in check_goals(plan.goals, m, f, 1.0 / (1.0 + L), L=L):
            if g.hard and not g.met:
                pen += 1e3 * min(float(g.normalized) - 1.0, 10.0) + 10.0 if np.isfinite(g.normalized) else 1e5
    return pen


def brute_force(spec, loops, *, maxiter: int, popsize: int, seed: int = 1):
    """differential_evolution on the tuner's loop model with the verification's goal semantics,
    then a local Nelder-Mead polish of its best point on the same penalised cost."""
    from scipy.optimize import differential_evolution, minimize

    prob = compile_problem(spec, loops=loops)
    n_eval = 0

    def cost(z):
        nonlocal n_eval
        n_eval += 1
        pv = prob.params(z)
        return float(prob.objective_value(pv)) + _goal_penalty(prob, pv)

    t0 = time.perf_counter()
    res = differential_evolution(cost, [(0.0, 1.0)] * prob.n, maxiter=maxiter, popsize=popsize, seed=seed,
                                 tol=1e-12, atol=0, polish=False, init="sobol", updating="deferred")
    x = res.x
    pol = minimize(cost, x, method="Nelder-Mead", bounds=[(0.0, 1.0)] * prob.n,
                   options={"xatol": 1e-7, "fatol": 1e-10, "maxfev": 400 * prob.n})
    if pol.fun <= res.fun:
        x = pol.x
    wall = time.perf_counter() - t0
    pv = prob.params(x)
    params = {v.key: pv[v.key] for v in prob.variables}
    return prob, params, wall, n_eval


def objective_of(spec, params, loops) -> float:
    prob = compile_problem(spec, loops=loops, params=params)
    return prob.objective_display(float(prob.objective_value(prob.params(prob.z_of(params)))))


def _cpu() -> float:
    """CPU seconds of this process and its finished children (the forked start workers)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def run_problem(name, spec, *, maxiter, popsize):
    t0, c0 = time.perf_counter(), _cpu()
    r = tune(spec)
    t_tune, c_tune = time.perf_counter() - t0, _cpu() - c0
    groups: dict[str, list[str]] = {}
    for k in spec.loop_names():
        groups.setdefault(k.partition(".")[0], []).append(k)
    de_params: dict[str, float] = {}
    t_de = 0.0
    evals = 0
    for loops in groups.values():
        _, p, w, n = brute_force(spec, loops, maxiter=maxiter, popsize=popsize)
        de_params.update(p)
        t_de += w
        evals += n
    all_loops = spec.loop_names()
    de_ver = verify_design(spec, de_params)
    j_tune = objective_of(spec, r.params, all_loops)
    j_de = objective_of(spec, de_params, all_loops)
    # best known: the better of the two verified designs (DE's unverified optimum is no reference)
    sense = 1.0 if r.objective["sense"] == "max" else -1.0
    best = j_tune if not de_ver.hard_met else (max if sense > 0 else min)(j_tune, j_de)
    return {
        "name": name, "n_params": len(r.params), "tune_status": r.status, "tune_verified": r.status == "met",
        "tune_obj": j_tune, "tune_s": t_tune, "tune_cpu_s": c_tune, "de_obj": j_de, "de_verified": de_ver.hard_met, "de_s": t_de,
        "de_evals": evals, "ratio": j_tune / j_de, "speedup": t_de / t_tune,
        "vs_best_db": sense * 20 * np.log10(j_tune / best), "vs_de_db": sense * 20 * np.log10(j_tune / j_de),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small brute-force budget (smoke test)")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "tune_bench.md"))
    ap.add_argument("--only", default=None, help="comma-separated problem-name prefixes to run (e.g. G2,G4,G7)")
    ap.add_argument("--repeats", type=int, default=3, help="cold runs of the 4-loop design per starts setting")
    ap.add_argument("--maxiter", type=int, default=None, help="DE generations (default 300, --quick 20)")
    ap.add_argument("--popsize", type=int, default=None, help="DE population factor (default 20, --quick 8)")
    args = ap.parse_args(argv)
    maxiter, popsize = (20, 8) if args.quick else (300, 20)
    maxiter, popsize = args.maxiter or maxiter, args.popsize or popsize
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        problems = {"shipped: specs/grace-fo-nested-tune.yaml (4 loops, 2 axes)":
                    load_spec(ROOT / "specs" / "grace-fo-nested-tune.yaml")}
        for name, doc in generated_specs().items():
            p = Path(tmp) / f"{name.split()[0]}.yaml"
            p.write_text(yaml.safe_dump(doc, sort_keys=False))
            problems[name] = load_spec(p)
        for name, spec in problems.items():
            if args.only and not any(name.startswith(x) for x in args.only.split(",")):
                continue
            row = run_problem(name, spec, maxiter=maxiter, popsize=popsize)
            rows.append(row)
            print(f"{name}: tune {row['tune_obj']:.6g} ({row['tune_status']}, {row['tune_s']:.2f} s, "
                  f"cpu {row['tune_cpu_s']:.2f} s) | "
                  f"DE {row['de_obj']:.6g} (verified {row['de_verified']}, {row['de_s']:.1f} s, "
                  f"{row['de_evals']} evals) | ratio {row['ratio']:.4f} | speed-up {row['speedup']:.0f}x", flush=True)
        # the 4-loop design alone, repeated, with 1 and with the spec's starts
        spec = problems["shipped: specs/grace-fo-nested-tune.yaml (4 loops, 2 axes)"]
        timing = {}
        for starts in (1, spec.tuning.starts):
            ws, cs = [], []
            for _ in range(args.repeats):
                clear_cache()  # cold: no verification memoised from an earlier run
                t0, c0 = time.perf_counter(), _cpu()
                r = tune(spec, starts=starts)
                ws.append(time.perf_counter() - t0)
                cs.append(_cpu() - c0)
            timing[starts] = (min(ws), float(np.median(ws)), r.status, min(cs))
    cmd = "python benchmarks/tune_bench.py" + (" --quick" if args.quick else "") + (
        f" --only {args.only}" if args.only else "") + (f" --repeats {args.repeats}" if args.repeats != 3 else "") + (
        f" --maxiter {args.maxiter}" if args.maxiter else "") + (f" --popsize {args.popsize}" if args.popsize else "")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    lines = [
        "# Tuner benchmark (`benchmarks/tune_bench.py`)", "",
        f"Command: `{cmd}` (run from the repo root).  Machine: {platform.machine()}, "
        f"{platform.python_implementation()} {platform.python_version()}, shared 2-core box (other jobs ran; "
        f"1-min load average {load:.1f} at the end).  'cpu' = CPU seconds of the tuner incl. its forked workers: "
        "the figure that does not depend on the other jobs.",
        f"Brute force: scipy `differential_evolution`, popsize {popsize}, maxiter {maxiter}, sobol init, seed 1, "
        "on the tuner's loop model (tuning grids) with the verification's goal semantics "
        "(`compute_margins` + `check_goals`) as penalties; per axis group.", "",
        "Objective: |L| maximised (geometric mean over each loop's low band, or at one frequency for "
        "`max_gain_at`); ratio = tuned / DE+polish; 'vs best' = tuned against the best *verified* design "
        "of the two, in dB (0 = the tuner is the best known, > -0.3 dB is the target).  'verified' = every "
        "hard goal confirmed by `nestdesign.analysis` (fine grid to Nyquist, sampled view, raw data where "
        "present).", "",
        "| problem | params | tune objective | tune verified | tune [s] | tune cpu [s] | DE+polish objective "
        "| DE verified | DE [s] | DE evals | ratio | vs DE [dB] | vs best [dB] | speed-up |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        lines.append(f"| {r['name']} | {r['n_params']} | {r['tune_obj']:.6g} | {r['tune_verified']} | "
                     f"{r['tune_s']:.2f} | {r['tune_cpu_s']:.2f} | {r['de_obj']:.6g} | {r['de_verified']} | {r['de_s']:.1f} | "
                     f"{r['de_evals']} | {r['ratio']:.4f} | {r['vs_de_db']:+.3f} | {r['vs_best_db']:+.3f} | "
                     f"{r['speedup']:.0f}x |")
    lines += ["", "Full nested two-axis design (4 tuned loops, `tune(specs/grace-fo-nested-tune.yaml)`), "
              f"{args.repeats} run(s) each:", ""]
    for starts, (best, med, st, cpu) in timing.items():
        lines.append(f"- starts = {starts}: best {best:.2f} s, median {med:.2f} s, cpu {cpu:.2f} s (status {st}; "
                     "each run cold, the tuner's memoised analyses cleared first; imports excluded)")
    # time target on CPU seconds (wall time on a box shared with other jobs measures the other jobs)
    ok = all(r["vs_best_db"] > -0.3 and r["tune_verified"] and r["tune_cpu_s"] < 10.0 for r in rows)
    fast = all(v[3] < 10.0 for v in timing.values())
    lines += ["", f"Every problem met (verified), within 0.3 dB of the best known verified objective, in < 10 s (cpu): "
              f"**{ok}**; the 4-loop design < 10 s (cpu): **{fast}**", ""]
    Path(args.out).write_text("\n".join(lines))
    print("\n".join(lines))
    return 0 if ok and fast else 1


if __name__ == "__main__":
    raise SystemExit(main())
