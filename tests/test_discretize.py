"""Discretisation methods against independent references (scipy, analytic results)."""

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
import scipy.signal as sg

from nestdesign.analysis.sampled import sampled_loop_response
from nestdesign.lti.c2d import DiscreteController, discretize
from nestdesign.lti.hold import hold_response
from nestdesign.errors import ExportError
from nestdesign.lti.zpk import Zpk

W = 2 * np.pi
FS = 19531.25
DESIGN = Path(__file__).parent / "data" / "design_example.json"


def _ctrl():
    # integrator * lead (zero 30 Hz, pole 300 Hz) * complex low-pass at 3 kHz
    p2 = W * 3000 * np.exp(1j * (np.pi - 0.8))
    return Zpk([-W * 30], [0.0, -W * 300, p2, np.conj(p2)], 703.5 * 10 * abs(p2) ** 2)


def _integ_exact(sos):
    return any(1.0 + r[4] + r[5] == 0.0 for r in sos)


def test_tustin_matches_scipy_bilinear_zpk():
    c = _ctrl()
    d = discretize(c, FS, "tustin")
    z, p, k = sg.bilinear_zpk(c.zeros, c.poles, c.k, FS)
    np.testing.assert_allclose(np.sort_complex(d.zeros_z), np.sort_complex(z), rtol=1e-12)
    np.testing.assert_allclose(np.sort_complex(d.poles_z), np.sort_complex(p), rtol=1e-12)
    assert d.k == pytest.approx(k, rel=1e-12)


def test_tustin_prewarp_exact_at_prewarp_and_matches_scaled_bilinear():
    c, f0 = _ctrl(), 112.77
    d = discretize(c, FS, prewarp_hz=f0)
    assert d.method == "tustin_prewarp" and d.prewarp_hz == f0
    np.testing.assert_allclose(d.response([f0]), c.response([f0]), rtol=1e-12)
    np.testing.assert_allclose(d.sos_response([f0]), c.response([f0]), rtol=1e-10)
    # scipy's bilinear with a virtual rate fs' = c/2 is the same map
    w0 = W * f0
    fsv = w0 / np.tan(w0 / (2 * FS)) / 2
    z, p, k = sg.bilinear_zpk(c.zeros, c.poles, c.k, fsv)
    f = np.geomspace(1, FS / 2.1, 50)
    np.testing.assert_allclose(d.response(f), sg.freqz_zpk(z, p, k, worN=f, fs=FS)[1], rtol=1e-10)


def test_zoh_matches_scipy_cont2discrete():
    c = _ctrl()
    d = discretize(c, FS, "zoh")
    A, B, C, D = sg.zpk2ss(c.zeros, c.poles, c.k)
    Ad, Bd, Cd, Dd, _ = sg.cont2discrete((A, B, C, D), 1 / FS, method="zoh")
    f = np.geomspace(1, FS / 2.1, 60)
    zz = np.exp(1j * W * f / FS)
    ref = np.array([(Cd @ np.linalg.solve(z0 * np.eye(len(Ad)) - Ad, Bd) + Dd)[0, 0] for z0 in zz])
    np.testing.assert_allclose(d.response(f), ref, rtol=1e-8)
    np.testing.assert_allclose(d.sos_response(f), ref, rtol=1e-8)
    assert d.sos[0, 0] == 0 or any(r[0] == 0 for r in d.sos)  # strictly proper: one-sample delay
    assert _integ_exact(d.sos)


def test_matched_analytic_first_order_and_pi():
    a, T = W * 50.0, 1 / FS
    d = discretize(Zpk([], [-a], a), FS, "matched")  # unit DC gain low-pass
    np.testing.assert_allclose(d.poles_z, [np.exp(-a * T)], rtol=1e-15)
    np.testing.assert_allclose(d.zeros_z, [-1.0])
    assert d.k == pytest.approx((1 - np.exp(-a * T)) / 2, rel=1e-13)
    assert abs(d.response([0.0])[0]) == pytest.approx(1.0, rel=1e-13)
    # PI: k (s + wz)/s; python-control's matched returns NaN here (issue #1241)
    wz, k = W * 10, 5.0
    pi = discretize(Zpk([-wz], [0.0], k), FS, "matched")
    assert np.isfinite(pi.k) and _integ_exact(pi.sos)
    np.testing.assert_allclose(pi.zeros_z, [np.exp(-wz * T)], rtol=1e-15)
    f = np.array([1e-4])  # low-frequency asymptote k wz / s is matched
    assert pi.response(f)[0] / Zpk([-wz], [0.0], k).response(f)[0] == pytest.approx(1, rel=1e-6)


def test_every_method_keeps_integrator_exact_and_tracks_continuous_at_low_f():
    c = _ctrl()
    f = np.array([0.5, 5.0])
    for m in ("tustin_prewarp", "tustin", "matched", "zoh"):
        d = discretize(c, FS, m, prewarp_hz=112.77 if m == "tustin_prewarp" else None)
        assert _integ_exact(d.sos), m
        assert np.count_nonzero(d.poles_z == 1.0) == 1
        np.testing.assert_allclose(d.sos_response(f), c.response(f), rtol=2e-3, err_msg=m)


def test_fixture_loops_within_0p1_db_1_deg_up_to_fs_over_20():
    design = json.loads(DESIGN.read_text())
    for name, comp in design["compensators"].items():
        c = Zpk.from_dict(comp["zpk"])
        d = discretize(c, comp["fs_hz"], prewarp_hz=comp["ugf_hz"])
        f = np.geomspace(comp["fs_hz"] * 1e-5, comp["fs_hz"] / 20, 400)
        r = d.sos_response(f) / c.response(f)
        assert np.max(np.abs(20 * np.log10(np.abs(r)))) < 0.1, name
        assert np.max(np.abs(np.degrees(np.angle(r)))) < 1.0, name
        u = [comp["ugf_hz"]]
        assert abs(d.sos_response(u)[0] / c.response(u)[0] - 1) < 1e-9, name


def test_plain_tustin_warps_integrator_by_about_0p3_db_at_fs_over_10():
    d = discretize(Zpk([], [0.0], 703.5), FS, "tustin")
    f = FS / 10
    r = abs(d.response([f])[0]) / (703.5 / (W * f))
    # analytic: |C_d| / |C| = (w T / 2) / tan(w T / 2)
    x = np.pi * f / FS
    assert r == pytest.approx(x / np.tan(x), rel=1e-12)
    assert 20 * np.log10(r) == pytest.approx(-0.28, abs=0.02)


def test_from_sos_round_trip():
    d = discretize(_ctrl(), FS, prewarp_hz=100.0)
    d2 = DiscreteController.from_sos(d.sos, FS)
    f = np.geomspace(1, FS / 2.1, 40)
    np.testing.assert_allclose(d2.response(f), d.response(f), rtol=1e-9)


def test_sampled_loop_response_terms():
    d = discretize(Zpk([], [0.0], 700.0), FS, "tustin")
    f = np.array([10.0, 1000.0, FS / 4, FS / 2])
    plant = lambda x: 1.0 / (1j * W * x + W * 5)  # noqa: E731
    L0 = sampled_loop_response(d, plant, f, hold="none")
    np.testing.assert_allclose(L0, d.response(f) * plant(f))
    L = sampled_loop_response(d, plant, f, computation_delay_samples=0.5)
    ratio = L / L0
    # ZOH: |sinc|, half-sample lag; computation delay 0.5 sample: another half sample
    np.testing.assert_allclose(np.abs(ratio), np.abs(np.sinc(f / FS)), rtol=1e-12)
    np.testing.assert_allclose(np.angle(ratio[:3]), -W * f[:3] * 1.0 / FS, rtol=1e-12)
    np.testing.assert_allclose(hold_response([0.0], FS), [1.0])


def test_sampled_loop_first_alias_approximation_vs_exact_zoh_equivalent():
    # P = 1/s: the exact step-invariant equivalent is T / (z - 1); the first-alias
    # approximation agrees at low frequency and departs near Nyquist
    T = 1 / FS
    d = discretize(Zpk([], [], 1.0), FS, "tustin")  # unit controller
    f = np.array([FS / 1000, FS / 100, 0.45 * FS])
    L = sampled_loop_response(d, lambda x: 1 / (1j * W * x), f)
    exact = T / (np.exp(1j * W * f * T) - 1)
    err = np.abs(L / exact - 1)
    assert err[0] < 1e-5 and err[1] < 1e-3 and err[2] > 0.1


def test_errors():
    c = _ctrl()
    with pytest.raises(ExportError, match="prewarp_hz"):
        discretize(c, FS)
    with pytest.raises(ExportError, match="fs/2"):
        discretize(c, FS, prewarp_hz=FS)
    with pytest.raises(ExportError, match="method"):
        discretize(c, FS, "euler")
    with pytest.raises(ExportError, match="only used"):
        discretize(c, FS, "tustin", prewarp_hz=10.0)
    with pytest.raises(ExportError, match="proper"):
        discretize(Zpk([-1.0, -2.0], [-3.0], 1.0), FS, "tustin")
    with pytest.raises(ExportError, match="delay_s"):
        discretize(Zpk([], [0.0], 1.0, delay_s=1e-4), FS, "tustin")
    with pytest.raises(ExportError, match="fs_hz"):
        discretize(c, -1.0, "tustin")
    with pytest.raises(TypeError):
        discretize(c, FS, "tustin", warp=3)
    d = discretize(c, FS, "tustin")
    with pytest.raises(ExportError, match="Nyquist|fs/2"):
        sampled_loop_response(d, np.ones(1), [FS])
    with pytest.raises(ExportError, match="plant_h"):
        sampled_loop_response(d, np.ones(3), [1.0, 2.0])
    with pytest.raises(ExportError, match="hold"):
        sampled_loop_response(d, np.ones(1), [1.0], hold="foh")


def _dws_plant(x):
    x = np.asarray(x, float)
    return 1.0 / (1 + 1j * x / 2000.0) * np.exp(-1j * W * x * 1e-4)


def test_compare_loops_pm_loss_is_the_hold_lag_at_the_ugf():
    from nestdesign.analysis import compare_loops

    c = Zpk([], [0.0], 703.5)
    ugf = 703.5 / W  # |C P| ~ 1 there (plant ~ 1 at 112 Hz)
    d = discretize(c, FS, prewarp_hz=ugf)
    f = np.geomspace(0.1, FS / 2, 2000)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rep = compare_loops(c, d, _dws_plant, f, computation_delay_samples=0.5, ugf_hint_hz=ugf)
    ugf_c = rep.continuous.ugf_hz
    # Tustin prewarped at ~UGF is exact there; the ZOH adds 180 f/fs degrees of lag, |sinc| ~ 1
    assert rep.delta_pm_deg == pytest.approx(-180 * ugf_c / FS, abs=0.02)
    assert abs(rep.delta_ugf_rel) < 1e-3
    assert rep.warnings == ()
    js = json.loads(json.dumps(rep.to_dict()))
    assert js["delta_pm_deg"] == pytest.approx(rep.delta_pm_deg) and js["warnings"] == []
    assert js["discrete"]["ugf_hz"] == pytest.approx(rep.discrete.ugf_hz)
    with pytest.warns(Warning, match="phase margin changed"):
        rep2 = compare_loops(c, d, _dws_plant, f, computation_delay_samples=0.5, max_pm_deg=0.2)
    assert rep2.warnings and "phase margin" in rep2.warnings[0]


def test_compare_loops_sampled_plant_and_grid_errors():
    from nestdesign.analysis import compare_loops

    c = Zpk([], [0.0], 703.5)
    d = discretize(c, FS, prewarp_hz=112.0)
    f = np.geomspace(0.1, FS / 2, 2000)
    rep = compare_loops(c, d, _dws_plant(f), f, computation_delay_samples=0.5)
    assert rep.delta_pm_deg == pytest.approx(-180 * rep.continuous.ugf_hz / FS, abs=0.1)
    with pytest.raises(ExportError, match="Nyquist"):
        compare_loops(c, d, _dws_plant, np.geomspace(0.1, 1000, 100))
