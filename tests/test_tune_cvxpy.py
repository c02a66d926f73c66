"""Data-driven convex backend: raw FRD tuning, monotone iterations, robustness over two plants."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from nestdesign.lti.grid import loop_grid
from nestdesign.lti.hold import hold_and_delay
from nestdesign.analysis.margins import compute_margins
from nestdesign.tuning import tune
from nestdesign.tuning.cvxpy_backend import XYController, datadriven_tune
from nestdesign.lti.zpk import Zpk

DATA = Path(__file__).resolve().parent / "data"
FS = 19531.25
TWO_PI = 2 * np.pi


def _fsm(f, f0, q, gain, delay):
    w0 = TWO_PI * f0
    s = 1j * TWO_PI * f
    return gain * w0**2 / (s**2 + s * w0 / q + w0**2) * np.exp(-s * delay)


@pytest.fixture(scope="module")
def setup():
    f = loop_grid(0.5, None, points_per_decade=40, nyquist_hz=FS / 2)
    f = f[:-1]
    w_ctrl = 2 * FS * np.tan(TWO_PI * f / FS / 2)  # Tustin: the discrete controller exactly
    H = hold_and_delay(f, FS, 0.5, "zoh")
    p1 = H * _fsm(f, 838.0, 0.96, 1.0, 3.5e-4)
    p2 = H * _fsm(f, 700.0, 1.5, 1.4, 3.5e-4)
    init = Zpk([], [0.0, -TWO_PI * 3000.0], 300.0 * TWO_PI * 3000.0)
    weights = {"S": np.full(f.size, 0.5), "below": (f < 60.0).astype(float)}
    low = (f >= 2.0) & (f <= 20.0)
    return f, w_ctrl, p1, p2, init, weights, low


def _mm_and_stable(f, w_ctrl, ctrl: XYController, G):
    L = ctrl.response(w_ctrl) * G
    ff = np.concatenate([f, [FS / 2]])
    LL = np.concatenate([L, [L[-1]]])
    m = compute_margins(ff, LL, integrators=1, discrete_fs_hz=FS)
    return float(np.min(np.abs(1 + L))), bool(m.stable)


def test_xy_zpk_round_trip():
    z = Zpk([-TWO_PI * 20.0], [0.0, -TWO_PI * 300.0, -TWO_PI * 4000.0], 1234.5)
    c = XYController.from_zpk(z, TWO_PI * 100.0)
    w = TWO_PI * np.geomspace(1, 5000, 50)
    np.testing.assert_allclose(c.response(w), z.response(w / TWO_PI), rtol=1e-10)
    np.testing.assert_allclose(c.to_zpk().response(w / TWO_PI), z.response(w / TWO_PI), rtol=1e-9)


def test_monotone_and_robust_over_two_plants(setup):
    f, w_ctrl, p1, p2, init, weights, low = setup
    nominal = datadriven_tune(f, w_ctrl, [p1], init, weights=weights, low_band=low)
    robust = datadriven_tune(f, w_ctrl, [p1, p2], init, weights=weights, low_band=low)
    for r in (nominal, robust):
        assert r.feasible
        g = np.asarray(r.gamma_history)
        assert np.all(np.diff(g) <= 1e-12 * g[:-1])  # the true objective never gets worse
        assert g[-1] < 0.5 * g[0]
    # the nominal design meets |S| <= 2 on its plant but not on the second one
    mm1, st1 = _mm_and_stable(f, w_ctrl, nominal.controller, p1)
    mm2, _ = _mm_and_stable(f, w_ctrl, nominal.controller, p2)
    assert st1 and mm1 >= 0.5 - 1e-6
    assert mm2 < 0.5
    # the robust design meets it on both (checked independently: grid minimum and Nyquist count)
    for G in (p1, p2):
        mm, st = _mm_and_stable(f, w_ctrl, robust.controller, G)
        assert st and mm >= 0.5 - 1e-6
    # robustness costs low-frequency gain: its worst |S| on the low band is larger
    assert robust.gamma_history[-1] > nominal.gamma_history[-1]


def test_cvxpy_backend_on_raw_frd():
    """A loop whose plant is only a measured FRD file: cvxpy alone, then the auto path (cvxpy + casadi)."""
    alone = tune(DATA / "tune_raw.yaml", backend="cvxpy")
    assert alone.backend == "cvxpy"
    h = [x for x in alone.history if x.stage.endswith(":cvxpy")]
    assert h and h[0].success and h[0].iterations >= 1
    assert alone.goal("h.dws", "stable").met
    assert alone.goal("h.dws", "pm_min_deg").met and alone.goal("h.dws", "gm_min_db").met
    auto = tune(DATA / "tune_raw.yaml", starts=2)
    assert auto.backend == "casadi+cvxpy"
    assert auto.status == "met"
    assert auto.analysis.loops["h.dws"].view == "raw"
    assert 90.0 <= auto.goal("h.dws", "ugf_hz").value <= 140.0
