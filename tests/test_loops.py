"""Loop algebra: sampled-data view, holds/decimators, nesting and MIMO stages vs independent references."""

from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from nestdesign.analysis.loops import NestedSystem, tunable_parameters
from nestdesign.lti.hold import decimator_response, hold_response
from nestdesign.spec import load_spec, load_spec_dict

ROOT = Path(__file__).resolve().parents[1]
TWO_PI = 2 * np.pi


def test_zoh_and_cic_match_definitions():
    fs = 2.384185791015625
    f = np.geomspace(1e-4, fs / 2, 50)
    s = 1j * TWO_PI * f
    T = 1 / fs
    np.testing.assert_allclose(hold_response(f, fs, "zoh"), (1 - np.exp(-s * T)) / (s * T), rtol=1e-10)
    # CIC order N with ratio R: the average of R samples, cascaded N times
    R, fin = 8, 8 * fs
    z = np.exp(s / fin)
    avg = sum(z ** (-k) for k in range(R)) / R
    np.testing.assert_allclose(decimator_response(f, fs, 3, input_fs_hz=fin), avg**3, rtol=1e-9)
    # large-ratio limit: sinc^N with group delay N T / 2
    big = decimator_response(f, fs, 4)
    np.testing.assert_allclose(np.abs(big), np.sinc(f * T) ** 4, rtol=1e-12)
    np.testing.assert_allclose(np.angle(big), np.angle(np.exp(-s * 2 * T)), atol=1e-9)


def test_sampled_view_matches_scipy_tustin_prewarp():
    spec = load_spec(ROOT / "specs" / "single-loop.yaml")
    sysm = NestedSystem(spec)
    fs = 19531.25
    f = np.geomspace(1, fs / 2 * 0.999, 300)
    r = sysm.loop_response("h.dws", f, view="sampled")
    # independent: bilinear with prewarp at the UGF goal centre (docs/spec.md: sqrt(90 * 115) Hz)
    f0 = np.sqrt(90.0 * 115.0)
    assert sysm.prewarp_hz("h.dws") == pytest.approx(f0, rel=1e-15)
    w0 = TWO_PI * f0
    fs_eff = w0 / (2 * np.tan(w0 / (2 * fs)))
    wp = TWO_PI * 3000.0
    zd, pd, kd = signal.bilinear_zpk([], [0.0, -wp], 700.0 * wp, fs_eff)
    _, cd = signal.freqz_zpk(zd, pd, kd, worN=f, fs=fs)
    s = 1j * TWO_PI * f
    zoh = (1 - np.exp(-s / fs)) / (s / fs)
    wb = TWO_PI * 838.0
    plant = 27723600.0 / (s**2 + wb / 0.9615 * s + wb**2) * np.exp(-s * 3.478e-4)
    expected = cd * zoh * np.exp(-s * 0.5 / fs) * plant
    np.testing.assert_allclose(r.L, expected, rtol=1e-7)
    # continuous view: same hold/delay with the continuous controller
    rc = sysm.loop_response("h.dws", f, view="continuous")
    c = 700.0 / s * wp / (s + wp)
    np.testing.assert_allclose(rc.L, c * zoh * np.exp(-s * 0.5 / fs) * plant, rtol=1e-9)
    # Tustin is exact at the prewarp frequency
    i = np.argmin(abs(f - f0))
    ff = np.array([f0])
    np.testing.assert_allclose(sysm.loop_response("h.dws", ff).L, sysm.loop_response("h.dws", ff, view="continuous").L,
                               rtol=1e-9)
    assert i >= 0


def test_params_override_and_unknown_params_rejected():
    spec = load_spec(ROOT / "specs" / "single-loop.yaml")
    keys = [p.key for p in tunable_parameters(spec)]
    assert keys == ["h.dws.gain.k", "h.dws.lowpass.f_hz"]
    a = NestedSystem(spec).loop_response("h.dws", np.array([10.0]), view="continuous").L
    b = NestedSystem(spec, {"h.dws.gain.k": 1400.0}).loop_response("h.dws", np.array([10.0]), view="continuous").L
    np.testing.assert_allclose(b, 2 * a, rtol=1e-12)
    with pytest.raises(Exception, match="unknown parameter"):
        NestedSystem(spec, {"h.dws.gain.kk": 1.0})


def _two_axis_spec(m1, m2, inverse_second=False):
    def axis(pole_hz, k):
        return {
            "dws": {
                "plant": [
                    {"type": "matrix", "name": "m1"},
                    {"type": "zpk", "poles_hz": [pole_hz], "k": TWO_PI * pole_hz},
                    {"type": "matrix", "name": "m2", "inverse": inverse_second},
                ],
                "compensator": [{"type": "gain", "k": k}, {"type": "integrator"}],
            },
            "aocs": {
                "plant": [{"type": "closed_loop", "loop": "dws"}, {"type": "gain", "k": 0.5}],
                "compensator": [{"type": "gain", "k": 0.3}, {"type": "integrator"}],
            },
        }

    data = {
        "axes": {"h": axis(300.0, 700.0), "v": axis(200.0, 500.0)},
        "matrices": {"m1": {"value": m1}, "m2": {"value": m2}},
    }
    return load_spec_dict(data)


def test_coupled_stage_breaks_one_channel_with_the_other_closed():
    m1 = [[1.0, 0.2], [-0.1, 0.9]]
    m2 = [[0.8, 0.05], [0.3, 1.1]]
    spec = _two_axis_spec(m1, m2)
    sysm = NestedSystem(spec)
    f = np.geomspace(1, 1e4, 80)
    s = 1j * TWO_PI * f
    P = [TWO_PI * 300 / (s + TWO_PI * 300), TWO_PI * 200 / (s + TWO_PI * 200)]
    C = [700 / s, 500 / s]
    Lm = np.zeros((f.size, 2, 2), complex)
    for n in range(f.size):
        Lm[n] = np.array(m2) @ np.diag([P[0][n], P[1][n]]) @ np.array(m1) @ np.diag([C[0][n], C[1][n]])
    # channel h broken, v closed: L_eff = L_hh - L_hv L_vh / (1 + L_vv)
    exp_h = Lm[:, 0, 0] - Lm[:, 0, 1] * Lm[:, 1, 0] / (1 + Lm[:, 1, 1])
    exp_v = Lm[:, 1, 1] - Lm[:, 1, 0] * Lm[:, 0, 1] / (1 + Lm[:, 0, 0])
    np.testing.assert_allclose(sysm.loop_response("h.dws", f, view="continuous").L, exp_h, rtol=1e-9)
    np.testing.assert_allclose(sysm.loop_response("v.dws", f, view="continuous").L, exp_v, rtol=1e-9)
    np.testing.assert_allclose(sysm.stage_matrix("dws", f, view="continuous"), Lm, rtol=1e-12)


def test_decoupled_stage_reduces_to_siso_and_outer_loop_sees_inner_closed():
    m = [[1.0, 0.2], [-0.1, 0.9]]
    spec = _two_axis_spec(m, m, inverse_second=True)  # M^-1 P M with P diagonal but unequal: still coupled
    sysm = NestedSystem(spec)
    f = np.geomspace(1e-3, 10, 40)
    s = 1j * TWO_PI * f
    # outer loop: C_aocs * T_dws(h, other axis closed) * 0.5
    dws = sysm.loop_response("h.dws", f, view="continuous")
    outer = sysm.loop_response("h.aocs", f, view="continuous")
    np.testing.assert_allclose(outer.L, 0.3 / s * dws.T * 0.5, rtol=1e-9)
    # diagonal matrices: per-axis product
    spec2 = _two_axis_spec([[2.0, 0.0], [0.0, 3.0]], [[0.5, 0.0], [0.0, 1.0]])
    r = NestedSystem(spec2).loop_response("v.dws", f, view="continuous")
    np.testing.assert_allclose(r.L, 500 / s * 3.0 * TWO_PI * 200 / (s + TWO_PI * 200) * 1.0, rtol=1e-12)


def test_closed_loop_factor_defaults_when_loop_missing():
    spec = load_spec(ROOT / "specs" / "single-loop.yaml")
    sysm = NestedSystem(spec)
    f = np.array([0.01, 1.0])
    np.testing.assert_array_equal(sysm.closed_loop_factor("h", "S.aocs", f), np.ones(2))
    np.testing.assert_array_equal(sysm.closed_loop_factor("h", "T.aocs", f), np.zeros(2))


def test_adjacent_matrix_and_inverse_leave_the_stage_siso():
    m = [[1.0, 0.2], [-0.1, 0.9]]

    def axis(pole_hz, k):
        return {"dws": {"plant": [{"type": "zpk", "poles_hz": [pole_hz], "k": TWO_PI * pole_hz},
                                  {"type": "matrix", "name": "m"}, {"type": "matrix", "name": "m", "inverse": True}],
                        "compensator": [{"type": "gain", "k": k}, {"type": "integrator"}]}}

    spec = load_spec_dict({"axes": {"h": axis(300.0, 700.0), "v": axis(200.0, 500.0)}, "matrices": {"m": {"value": m}}})
    sysm = NestedSystem(spec)
    assert not sysm._stage_is_coupled("dws")
    f = np.geomspace(1, 1e4, 50)
    s = 1j * TWO_PI * f
    np.testing.assert_allclose(sysm.loop_response("v.dws", f, view="continuous").L,
                               500 / s * TWO_PI * 200 / (s + TWO_PI * 200), rtol=1e-12)
