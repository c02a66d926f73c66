"""labmodels reproduce the physics sheet's own numbers (margins via python-control, independently)."""

from __future__ import annotations

import control
import numpy as np
import pytest

from nestdesign import SpecError
from nestdesign.models import lab as lm
from nestdesign.units import TWO_PI


def _margins(L, f):
    """(UGF Hz, PM deg, GM dB, phase-crossover Hz) from python-control on a dense FRD."""
    sys = control.frd(L(f), TWO_PI * f)
    gm, pm, _, wpc, wgc, _ = control.stability_margins(sys)
    return wgc / TWO_PI, pm, 20 * np.log10(gm), wpc / TWO_PI


F_DWS = np.geomspace(10.0, 1000.0, 1500)
F_AOCS = np.geomspace(1e-3, 0.5, 1500)


@pytest.mark.parametrize("axis, ugf, pm, gm, f_gm", [("h", 112.77, 65.77, 10.5, 401.0), ("v", 98.04, 49.12, 10.9, 249.0)])
def test_dws_loop_with_integrator_and_125us_reproduces_paper(axis, ugf, pm, gm, f_gm):
    u, p, g, fg = _margins(lambda f: lm.K_O_DWS[axis] / (1j * TWO_PI * f) * lm.fsm_ass_closed_loop(axis, f)
                           * np.exp(-1j * TWO_PI * f * 125e-6), F_DWS)
    assert u == pytest.approx(ugf, abs=0.5)
    assert p == pytest.approx(pm, abs=0.5)
    assert g == pytest.approx(gm, abs=0.2)
    assert fg == pytest.approx(f_gm, rel=0.01)
    # the same loop through the helper
    u2, p2, _, _ = _margins(lambda f: lm.dws_open_loop(axis, f), F_DWS)
    assert (u2, p2) == pytest.approx((u, p), rel=1e-9)


@pytest.mark.parametrize("axis, s1", [("h", 8.9e-3), ("v", 9.3e-3)])
def test_dws_sensitivity_at_1hz(axis, s1):
    L = lm.dws_open_loop(axis, np.array([1.0]))
    assert abs(1 / (1 + L[0])) == pytest.approx(s1, rel=0.03)


def test_dws_plant_delay_split_is_one_controller_sample():
    assert lm.TAU_PLANT_DWS == pytest.approx(73.8e-6, abs=0.01e-6)
    ts = 1 / lm.DWS_CONTROLLER_RATE_HZ
    f = np.geomspace(1, 5000, 50)
    s = 1j * TWO_PI * f
    zoh = (1 - np.exp(-s * ts)) / (s * ts)
    sampled = lm.dws_plant("h", f) * zoh * np.exp(-s * ts / 2)  # ZOH + half a sample of computation
    full = lm.fsm_ass_closed_loop("h", f) * np.exp(-s * lm.TAU_PM_DWS)
    np.testing.assert_allclose(np.angle(sampled / full), 0.0, atol=1e-9)  # the ZOH phase is exactly -wT/2
    np.testing.assert_allclose(np.abs(sampled / full), np.sinc(f * ts), rtol=1e-9)


@pytest.mark.parametrize("axis, ugf, pm", [("h", 350.0, 56.2), ("v", 148.0, 75.0)])
def test_inner_ass_loop(axis, ugf, pm):
    f = np.geomspace(10, 5000, 1500)
    u, p, _, _ = _margins(lambda x: lm.ass_controller(axis, x) * lm.fsm_mechanics(axis, x), f)
    assert u == pytest.approx(ugf, rel=0.01)
    assert p == pytest.approx(pm, abs=0.5)


@pytest.mark.parametrize(
    "axis, ugf, pm, gm, s6, s045",
    [("h", 67.0e-3, 44.25, 7.5, 0.085, 0.0063), ("v", 62.0e-3, 54.84, 9.2, 0.095, 0.0071)],
)
def test_aocs_chain_with_integrator_reproduces_paper(axis, ugf, pm, gm, s6, s045):
    u, p, g, _ = _margins(lambda f: lm.K_I_AOCS[axis] / (1j * TWO_PI * f) * lm.aocs_chain(axis, f), F_AOCS)
    assert u == pytest.approx(ugf, abs=0.5e-3)
    assert p == pytest.approx(pm, abs=0.5)
    assert g == pytest.approx(gm, abs=0.2)
    S = 1 / (1 + lm.aocs_open_loop(axis, np.array([6e-3, 0.45e-3])))
    assert abs(S[0]) == pytest.approx(s6, rel=0.05)
    assert abs(S[1]) == pytest.approx(s045, rel=0.05)


def test_hexapod_plant_formula():
    f = np.array([0.01, 0.1, 1.0])
    s = 1j * TWO_PI * f
    np.testing.assert_allclose(lm.hexapod_plant("v", f), np.exp(-0.1 * s) / (1 + 0.431 * s), rtol=1e-14)
    assert lm.AOCS_TS_S == pytest.approx(0.419430, abs=1e-6)


def test_matrices_match_sheet():
    np.testing.assert_allclose(lm.M_DWS, [[19973, -967], [994, 17530]], atol=1.0)
    np.testing.assert_allclose(lm.M_FSM_FROM_HEX, [[-0.4997, -0.0180], [0.0189, -0.5571]], atol=1e-4)
    np.testing.assert_allclose(lm.M_HEX_FROM_FSM, [[-1.999, 0.064], [-0.068, -1.793]], atol=1e-3)
    np.testing.assert_allclose(lm.M_HEX_FROM_FSM @ lm.M_FSM_FROM_HEX, np.eye(2), atol=1e-12)
    with pytest.raises(ValueError):
        lm.M_DWS[0, 0] = 1.0


def test_asd_models_match_sheet_tables():
    np.testing.assert_allclose(lm.jitter_asd([1e-4, 1e-3, 1e-2, 0.1, 1.0]) * 1e6,
                               [450, 50, 4.5, 0.10, 0.001], rtol=0.02)
    assert lm.dws_noise_asd(1e-3) == pytest.approx(60e-9, rel=0.01)
    assert lm.dws_noise_asd(100.0) == pytest.approx(3e-9, rel=1e-6)
    assert lm.ass_noise_asd(1e-3) == pytest.approx(95e-9, rel=0.01)
    assert lm.ass_noise_asd(1.0) == pytest.approx(4.2e-9, rel=0.02)
    np.testing.assert_allclose(lm.nsf([2e-3, 3e-3, 10e-3]), [2.46, 1.414, 1.004], atol=0.005)
    lines = lm.orbital_lines()
    assert len(lines) == 10 and lines[1] == pytest.approx((2 * 0.1765e-3, 50e-6))
    # 40 urad: linear TTL <= 2 nm, quadratic <= 0.5 nm (sheet §6)
    assert lm.ttl_length(40e-6, 0.0) == pytest.approx(50e-6 * 40e-6 + 0.3 * 1.6e-9)


def test_unknown_axis():
    with pytest.raises(SpecError, match="axis: expected 'h' or 'v', found 'x'"):
        lm.dws_plant("x", [1.0])
