"""Analysis of specs: margins against analytic values, goals, pointing budget, eq. (3)."""

import json
from pathlib import Path

import numpy as np
import pytest

from nestdesign.analysis import analyze
from nestdesign.lti.spectra import band_limited_rms
from nestdesign.cli import main
from nestdesign.spec import load_spec_dict

ROOT = Path(__file__).resolve().parents[1]
TWO_PI = 2 * np.pi


def _int_delay_spec(k=40.0, tau=0.01, goals=None, extra=None):
    data = {
        "axes": {
            "h": {
                "aocs": {
                    "plant": [{"type": "delay", "delay_s": tau}],
                    "compensator": [{"type": "gain", "k": k}, {"type": "integrator"}],
                    "goals": goals or {},
                    "f_min_hz": 1e-3,
                    "f_max_hz": 1e3,
                }
            }
        }
    }
    data.update(extra or {})
    return load_spec_dict(data)


def test_integrator_plus_delay_margins_are_analytic():
    k, tau = 40.0, 0.01
    res = analyze(_int_delay_spec(k, tau))
    m = res.loops["h.aocs"].margins
    assert m.ugf_hz == pytest.approx(k / TWO_PI, rel=1e-6)
    assert m.phase_margin_deg == pytest.approx(90 - np.degrees(k * tau), abs=1e-4)
    w180 = np.pi / (2 * tau)
    assert m.gain_margin_db == pytest.approx(20 * np.log10(w180 / k), abs=1e-3)
    assert m.delay_margin_s == pytest.approx((np.pi / 2 - k * tau) / k, rel=1e-5)
    assert m.stable is True


def test_goals_normalised_values():
    k, tau = 40.0, 0.01
    pm = 90 - np.degrees(k * tau)
    res = analyze(_int_delay_spec(k, tau, goals={"ugf_hz": [1.0, 5.0], "pm_min_deg": 80, "gm_min_db": 6}))
    g = {c.goal: c for c in res.loops["h.aocs"].goals}
    assert g["ugf_hz"].met is False
    assert g["ugf_hz"].normalized == pytest.approx((k / TWO_PI) / 5.0, rel=1e-6)
    assert g["pm_min_deg"].normalized == pytest.approx(80 / pm, rel=1e-6)
    assert g["pm_min_deg"].met is False
    assert g["gm_min_db"].met is True
    assert res.loops["h.aocs"].goals_met is False


def test_unstable_loop_flagged():
    # k tau > pi/2: the integrator + delay loop is unstable
    res = analyze(_int_delay_spec(200.0, 0.01))
    m = res.loops["h.aocs"].margins
    assert m.stable is False
    assert m.phase_margin_deg < 0
    assert not {c.goal: c for c in res.loops["h.aocs"].goals}["stable"].met


def test_band_limited_rms_exact_for_power_laws():
    f = np.geomspace(1e-4, 1.0, 50)
    assert band_limited_rms(f, np.full(f.size, 3e-7), 1e-3, 0.1, method="powerlaw") == pytest.approx(3e-7 * np.sqrt(0.099), rel=1e-12)
    a = 1e-6 * (1e-3 / f)  # ASD ~ 1/f -> PSD ~ f^-2, integral = A^2 f0^2 (1/fa - 1/fb)
    expected = 1e-6 * 1e-3 * np.sqrt(1 / 2e-3 - 1 / 0.05)
    assert band_limited_rms(f, a, 2e-3, 0.05, method="powerlaw") == pytest.approx(expected, rel=1e-10)


def test_pointing_budget_propagates_sources_and_mask():
    extra = {
        "requirements": {
            "pointing": {
                "mask": {"level_rad_rthz": 1e-7, "f_c_hz": 3e-3, "band_hz": [2e-3, 0.1]},
                "rms_band_hz": [3e-3, 0.05],
                "sources": {
                    "jitter": {"asd": {"model": "white", "level": 1e-5}, "through": ["S.aocs"]},
                    "noise": {"asd": {"model": "white", "level": 2e-8}, "through": ["T.aocs", 2.0]},
                },
            }
        }
    }
    spec = _int_delay_spec(2.0, 0.05, extra=extra)
    res = analyze(spec)
    pb = res.pointing["h"]
    s = 1j * TWO_PI * pb.f_hz
    L = 2.0 / s * np.exp(-s * 0.05)
    S, T = 1 / (1 + L), L / (1 + L)
    np.testing.assert_allclose(pb.contributions["jitter"], 1e-5 * np.abs(S), rtol=1e-9)
    np.testing.assert_allclose(pb.contributions["noise"], 4e-8 * np.abs(T), rtol=1e-9)
    total = np.hypot(1e-5 * np.abs(S), 4e-8 * np.abs(T))
    mask = 1e-7 * np.sqrt(1 + (3e-3 / pb.f_hz) ** 4)
    sel = (pb.f_hz >= 2e-3) & (pb.f_hz <= 0.1)
    worst = np.min(20 * np.log10(mask[sel] / total[sel]))
    assert pb.worst_margin_db == pytest.approx(worst, abs=1e-9)
    # rms against dense trapezoid quadrature
    ff = np.geomspace(3e-3, 0.05, 200001)
    ss = 1j * TWO_PI * ff
    LL = 2.0 / ss * np.exp(-ss * 0.05)
    tot = np.hypot(1e-5 / np.abs(1 + LL), 4e-8 * np.abs(LL / (1 + LL)))
    assert pb.rms_rad == pytest.approx(np.sqrt(np.trapezoid(tot**2, ff)), rel=2e-3)


def test_analyze_cli_json_and_responses(tmp_path):
    out = tmp_path / "a.json"
    rc = main(["analyze", str(ROOT / "specs" / "single-loop.yaml"), "--json", str(out),
               "--export-responses", str(tmp_path / "resp")])
    assert rc == 0
    doc = json.loads(out.read_text())
    loop = doc["loops"]["h.dws"]
    assert doc["schema"] == "nestdesign-analysis"
    for key in ("ugf_hz", "crossovers_hz", "phase_margin_deg", "gain_margin_db", "modulus_margin", "stable"):
        assert key in loop
    # recompute the UGF and PM independently from the exported CSV
    data = np.loadtxt(tmp_path / "resp" / "h.dws.csv", delimiter=",", comments="#", skiprows=2)
    f, L = data[:, 0], data[:, 1] + 1j * data[:, 2]
    assert f[-1] == pytest.approx(19531.25 / 2)
    mag = np.abs(L)
    i = np.flatnonzero((mag[:-1] >= 1) & (mag[1:] < 1))[-1]
    fc = np.exp(np.interp(0, -np.log(mag[i:i + 2]), np.log(f[i:i + 2])))
    assert fc == pytest.approx(loop["ugf_hz"], rel=1e-3)
    pm = 180 + np.degrees(np.angle(L[i]))
    assert pm == pytest.approx(loop["phase_margin_deg"], abs=0.5)


def test_analyze_cli_bad_spec_exits_2(tmp_path, capsys):
    p = tmp_path / "bad.yaml"
    p.write_text("axes: {h: {dws: {plant: [], fs_hz: x}}}\n")
    assert main(["analyze", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "axes.h.dws.fs_hz" in err and "Traceback" not in err


def test_ideal_notch_and_zpk_integrators_are_handled():
    # an ideal notch (depth 0) puts L exactly at 0 on a grid point; a double integrator given as a
    # zpk plant block must be counted for the Nyquist test (k/s^2 with a lead is stable)
    data = {
        "axes": {
            "h": {
                "dws": {
                    "plant": [{"type": "zpk", "poles_hz": [0, 0], "k": 1.0}],
                    "compensator": [
                        {"type": "gain", "k": 4000.0},
                        {"type": "lead_lag", "f_zero_hz": 3.0, "f_pole_hz": 30.0},
                        {"type": "notch", "f_hz": 200.0, "q": 5.0, "depth": 0.0},
                    ],
                    "f_min_hz": 0.01,
                    "f_max_hz": 1e4,
                }
            }
        }
    }
    res = analyze(load_spec_dict(data))
    m = res.loops["h.dws"].margins
    assert m.stable is True
    # independent: |L| = 1 crossing of the same loop by brute force
    f = np.geomspace(0.1, 1e3, 400001)
    s = 1j * TWO_PI * f
    wz, wp = TWO_PI * 3, TWO_PI * 30
    L = 4000.0 / s**2 * (1 + s / wz) / (1 + s / wp) * (s**2 + (TWO_PI * 200) ** 2) / (
        s**2 + TWO_PI * 200 / 5 * s + (TWO_PI * 200) ** 2)
    i = np.flatnonzero(np.diff(np.sign(np.abs(L) - 1)))[-1]
    assert m.ugf_hz == pytest.approx(f[i], rel=1e-4)
    assert m.phase_margin_deg == pytest.approx(180 + np.degrees(np.angle(L[i])), abs=0.01)


def test_discretisation_deltas_reported_and_warned():
    from nestdesign import DiscretizationWarning
    from nestdesign.spec import load_spec

    base = ROOT / "specs" / "single-loop.yaml"
    default = analyze(load_spec(base)).loops["h.dws"]
    # default prewarp: the UGF goal centre (docs/spec.md), sqrt(90 * 115) Hz; near the crossover
    assert default.compensator is not None and default.discretization()["delta_ugf_rel"] != 0.0
    assert abs(default.discretization()["delta_ugf_rel"]) < 1e-3
    ugf_c = default.margins_continuous.ugf_hz
    exact = analyze(load_spec(base, overrides=[f"axes.h.dws.discretization.prewarp_hz={ugf_c!r}"])).loops["h.dws"]
    d = exact.discretization()
    # Tustin prewarped at the loop's UGF: the crossover and its phase are exact
    assert abs(d["delta_ugf_rel"]) < 1e-9 and abs(d["delta_pm_deg"]) < 1e-6
    assert d == exact.to_dict()["discretization"]
    coarse = ["axes.h.dws.fs_hz=1000", "axes.h.dws.discretization.method=matched", "axes.h.dws.compensator.2.f_hz=300"]
    with pytest.warns(DiscretizationWarning, match="UGF moved by"):
        la = analyze(load_spec(base, overrides=coarse)).loops["h.dws"]
    d = la.discretization()
    assert d["delta_ugf_rel"] == pytest.approx(la.margins.ugf_hz / la.margins_continuous.ugf_hz - 1, rel=1e-12)
    assert d["delta_pm_deg"] == pytest.approx(la.margins.phase_margin_deg - la.margins_continuous.phase_margin_deg)
    assert d["exceeded"] and any("discretisation" in w for w in la.warnings)


def test_sampled_loops_get_closed_loop_poles_as_a_second_opinion():
    from nestdesign.spec import load_spec

    m = analyze(load_spec(ROOT / "specs" / "single-loop.yaml")).loops["h.dws"].margins
    assert m.stability_method == "both" and m.stable is True
    # exact z-plane poles of controller x ZOH x delay x plant, checked against python-control
    from stability_oracle import independent_closed_loop_poles

    spec = load_spec(ROOT / "specs" / "single-loop.yaml")
    poles = np.asarray(m.closed_loop_poles)
    ref, discrete = independent_closed_loop_poles(spec, "h.dws")
    assert discrete and poles.size == ref.size and np.all(np.abs(poles) < 1)
    assert all(np.min(np.abs(poles - r)) < 1e-6 for r in ref)
    # raising the gain past the delay limit: both verdicts say unstable
    bad = analyze(load_spec(ROOT / "specs" / "single-loop.yaml", overrides=["axes.h.dws.compensator.0.k=5000"]))
    mb = bad.loops["h.dws"].margins
    assert mb.stable is False and mb.stability_method == "both"
    assert np.any(np.abs(np.asarray(mb.closed_loop_poles)) > 1)
