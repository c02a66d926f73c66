"""Tuner optima against independent references (issue 13 items 1, 2, 4).

Every test builds a small problem whose optimum is known without the tuner: in closed form, or by
a brute-force search written here (coarse grid over the filter corners, the gain found exactly
from the goals, then a shrinking local grid), with its own controller formulas (scipy's bilinear
transform) and its own margin arithmetic.  The tuner must reach the reference (within 0.3 dB where
the reference is a search) and its result must be verified ``met``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy import integrate, optimize, signal

from nestdesign.analysis import analyze
from nestdesign.analysis.loops import NestedSystem
from nestdesign.lti.hold import hold_and_delay
from nestdesign.analysis.requirements import GoalId
from nestdesign.spec import load_spec
from nestdesign.tuning import tune
from nestdesign.tuning.casadi_backend import CasadiSolver
from nestdesign.tuning.problem import compile_problem
from nestdesign.tuning.verify import verify_design

TWO_PI = 2 * np.pi
FS_AOCS = 2.384185791015625
FS_DWS = 19531.25
TAU = 1e-3  # delay of the continuous integrator loops


def _write(tmp_path: Path, loop: dict, **top) -> Path:
    doc = {"schema": "nestdesign-spec", "schema_version": 1, "name": "ref", "axes": {"h": {"dws": loop}},
           "tuning": {"starts": 2, "seed": 0}, **top}
    p = tmp_path / "spec.yaml"
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    return p


def _delay_loop(comp: list, goals: dict) -> dict:
    return {"f_min_hz": 0.1, "f_max_hz": 1e5, "plant": [{"type": "delay", "delay_s": TAU}],
            "compensator": comp, "goals": goals}


def T(v, lo, hi):  # noqa: N802 - a tunable parameter
    return {"value": v, "min": lo, "max": hi}


# ----------------------------------------------------------------------------- independent loop models
def _lead_integrator_tustin(fz: float, fp: float, f: np.ndarray, fs: float, prewarp_hz: float) -> np.ndarray:
    """k = 1 of gain * integrator * lead_lag(fz, fp), Tustin-prewarped (scipy), on ``f``."""
    wz, wp, w0 = TWO_PI * fz, TWO_PI * fp, TWO_PI * prewarp_hz
    fs_eff = w0 / (2 * np.tan(w0 / (2 * fs)))
    z, p, k = signal.bilinear_zpk([-wz], [0.0, -wp], wp / wz, fs_eff)
    return signal.freqz_zpk(z, p, k, worN=f, fs=fs)[1]


def _max_k(L1: np.ndarray, f: np.ndarray, ugf: tuple, pm_min: float, gm_min: float, k_box: tuple,
           gs_db: float | None = None) -> float:
    """Largest gain k with every goal met for the loop ``k * L1`` (0 when none), by direct arithmetic.

    Every crossover in ``ugf``: ``k a >= 1`` below it and ``<= 1`` above it; GM: ``k a <= 10^(-GM/20)``
    at every phase crossover; resonance peaks above the range at most ``-gs_db``; PM from the
    (single, in-range) crossover on a fine k scan.
    """
    a, ph = np.abs(L1), np.unwrap(np.angle(L1))
    lo, hi = ugf
    k_lo = max(k_box[0], 1.0 / a[f < lo].min())
    k_hi = min(k_box[1], 1.0 / a[f > hi].max())
    pc = np.flatnonzero(np.diff(np.sign(np.mod(ph + np.pi, TWO_PI) - np.pi)) != 0)
    pc = pc[np.abs(np.mod(ph[pc] + np.pi, TWO_PI) - np.pi) > 3.0]  # wraps through -180 deg only
    if pc.size:
        k_hi = min(k_hi, 10 ** (-gm_min / 20) / a[pc].max())
    if gs_db is not None:
        up = np.r_[False, a[1:] > a[:-1]] & np.r_[a[:-1] >= a[1:], True] & (f > hi)
        if up.any():
            k_hi = min(k_hi, 10 ** (-gs_db / 20) / a[up].max())
    if not k_lo < k_hi:
        return 0.0
    ks = np.geomspace(k_lo, k_hi, 400)
    band = (f >= lo) & (f <= hi)
    lab, phb = np.log(a[band]), ph[band]
    m = lab[None, :] + np.log(ks)[:, None]  # ln |k L1| on the band, one row per k
    sc = np.diff(np.sign(m), axis=1) != 0
    single = sc.sum(axis=1) == 1
    i = np.argmax(sc, axis=1)
    r = np.arange(ks.size)
    t = m[r, i] / (m[r, i] - m[r, i + 1])
    pm = 180 + np.degrees(phb[i] + t * (phb[i + 1] - phb[i]))
    ok = ks[single & (pm >= pm_min)]
    return float(ok.max()) if ok.size else 0.0


def _brute_force(objective_of, box: list[tuple[float, float]], n: int = 13, rounds: int = 3) -> tuple[float, tuple]:
    """Maximise ``objective_of(fz, fp)`` on a log grid over ``box``, then on shrinking grids around the best."""
    lb = [np.log(b) for b in box]
    best = (-np.inf, None)
    span = [hi - lo for lo, hi in lb]
    centre = [0.5 * (lo + hi) for lo, hi in lb]
    for r in range(rounds + 1):
        axes = [np.clip(np.linspace(c - s / 2, c + s / 2, n), lo, hi) for c, s, (lo, hi) in zip(centre, span, lb)]
        for x in axes[0]:
            for y in axes[1]:
                j = objective_of(np.exp(x), np.exp(y))
                if j > best[0]:
                    best = (j, (np.exp(x), np.exp(y)))
        centre = [np.log(v) for v in best[1]]
        span = [2.5 * s / (n - 1) for s in span]
    return best


# ----------------------------------------------------------------------------- 1. one controller
def _aocs_cic(tmp_path: Path) -> Path:
    loop = {"fs_hz": FS_AOCS, "computation_delay_samples": 0.0,
            "plant": [{"type": "decimator", "kind": "cic", "order": 4, "fs_hz": FS_AOCS},
                      {"type": "delay", "delay_s": 0.1}, {"type": "lowpass", "params": {"f_hz": 0.2056}}],
            "compensator": [{"type": "gain", "k": T(0.4, 0.01, 10.0)}, {"type": "integrator"},
                            {"type": "lead_lag", "f_zero_hz": T(0.05, 0.005, 0.5), "f_pole_hz": T(0.2, 0.02, 1.0)}],
            "goals": {"ugf_hz": [0.055, 0.070], "pm_min_deg": 45, "gm_min_db": 6}}
    return _write(tmp_path, loop)


def test_tuner_predicted_margins_equal_verified_ones_on_a_cic_sampled_loop(tmp_path):
    """Optimiser and verification see the same controller: the crossover and PM the optimiser
    believes at its optimum are the verified ones to 1e-6 (prewarp at the UGF goal centre)."""
    spec = load_spec(_aocs_cic(tmp_path))
    system = NestedSystem(spec)
    assert system.prewarp_hz("h.dws") == pytest.approx(np.sqrt(0.055 * 0.070), rel=1e-15)
    prob = compile_problem(spec, loops=["h.dws"])
    r = CasadiSolver(prob).solve(prob.z_start())
    assert r.success
    pred = r.predicted["h.dws"]
    params = {v.key: prob.params(r.z)[v.key] for v in prob.variables}
    m = verify_design(spec, params).loops["h.dws"].margins
    assert m.ugf_hz == pytest.approx(pred.ugf_hz, rel=1e-6)
    assert m.phase_margin_deg == pytest.approx(pred.pm_deg, rel=1e-6)
    # the untightened optimum sits on the PM limit (binding), to the same precision
    assert pred.pm_deg == pytest.approx(45.0, abs=1e-5) and 0.055 <= pred.ugf_hz <= 0.070 * (1 + 1e-6)


def test_cic_sampled_loop_reaches_the_brute_force_optimum(tmp_path):
    spec = load_spec(_aocs_cic(tmp_path))
    r = tune(spec, jobs=1)
    assert r.status == "met"
    # brute force: same plant chain (the system's loop without its controller), scipy's Tustin
    system = NestedSystem(spec)
    f = np.geomspace(1e-4, FS_AOCS / 2 * (1 - 1e-9), 3000)
    def P_of(ff):  # everything but the controller: plant chain (CIC, delay, lowpass) and the ZOH
        return system.loop_response("h.dws", ff, view="sampled").plant * hold_and_delay(ff, FS_AOCS, 0.0, "zoh")

    P = P_of(f)
    fb = np.geomspace(0.055 / 20, 0.055 / 2, 24)
    Pb = P_of(fb)
    pw = np.sqrt(0.055 * 0.070)

    def objective(fz, fp):
        k = _max_k(_lead_integrator_tustin(fz, fp, f, FS_AOCS, pw) * P, f, (0.055, 0.070), 45.0, 6.0, (0.01, 10.0))
        return k * np.exp(np.mean(np.log(np.abs(_lead_integrator_tustin(fz, fp, fb, FS_AOCS, pw) * Pb))))

    best, _ = _brute_force(objective, [(0.005, 0.5), (0.02, 1.0)])
    assert best > 0
    assert 20 * np.log10(r.objective["value"] / best) > -0.3


# ----------------------------------------------------------------------------- 2. crossover goals
def _resonant(tmp_path: Path, **goals) -> Path:
    loop = {"fs_hz": FS_DWS, "computation_delay_samples": 0.5,
            "plant": [{"type": "zpk", "poles_hz": [{"f_hz": 1600.0, "q": 17.0}], "k": (TWO_PI * 1600) ** 2,
                       "delay_s": 1e-4}],
            "compensator": [{"type": "gain", "k": T(500.0, 10.0, 5000.0)}, {"type": "integrator"},
                            {"type": "lead_lag", "f_zero_hz": T(60.0, 10.0, 500.0), "f_pole_hz": T(400.0, 100.0, 5000.0)}],
            "goals": {"ugf_hz": [80.0, 150.0], "pm_min_deg": 45, "gm_min_db": 6, **goals}}
    return _write(tmp_path, loop)


def _resonant_plant(f: np.ndarray) -> np.ndarray:
    s = 1j * TWO_PI * f
    wr = TWO_PI * 1600.0
    zoh = (1 - np.exp(-s / FS_DWS)) / (s / FS_DWS)
    return wr**2 / (s**2 + wr / 17.0 * s + wr**2) * np.exp(-s * (1e-4 + 0.5 / FS_DWS)) * zoh


def test_extra_crossovers_violate_the_ugf_goal_and_are_named(tmp_path):
    p = _resonant(tmp_path)
    fixed = ["axes.h.dws.compensator.0.k=150", "axes.h.dws.compensator.2.f_zero_hz=60",
             "axes.h.dws.compensator.2.f_pole_hz=400"]
    # independent count of the gain crossovers (scipy Tustin + analytic plant)
    f = np.geomspace(1.0, FS_DWS / 2 * (1 - 1e-9), 200000)
    L = 150.0 * _lead_integrator_tustin(60.0, 400.0, f, FS_DWS, np.sqrt(80.0 * 150.0)) * _resonant_plant(f)
    cross = f[np.flatnonzero(np.diff(np.sign(np.log(np.abs(L)))) != 0)]
    assert cross.size == 3 and cross[0] < 80 and np.all(cross[1:] > 1000)
    la = analyze(load_spec(p, overrides=fixed)).loops["h.dws"]
    np.testing.assert_allclose(la.margins.crossovers_hz, cross, rtol=1e-4)
    g = next(g for g in la.goals if g.id == GoalId("ugf_hz"))
    extra = la.margins.crossovers_hz[1:]
    assert not g.met and g.normalized == pytest.approx(extra[-1] / 150.0, rel=1e-9)
    assert all(f"{c:.5g}" in g.note.partition("outside")[2] for c in extra)
    # opting out: only the designated crossover counts (it is below the range here, still not met,
    # and moving the range over it meets the goal despite the two resonance crossovers)
    opt = load_spec(p, overrides=[*fixed, "axes.h.dws.goals.allow_extra_crossovers=true",
                                  f"axes.h.dws.goals.ugf_hz=[{cross[0] * 0.9}, {cross[0] * 1.1}]"])
    g2 = next(g for g in analyze(opt).loops["h.dws"].goals if g.goal == "ugf_hz")
    assert g2.met and g2.value == pytest.approx(cross[0], rel=1e-4)
    gs = load_spec(p, overrides=[*fixed, "axes.h.dws.goals.gain_stabilised_min_db=6"])
    g3 = next(g for g in analyze(gs).loops["h.dws"].goals if g.goal == "gain_stabilised_min_db")
    assert not g3.met and g3.value == pytest.approx(20 * np.log10(np.abs(L[f > 1000]).max()), abs=0.01)


def test_gain_stabilised_resonance_reaches_the_brute_force_optimum(tmp_path):
    spec = load_spec(_resonant(tmp_path, gain_stabilised_min_db=6))
    r = tune(spec, jobs=1)
    assert r.status == "met"
    la = r.analysis.loops["h.dws"]
    assert len(la.margins.crossovers_hz) == 1
    assert r.goal("h.dws", "gain_stabilised_min_db").value <= -6.0
    f = np.unique(np.concatenate([np.geomspace(1.0, FS_DWS / 2 * (1 - 1e-9), 4000),
                                  np.geomspace(1400, 1800, 2000)]))
    P = _resonant_plant(f)
    fb = np.geomspace(80.0 / 20, 80.0 / 2, 24)
    Pb = _resonant_plant(fb)
    pw = np.sqrt(80.0 * 150.0)

    def objective(fz, fp):
        k = _max_k(_lead_integrator_tustin(fz, fp, f, FS_DWS, pw) * P, f, (80.0, 150.0), 45.0, 6.0, (10.0, 5000.0),
                   gs_db=6.0)
        return k * np.exp(np.mean(np.log(np.abs(_lead_integrator_tustin(fz, fp, fb, FS_DWS, pw) * Pb))))

    best, _ = _brute_force(objective, [(10.0, 500.0), (100.0, 5000.0)], n=11)
    assert best > 0
    assert 20 * np.log10(r.objective["value"] / best) > -0.3


# ----------------------------------------------------------------------------- 3/4. objectives
def test_max_gain_at_one_frequency_semi_analytic(tmp_path):
    """k (s + wz) / s^2 * exp(-s tau): |L(1 Hz)| maximised under PM >= 45 deg, UGF in [50, 200] Hz.

    Crossover in closed form, ``w_c^2 = (k^2 + sqrt(k^4 + 4 k^2 wz^2)) / 2``, PM = atan(w_c / wz) - w_c tau;
    the reference maximises over wz with the largest feasible k found by brentq."""
    comp = [{"type": "gain", "k": T(300.0, 10.0, 5000.0)}, {"type": "integrator"},
            {"type": "pi", "f_zero_hz": T(10.0, 0.5, 100.0)}]
    p = _write(tmp_path, _delay_loop(comp, {"ugf_hz": [50.0, 200.0], "pm_min_deg": 45}),
               tuning={"objective": {"max_gain_at": {"f_hz": 1.0}}, "starts": 2, "seed": 0})
    r = tune(load_spec(p), jobs=1)
    assert r.status == "met" and r.objective["f_hz"] == 1.0
    w1 = TWO_PI

    def wc(k, wz):
        return np.sqrt((k**2 + np.sqrt(k**4 + 4 * k**2 * wz**2)) / 2)

    def pm(k, wz):
        return np.degrees(np.arctan(wc(k, wz) / wz) - wc(k, wz) * TAU)

    def best_for(wz):
        # PM rises then falls with k: the largest feasible k is the upper root of PM(k) = 45 deg
        top = optimize.minimize_scalar(lambda lk: -pm(np.exp(lk), wz), bounds=(0.0, np.log(5000.0)), method="bounded")
        if -top.fun < 45.0:
            return 0.0
        k_max = optimize.brentq(lambda k: pm(k, wz) - 45.0, np.exp(top.x), 5000.0, xtol=1e-12)
        k_max = min(k_max, optimize.brentq(lambda k: wc(k, wz) - TWO_PI * 200.0, 1.0, 1e5))
        if wc(k_max, wz) < TWO_PI * 50.0:
            return 0.0
        return k_max * np.sqrt(w1**2 + wz**2) / w1**2

    wzs = TWO_PI * np.geomspace(0.5, 100.0, 400)
    vals = [best_for(w) for w in wzs]
    i = int(np.argmax(vals))
    res = optimize.minimize_scalar(lambda w: -best_for(w), bounds=(wzs[max(i - 1, 0)], wzs[min(i + 1, 399)]),
                                   method="bounded", options={"xatol": 1e-10})
    ref = -res.fun
    k, wz = r.params["h.dws.gain.k"], TWO_PI * r.params["h.dws.pi.f_zero_hz"]
    assert r.objective["value"] == pytest.approx(k * np.sqrt(w1**2 + wz**2) / w1**2, rel=1e-9)
    assert r.objective["value"] == pytest.approx(ref, rel=2e-3)  # the tuner keeps 0.02 deg of PM in hand
    assert r.objective["value"] <= ref * (1 + 1e-9)


@pytest.mark.parametrize("objective", ["min_pointing_rms", "min_ttl"])
def test_rms_objectives_analytic_optimum(tmp_path, objective):
    """k/s * exp(-s tau) with white jitter through S: the rms over 0.1-10 Hz falls with k, so the optimum
    is the PM limit k = (pi/2 - PM) / tau; its rms by adaptive quadrature of |S|^2 ASD^2."""
    comp = [{"type": "gain", "k": T(300.0, 10.0, 5000.0)}, {"type": "integrator"}]
    req = {"pointing": {"mask": {"level_rad_rthz": 1e-6, "band_hz": [0.1, 10.0]}, "rms_band_hz": [0.1, 10.0],
                        "sources": {"jit": {"asd": {"model": "white", "level": 1e-5}, "through": ["S.dws"]}}},
           "ttl": {"a1_m_per_rad": 5e-5}}
    p = _write(tmp_path, _delay_loop(comp, {"ugf_hz": [50.0, 200.0], "pm_min_deg": 45}), requirements=req,
               tuning={"objective": {"type": objective}, "starts": 2, "seed": 0})
    r = tune(load_spec(p), jobs=1)
    assert r.status == "met"
    k_ref = (np.pi / 2 - np.radians(45.0)) / TAU
    assert r.params["h.dws.gain.k"] == pytest.approx(k_ref, rel=1e-3)
    k = r.params["h.dws.gain.k"]

    def s2(f):
        L = k * np.exp(-1j * TWO_PI * f * TAU) / (1j * TWO_PI * f)
        return np.abs(1 / (1 + L)) ** 2 * 1e-10

    rms = np.sqrt(integrate.quad(s2, 0.1, 10.0, epsrel=1e-10, limit=200)[0])
    scale = 5e-5 if objective == "min_ttl" else 1.0
    assert r.objective["value"] == pytest.approx(scale * rms, rel=2e-3)


@pytest.mark.parametrize("bound,expected_k", [
    # |L(1 Hz)| <= 40 dB: k <= 2 pi 100 (|L| = k / w exactly)
    ({"l_bounds": [{"f_hz": 1.0, "max_db": 40.0}]}, TWO_PI * 100.0),
    # |S(1 Hz)| >= -40 dB: |1 + L(1 Hz)| <= 100
    ({"s_bounds": [{"f_hz": 1.0, "min_db": -40.0}]},
     optimize.brentq(lambda k: abs(1 + k * np.exp(-1j * TWO_PI * TAU) / (1j * TWO_PI)) - 100.0, 10.0, 5000.0,
                     xtol=1e-12)),
])
def test_bounds_on_l_and_lower_bounds_on_s_bind_at_the_analytic_gain(tmp_path, bound, expected_k):
    comp = [{"type": "gain", "k": T(300.0, 10.0, 5000.0)}, {"type": "integrator"}]
    p = _write(tmp_path, _delay_loop(comp, {"ugf_hz": [50.0, 200.0], "pm_min_deg": 45, **bound}))
    r = tune(load_spec(p), jobs=1)
    assert r.status == "met"
    # the PM limit alone would allow k = 785 rad/s: the bound binds (0.01 dB safety margin)
    assert expected_k < 780.0
    assert r.params["h.dws.gain.k"] == pytest.approx(expected_k * 10 ** (-0.01 / 20), rel=2e-4)
    name = next(iter(bound))
    g = r.goal("h.dws", f"{name}[0]")
    assert g.met and g.active


@pytest.mark.parametrize("goals,tuning,where", [
    ({"s_bounds": [{"f_hz": 1.0, "max_db": -30, "min_db": -40}]}, None, "s_bounds.0"),
    ({"l_bounds": [{"f_hz": 1.0}]}, None, "l_bounds.0"),
    ({"gain_stabilised_min_db": -3}, None, "gain_stabilised_min_db"),
    ({}, {"objective": {"max_gain_at": {"f_hz": 1.0}, "band_hz": [0.1, 1.0]}}, "tuning.objective"),
    ({}, {"objective": {"type": "min_pointing_rms", "max_gain_at": {"f_hz": 1.0}}}, "tuning.objective"),
])
def test_goal_and_objective_fields_are_validated(tmp_path, goals, tuning, where):
    from nestdesign.errors import SpecError

    comp = [{"type": "gain", "k": T(300.0, 10.0, 5000.0)}, {"type": "integrator"}]
    top = {"tuning": tuning} if tuning else {}
    p = _write(tmp_path, _delay_loop(comp, {"ugf_hz": [50.0, 200.0], **goals}), **top)
    with pytest.raises(SpecError, match=where.replace(".", r"\.")) as e:
        load_spec(p)
    assert str(p.name) in str(e.value)
