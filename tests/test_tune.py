"""Tuner: met / best-effort / infeasible, determinism, verification, outputs (casadi path)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from nestdesign.analysis import analyze
from nestdesign.spec.compensators import REGISTRY, block_zpk
from nestdesign.spec import load_spec
from nestdesign.tuning import TuningResult, tune
from nestdesign.tuning.blocks import CX, block_response

DATA = Path(__file__).resolve().parent / "data"
ROOT = Path(__file__).resolve().parents[1]
SINGLE = ROOT / "specs" / "single-loop.yaml"
DELAY = DATA / "tune_delay_integrator.yaml"
NESTED = DATA / "tune_nested.yaml"

BLOCK_VALUES = {
    "gain": {"k": 3.7},
    "integrator": {"n": 2, "f_unity_hz": 12.0},
    "pi": {"f_zero_hz": 7.0},
    "lead_lag": {"f_zero_hz": 30.0, "f_pole_hz": 300.0},
    "lowpass": {"f_hz": 500.0, "order": 2, "q": 1.3},
    "highpass": {"f_hz": 3.0},
    "notch": {"f_hz": 200.0, "q": 4.0, "depth": 0.1},
    "resonant_gain": {"f_hz": 50.0, "q": 10.0, "gain": 3.0},
    "zpk": {"zeros_hz": [10.0, {"f_hz": 80.0, "q": 2.0}], "poles_hz": [0, 1000.0, 2000.0], "k": 5.0},
}


@pytest.mark.parametrize("btype", sorted(REGISTRY))
def test_block_formulas_match_registry_zpk(btype):
    """The tuner's symbolic-capable formulas equal the registry's zpk, numerically and via casadi."""
    import casadi as ca

    f = np.geomspace(0.1, 5000.0, 37)
    vals = BLOCK_VALUES[btype]
    ref = block_zpk(btype, vals).response(f)
    got = block_response(btype, 1j * 2 * np.pi * f, vals)
    np.testing.assert_allclose(np.broadcast_to(got, f.shape), ref, rtol=1e-10)
    s = CX(0.0, ca.DM(2 * np.pi * f))
    cx = CX.wrap(block_response(btype, s, vals))
    re = np.broadcast_to(np.asarray(ca.DM(cx.re)).ravel(), f.shape)
    im = np.broadcast_to(np.asarray(ca.DM(cx.im)).ravel(), f.shape)
    np.testing.assert_allclose(re + 1j * im, ref, rtol=1e-10)


def test_analytic_delay_integrator_optimum():
    """C = k/s, P = exp(-s tau): PM >= 45 deg caps k at pi/(4 tau); max low-frequency gain finds it."""
    r = tune(DELAY, starts=1)
    assert isinstance(r, TuningResult)
    assert r.status == "met"
    k_opt = np.pi / (4 * 1e-3)
    assert r.params["h.dws.gain.k"] == pytest.approx(k_opt, rel=2e-3)
    assert r.params["h.dws.gain.k"] <= k_opt  # verified PM >= 45 means the optimum is never exceeded
    pm = r.goal("h.dws", "pm_min_deg")
    assert pm.met and pm.active and pm.value == pytest.approx(45.0, abs=0.1)
    gm = r.goal("h.dws", "gm_min_db")
    assert gm.value == pytest.approx(-20 * np.log10(2 * r.params["h.dws.gain.k"] * 1e-3 / np.pi), abs=0.02)
    # objective: geometric-mean |L| = k / w over the band [UGF_lo/20, UGF_lo/2] = [2.5, 25] Hz
    w = 2 * np.pi * np.geomspace(2.5, 25.0, 24)
    assert r.objective["value"] == pytest.approx(np.exp(np.mean(np.log(r.params["h.dws.gain.k"] / w))), rel=1e-6)


def test_single_loop_met_and_outputs(tmp_path):
    from nestdesign.tuning.output import write_outputs

    spec = load_spec(SINGLE)
    r = tune(spec, starts=2, seed=3)
    assert r.status == "met"
    start = analyze(spec)
    # the tuned design has more low-frequency gain than the spec's start values
    k0 = 700.0
    assert r.params["h.dws.gain.k"] > k0
    ugf = r.goal("h.dws", "ugf_hz").value
    assert 90.0 <= ugf <= 115.0
    assert any(g.active for g in r.goals)
    files = write_outputs(spec, r, tmp_path / "out")
    doc = json.loads(files["design.json"].read_text())
    assert doc["schema"] == "nestdesign-design" and doc["schema_version"] == 1 and doc["status"] == "met"
    assert doc["provenance"]["spec_sha256"] == spec.resolved_sha256 and doc["provenance"]["seed"] == 3
    comp = doc["compensators"]["h.dws"]
    assert comp["params"]["gain.k"] == pytest.approx(r.params["h.dws.gain.k"])
    assert {"fs_hz", "ugf_hz", "computation_delay_samples", "zpk", "blocks"} <= set(comp)
    # tuned.yaml re-analyses to the same verified margins, independently of the tuner
    tuned = load_spec(files["tuned.yaml"])
    again = analyze(tuned).to_dict()["loops"]["h.dws"]
    for key in ("ugf_hz", "phase_margin_deg", "gain_margin_db", "modulus_margin"):
        assert again[key] == pytest.approx(doc["loops"]["h.dws"][key], rel=1e-9)
    assert again["goals_met"]
    assert set(doc["loops"]["h.dws"]) == set(again)
    assert start.loops["h.dws"].margins.ugf_hz != pytest.approx(ugf, rel=1e-6)
    assert (tmp_path / "out" / "coefficients.json").exists()
    raw = yaml.safe_load(files["tuned.yaml"].read_text())
    assert raw["axes"]["h"]["dws"]["compensator"][0]["k"] == pytest.approx(r.params["h.dws.gain.k"])


def test_determinism_same_seed_same_result():
    a = tune(SINGLE, starts=3, seed=11)
    b = tune(SINGLE, starts=3, seed=11)
    assert a.params == b.params
    assert [h.params for h in a.history] == [h.params for h in b.history]
    assert a.seed == 11


def test_best_effort_reports_binding_goals():
    spec = load_spec(SINGLE, overrides=["axes.h.dws.goals.modulus_margin_min=0.95"])
    r = tune(spec, starts=1)
    assert r.status == "best_effort"
    assert not r.goal("h.dws", "modulus_margin_min").met
    assert r.goal("h.dws", "stable").met
    assert r.diagnosis is not None and not r.diagnosis.proven
    assert any("modulus_margin_min" in b for b in r.diagnosis.binding)


def test_infeasible_delay_limit_diagnosis():
    """UGF 400-500 Hz with 1 ms delay: PM <= 90 - 360*400*1e-3 = -54 deg at best; proven infeasible."""
    spec = load_spec(DELAY, overrides=["axes.h.dws.goals.ugf_hz=[400, 500]"])
    r = tune(spec, starts=1, max_repairs=0)
    assert r.status == "infeasible"
    assert r.diagnosis.proven
    reason = " ".join(r.diagnosis.reasons)
    assert "delay limit" in reason
    assert "at most -54.0 deg" in reason


def test_claimed_success_on_unstable_loop_is_caught(monkeypatch):
    """An optimiser that reports success on an unstable design is refuted by the verification."""
    from nestdesign.tuning import casadi_backend

    spec = load_spec(SINGLE, overrides=["axes.h.dws.goals.ugf_hz=[100, 115]"])
    bad = {"h.dws.gain.k": 5000.0, "h.dws.lowpass.f_hz": 9000.0}
    assert not analyze(spec, params=bad).loops["h.dws"].margins.stable
    real = casadi_backend.CasadiSolver.solve

    def lying_solve(self, z0, start=0):
        r = real(self, z0, start)
        r.z = self.problem.z_of(bad)
        r.success, r.solver_status, r.max_violation = True, "Solve_Succeeded", 0.0
        return r

    monkeypatch.setattr(casadi_backend.CasadiSolver, "solve", lying_solve)
    r = tune(spec, starts=1, max_repairs=0)
    claimed = [h for h in r.history if h.params.get("h.dws.gain.k") == pytest.approx(5000.0)]
    assert claimed and all(h.verified is False for h in claimed if h.verified is not None)
    assert r.params["h.dws.gain.k"] != pytest.approx(5000.0)
    assert r.goal("h.dws", "stable").met  # what is returned is the verified (start) design


def test_nested_axis_joint_and_sequential_agree():
    # two verified local optima (|L| 7.844 and 7.937): one local solve per stage reaches either,
    # depending on its path; with the default four starts both strategies find the better one
    # (checked under the screening/grid variants SCREEN_SLACK 0.3-0.7, SCREEN_STRIDE 12/24,
    # GM band 200/400 per decade)
    spec = load_spec(NESTED, overrides=["axes.v=null"])
    joint = tune(spec, starts=4)
    seq = tune(spec, starts=4, sequential=True)
    for r in (joint, seq):
        assert r.status == "met"
        assert 0.055 <= r.goal("h.aocs", "ugf_hz").value <= 0.070
        assert r.goal("h.aocs", "pm_min_deg").value >= 45.0
        assert r.goal("h.dws", "gm_min_db").value >= 6.0
    assert seq.objective["value"] == pytest.approx(joint.objective["value"], rel=1e-5)
    assert joint.objective["value"] == pytest.approx(7.9366, rel=1e-4)
    assert any(h.stage.endswith("dws+aocs") for h in seq.history)


def test_unknown_keyword_and_bad_backend():
    with pytest.raises(TypeError):
        tune(SINGLE, bogus=1)
    from nestdesign.errors import TuningError

    with pytest.raises(TuningError):
        tune(SINGLE, backend="nope")


def test_soft_goal_does_not_block_met():
    """A soft goal that cannot be met leaves the status 'met' (hard goals verified) and is reported unmet."""
    spec = load_spec(SINGLE, overrides=["axes.h.dws.goals.modulus_margin_min=0.95",
                                        "axes.h.dws.goals.soft=[modulus_margin_min]"])
    r = tune(spec, starts=1)
    assert r.status == "met"
    mm = r.goal("h.dws", "modulus_margin_min")
    assert not mm.hard and not mm.met
    assert all(g.met for g in r.goals if g.hard)


def test_bode_integral_bound_number():
    """|S| <= -20 dB on 1-251 Hz of a 1 kHz loop and |S| <= 6 dB elsewhere: the integral bound is
    (250/500) ln(0.1) + (250/500) ln(10^(6/20)) < 0, so the goals are provably infeasible."""
    from nestdesign.tuning.diagnose import bode_integral_bound

    spec = load_spec(DELAY, overrides=["axes.h.dws.fs_hz=1000", "axes.h.dws.f_max_hz=null",
                                       "axes.h.dws.goals.s_peak_max_db=6",
                                       "axes.h.dws.goals.s_bounds=[{band_hz: [1, 251], max_db: -20}]"])
    expected = 0.5 * np.log(0.1) + 0.5 * np.log(10 ** (6 / 20))
    assert bode_integral_bound(spec, "h.dws") == pytest.approx(expected, rel=1e-12)


POINTING = ("requirements.pointing={mask: {level_rad_rthz: 1.0e-6, band_hz: [0.002, 0.1]}, rms_band_hz: [0.003, 0.05], "
            "sources: {jitter: {asd: {model: grace_fo_jitter, a0: 5.0e-5}, through: [S.dws, S.aocs]}}}")


def test_min_pointing_rms_objective_matches_verified_budget():
    """Minimising the band-limited pointing rms gives a lower rms than maximising the loop gain
    under the same goals, and the tuner's value agrees with the analysis's independent budget
    (power-law integration on its own grid) to 1 %."""
    gain = tune(load_spec(NESTED, overrides=["axes.v=null", POINTING]), starts=1)
    spec = load_spec(NESTED, overrides=["axes.v=null", POINTING, "tuning.objective.type=min_pointing_rms"])
    r = tune(spec, starts=1)
    assert r.status == "met" and gain.status == "met"
    verified = r.objective["verified_rms_rad"]["h"]
    assert verified < analyze(spec, params=gain.params).pointing["h"].rms_rad
    assert r.objective["value"] == pytest.approx(verified, rel=1e-2)


def test_min_ttl_objective_against_analysis_budgets():
    """TTL objective = rms of a1*alpha + b1*beta: sqrt(a1^2 rms_h^2 + b1^2 rms_v^2) from the analysis."""
    from nestdesign.tuning.problem import compile_problem

    spec = load_spec(ROOT / "specs" / "grace-fo-nested-tune.yaml", overrides=["tuning.objective.type=min_ttl"])
    prob = compile_problem(spec, objective_only=True)
    got = prob.objective_display(float(prob.objective_value(prob.params(prob.z_start()))))
    from nestdesign.analysis import pointing_budget
    from nestdesign.analysis.loops import NestedSystem

    system = NestedSystem(spec, {})
    pb = {a: pointing_budget(system, a) for a in ("h", "v")}
    ttl = spec.requirements.ttl
    expected = np.hypot(ttl.a1_m_per_rad * pb["h"].rms_rad, ttl.b1_m_per_rad * pb["v"].rms_rad)
    assert got == pytest.approx(expected, rel=1e-2)


def test_goals_verified_on_raw_data_too():
    """With a model + measurement plant, every goal is also checked on the raw FRD (``<goal>@raw``)."""
    r = tune(DATA / "tune_model_raw.yaml", starts=1)
    assert r.status == "met"
    raw = {g.goal: g for g in r.goals if g.goal.endswith("@raw")}
    assert {"ugf_hz@raw", "pm_min_deg@raw", "gm_min_db@raw"} <= set(raw)
    assert all(g.met and g.hard for g in raw.values())
    m_raw = r.analysis.loops["h.dws"].margins_raw
    assert raw["pm_min_deg@raw"].value == pytest.approx(m_raw.phase_margin_deg)
    assert raw["pm_min_deg@raw"].value >= 45.0
