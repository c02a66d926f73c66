"""The tuner's exact Hessian of the Lagrangian, assembled per frequency point, against casadi's own
automatic differentiation of the same NLP (every row kind: crossover, PM, every-crossover-in-range,
GM wedge, modulus margin, S/T/L bounds above and below, gain stabilisation, the pointing mask,
soft-goal slacks and the best-effort slack)."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import yaml

from nestdesign.analysis.params import tunable_parameters
from nestdesign.spec import load_spec
from nestdesign.tuning.casadi_backend import CasadiSolver
from nestdesign.tuning.core import DEFAULT_TIGHTEN
from nestdesign.tuning.problem import compile_problem

ROOT = Path(__file__).resolve().parents[1]
FS_DWS = 19531.25


def T(v, lo, hi):  # noqa: N802 - a tunable parameter
    return {"value": v, "min": lo, "max": hi}


def _resonant_spec(tmp_path: Path) -> Path:
    """A sampled FSM loop with a lightly damped mode and every kind of per-point row."""
    loop = {"fs_hz": FS_DWS, "computation_delay_samples": 0.5,
            "plant": [{"type": "zpk", "poles_hz": [{"f_hz": 1600.0, "q": 17.0}], "k": 101064749.06715503,
                       "delay_s": 1e-4}],
            "compensator": [{"type": "gain", "k": T(300.0, 10.0, 3000.0)}, {"type": "integrator"},
                            {"type": "lead_lag", "f_zero_hz": T(50.0, 5.0, 500.0), "f_pole_hz": T(400.0, 50.0, 4000.0)}],
            "goals": {"ugf_hz": [80.0, 150.0], "pm_min_deg": 40, "gm_min_db": 6, "modulus_margin_min": 0.4,
                      "gain_stabilised_min_db": 3,
                      "s_bounds": [{"band_hz": [1.0, 10.0], "max_db": -20}, {"f_hz": 2000.0, "min_db": -3},
                                   {"f_hz": 500.0, "max_db": 6, "function": "T"}],
                      "l_bounds": [{"f_hz": 5.0, "min_db": 20}, {"band_hz": [3000.0, 5000.0], "max_db": -6}],
                      "soft": ["modulus_margin_min"]}}
    doc = {"schema": "nestdesign-spec", "schema_version": 1, "name": "hess", "axes": {"h": {"dws": loop}},
           "tuning": {"starts": 1, "seed": 0}}
    p = tmp_path / "spec.yaml"
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    return p


def _check(solver: CasadiSolver, rng: np.random.Generator, screened: bool) -> None:
    p = solver.problem
    z0 = p.z_of({t.key: t.value for t in p.variables})
    x0 = np.concatenate([z0, solver.crossover_start(z0), np.zeros(len(solver.soft_names)),
                         np.ones(1 if solver.best_effort else 0)])
    rows = solver._screen(x0) if screened else np.arange(solver.n_constraints)
    part = solver._assemble(solver._points(rows), {(solver.g_labels[r], solver._origin[r][1]) for r in rows})
    assert any(m is not None for m in part["meta"]) and part["generic"]
    mine = solver._hess_lag(part)
    ref = ca.nlpsol("ref", "ipopt", {"x": solver._x, "f": part["f"], "g": part["g"]},
                    solver._opts).get_function("nlp_hess_l")
    for _ in range(3):
        x = x0.copy()
        x[: p.n] = rng.uniform(size=p.n)
        lam_f, lam_g = rng.uniform(0.5, 2.0), rng.standard_normal(len(part["meta"]))
        a = np.asarray(ca.densify(mine(x, [], lam_f, lam_g)))
        b = np.triu(np.asarray(ca.densify(ref(x, [], lam_f, lam_g))))
        assert np.all(np.isfinite(a))
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * np.max(np.abs(b)))


def test_point_hessian_equals_casadi_ad_on_the_shipped_nested_group():
    spec = load_spec(ROOT / "specs" / "grace-fo-nested-tune.yaml")  # with the pointing mask as a hard goal
    params = {t.key: t.value for t in tunable_parameters(spec)}
    loops = ["h.dws", "h.aocs"]
    prob = compile_problem(spec, loops=loops, params=params, tighten={k: dict(DEFAULT_TIGHTEN) for k in loops})
    assert prob.pointing["h"].goal
    rng = np.random.default_rng(0)
    solver = CasadiSolver(prob)
    _check(solver, rng, screened=True)
    # the same local solve with casadi's own Hessian: the same optimum (the two Hessians differ by
    # rounding, ~1e-14, which may move IPOPT's last iterations by one or two)
    z0 = prob.z_of(params)
    fast = solver.solve(z0)
    solver.point_hessian = False
    solver._solvers.clear()
    slow = solver.solve(z0)
    assert abs(fast.iterations - slow.iterations) <= 3
    np.testing.assert_allclose(fast.z, slow.z, rtol=0, atol=1e-6)
    assert fast.objective == pytest.approx(slow.objective, rel=1e-7)  # IPOPT tol 1e-8


@pytest.mark.parametrize("best_effort", [False, True])
def test_point_hessian_equals_casadi_ad_for_every_row_kind(tmp_path, best_effort):
    spec = load_spec(_resonant_spec(tmp_path))
    params = {t.key: t.value for t in tunable_parameters(spec)}
    prob = compile_problem(spec, loops=["h.dws"], params=params, tighten={"h.dws": dict(DEFAULT_TIGHTEN)},
                           wide_crossover=best_effort)
    solver = CasadiSolver(prob, best_effort=best_effort)
    kinds = {lab.split(":", 1)[1].split("[")[0] for lab in solver.g_labels}
    assert {"ugf_hz", "gm_min_db", "modulus_margin_min", "s_bounds", "l_bounds", "gain_stabilised_min_db",
            "pm_min_deg", "crossover"} <= kinds
    assert solver.soft_names == ["h.dws:modulus_margin_min"]
    _check(solver, np.random.default_rng(1), screened=False)
