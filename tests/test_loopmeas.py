"""Loop-measurement helpers against a simulated closed loop (time domain, sign conventions explicit)."""

from __future__ import annotations

import numpy as np
import pytest

from nestdesign import AnalysisError, FrequencyResponse, Zpk, open_loop_from_injection, plant_from_open_loop

FS = 10_000.0
T = 1.0 / FS
A_P = np.exp(-2 * np.pi * 200.0 * T)  # plant: one-pole low-pass with one sample of delay
K = 2 * np.pi * 60.0  # controller: integrator K/s, forward Euler
N_PER = 10_000  # 1 s periods: bins at integer Hz
F_TEST = np.array([5.0, 20.0, 60.0, 150.0, 400.0])


def P_z(f):
    z = np.exp(2j * np.pi * f * T)
    return (1 - A_P) / (z - A_P)


def C_z(f):
    z = np.exp(2j * np.pi * f * T)
    return K * T / (1 - 1 / z)


def _simulate():
    """Closed loop with the injection sum written out: x = u + d, y = P x, u = C * (0 - y)."""
    n = np.arange(3 * N_PER)
    rng = np.random.default_rng(1)
    d = sum(np.cos(2 * np.pi * f * n * T + rng.uniform(0, 2 * np.pi)) for f in F_TEST)
    x = np.zeros(n.size)
    u = np.zeros(n.size)
    y = 0.0
    ui = 0.0
    for k in range(n.size):
        e = -y                      # negative feedback: error = reference (0) - measurement
        ui = ui + K * T * e         # controller output u ("before" the injection sum)
        u[k] = ui
        x[k] = ui + d[k]            # "after" the injection sum: the plant input
        y = A_P * y + (1 - A_P) * x[k]   # plant output for the next sample (one-sample delay)
    last = slice(2 * N_PER, 3 * N_PER)  # periodic steady state
    ph = np.exp(-2j * np.pi * np.outer(F_TEST, n[last]) * T)
    return ph @ d[last], ph @ x[last], ph @ u[last]


D, X, U = _simulate()
L_TRUE = C_z(F_TEST) * P_z(F_TEST)


@pytest.mark.parametrize(
    "measured, ratio",
    [("before/after", U / X), ("after/before", X / U), ("after/injection", X / D), ("before/injection", U / D)],
)
def test_open_loop_from_each_measured_ratio(measured, ratio):
    L = open_loop_from_injection(FrequencyResponse(F_TEST, ratio), measured=measured)
    np.testing.assert_allclose(L.h, L_TRUE, rtol=1e-7)
    assert L.metadata["loop_measurement"]["measured"] == measured


def test_default_reading_is_minus_L_with_plus_90_deg_at_low_frequency():
    m = U / X
    assert np.angle(m[0], deg=True) == pytest.approx(90.0, abs=10.0)  # -L of an integrator loop
    assert np.angle(L_TRUE[0], deg=True) == pytest.approx(-90.0, abs=10.0)


def test_plant_from_open_loop_with_callable_zpk_and_control():
    L = open_loop_from_injection(FrequencyResponse(F_TEST, U / X))
    p1 = plant_from_open_loop(L, C_z)
    np.testing.assert_allclose(p1.h, P_z(F_TEST), rtol=1e-7)
    import control

    cd = control.tf([K * T, 0], [1, -1], T)  # K T z / (z - 1) = K T / (1 - 1/z)
    np.testing.assert_allclose(plant_from_open_loop(L, cd).h, P_z(F_TEST), rtol=1e-7)
    # continuous controller through Zpk and through an FRD-like response on the same grid
    f = np.geomspace(1, 100, 50)
    Pc = Zpk([], [-2 * np.pi * 30.0], 2 * np.pi * 30.0, 1e-3)
    Cc = Zpk([-2 * np.pi * 5.0], [0.0], 3.0)
    Lc = FrequencyResponse(f, Pc.response(f) * Cc.response(f))
    np.testing.assert_allclose(plant_from_open_loop(Lc, Cc).h, Pc.response(f), rtol=1e-12)
    Cr = FrequencyResponse(f, Cc.response(f))
    np.testing.assert_allclose(plant_from_open_loop(Lc, Cr).h, Pc.response(f), rtol=1e-12)
    ct = control.tf([3.0, 3.0 * 2 * np.pi * 5.0], [1.0, 0.0])
    np.testing.assert_allclose(plant_from_open_loop(Lc, ct).h, Pc.response(f), rtol=1e-10)


def test_quality_kept_for_ratios_and_propagated_for_injection_forms():
    nv = np.full(F_TEST.size, 1e-4)
    r = FrequencyResponse(F_TEST, U / X, normalized_variance=nv, averages=4)
    L = open_loop_from_injection(r)
    np.testing.assert_array_equal(L.normalized_variance, nv)
    assert L.averages == 4
    s = FrequencyResponse(F_TEST, X / D, normalized_variance=nv)
    Ls = open_loop_from_injection(s, measured="after/injection")
    # first-order check by perturbing the reading by its relative sigma
    eps = 1e-6
    L_pert = 1.0 / (s.h * (1 + eps)) - 1.0
    rel = np.abs(L_pert - Ls.h) / np.abs(Ls.h) / eps
    np.testing.assert_allclose(np.sqrt(Ls.normalized_variance), 1e-2 * rel, rtol=1e-4)


def test_errors():
    with pytest.raises(AnalysisError, match="measured='B/A'"):
        open_loop_from_injection(FrequencyResponse(F_TEST, U / X), measured="B/A")
    with pytest.raises(AnalysisError, match="singular at 20 Hz"):
        open_loop_from_injection(FrequencyResponse(F_TEST, np.r_[1.0, -1.0, 1, 1, 1]), measured="before/injection")
    L = FrequencyResponse(F_TEST, L_TRUE)
    with pytest.raises(AnalysisError, match="controller is 0j at 5 Hz"):
        plant_from_open_loop(L, lambda f: np.where(f < 10, 0.0, 1.0))
    with pytest.raises(AnalysisError, match="not on the grid"):
        plant_from_open_loop(L, FrequencyResponse(F_TEST * 2, L_TRUE))
    with pytest.raises(AnalysisError, match="found str"):
        plant_from_open_loop(L, "C")
