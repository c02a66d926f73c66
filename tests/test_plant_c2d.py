"""Exact plant discretisation (nestdesign.lti.plant_c2d) against independent references.

References:
* the modified z-transform of the step response, from the partial-fraction expansion computed in
  50-digit arithmetic (mpmath) -- no state space, no matrix exponential;
* the alias sum of the continuous model times the hold, sum_l G(j w_l) ZOH(j w_l);
* closed forms (k/s, first-order lag) and scipy's cont2discrete (no delay, low order).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import mpmath
import numpy as np
import pytest
from scipy import signal

from nestdesign.errors import DiscretizationWarning, ExportError
from nestdesign.lti.hold import hold_response
from nestdesign.lti.plant_c2d import discretize_plant, modal_realization, zoh_state_space
from nestdesign.lti.stability import closed_loop_poles
from nestdesign.lti.zpk import Zpk
from nestdesign.plant import load_plant

ROOT = Path(__file__).resolve().parents[1]
FS_DWS = 80e6 / 2**12
FS_AOCS = 80e6 / 2**25
mpmath.mp.dps = 50


def modified_z_reference(plant: Zpk, fs: float, f_hz: np.ndarray) -> np.ndarray:
    """ZOH equivalent of ``plant`` (simple, non-zero poles) from the sampled step response.

    ``y(t) = G(0) + sum_i r_i e^{p_i t}``, ``r_i = Res_{p_i} G / p_i``; with ``tau = (d + eps) T``
    the samples are ``y(kT - tau)``, whose z-transform times ``(1 - z^-1)`` is ``G_d``.
    """
    T = mpmath.mpf(1) / fs
    k = mpmath.mpf(plant.k)
    zs = [mpmath.mpc(z) for z in plant.zeros]
    ps = [mpmath.mpc(p) for p in plant.poles]
    tau = mpmath.mpf(plant.delay_s) / T
    d = int(mpmath.floor(tau))
    eps = tau - d
    if eps < 1e-9:
        eps = mpmath.mpf(0)
    g0 = k * mpmath.fprod([-z for z in zs]) / mpmath.fprod([-p for p in ps])
    res = []
    for i, p in enumerate(ps):
        r = k * mpmath.fprod([p - z for z in zs]) / mpmath.fprod([p - q for j, q in enumerate(ps) if j != i])
        res.append(r / p)
    out = []
    for f in f_hz:
        zi = mpmath.exp(-2j * mpmath.pi * mpmath.mpf(f) * T)  # z^-1
        if eps == 0:
            s = sum(r / (1 - mpmath.exp(p * T) * zi) for r, p in zip(res, ps))
            h = zi**d * (g0 + (1 - zi) * s)
        else:
            s = sum(r * mpmath.exp(p * (1 - eps) * T) / (1 - mpmath.exp(p * T) * zi) for r, p in zip(res, ps))
            h = zi ** (d + 1) * (g0 + (1 - zi) * s)
        out.append(complex(h))
    return np.array(out)


def alias_sum(plant: Zpk, fs: float, f_hz: np.ndarray, n_alias: int = 20000) -> np.ndarray:
    """``sum_l G(j w_l) ZOH(j w_l)`` over aliases ``f + l fs`` (the model times the hold)."""
    ls = np.arange(-n_alias, n_alias + 1)
    out = np.empty(f_hz.size, complex)
    for i, f in enumerate(f_hz):
        fl = f + ls * fs
        out[i] = np.sum(plant.response(fl) * hold_response(fl, fs))
    return out


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.abs(b)))


def _shipped() -> list[tuple[str, Zpk, float]]:
    out = []
    for name in ("dws_fsm_h", "dws_fsm_v", "hexapod_h", "hexapod_v"):
        p = load_plant(ROOT / "plants" / f"{name}.yaml").to_zpk()
        out.append((name, p, FS_DWS if name.startswith("dws") else FS_AOCS))
    return out


@pytest.mark.parametrize("name,plant,fs", _shipped(), ids=[s[0] for s in _shipped()])
def test_shipped_plants_match_modified_z_transform(name, plant, fs):
    dp = discretize_plant(plant, fs)
    f = np.geomspace(1e-4 * fs, 0.4999 * fs, 200)
    ref = modified_z_reference(plant, fs, f)
    assert _rel(dp.response(f), ref) < 1e-6
    assert _rel(dp.ss_response(f), ref) < 1e-6
    assert dp.check_rel_error < 1e-8
    # the integer and fractional delay are what the plant says
    assert dp.delay_samples + dp.frac_delay == pytest.approx(plant.delay_s * fs, abs=1e-9)


def test_shipped_10th_order_matches_model_times_hold_alias_sum():
    plant = load_plant(ROOT / "plants" / "dws_fsm_h.yaml").to_zpk()
    assert len(plant.zeros) + len(plant.poles) == 10
    dp = discretize_plant(plant, FS_DWS)
    f = np.array([1.0, 100.0, 1000.0, 1600.0, 5000.0, 9000.0])
    ref = alias_sum(plant, FS_DWS, f)
    # the alias sum converges like 1/n^2 (relative degree 2): ~1e-8 at 2e4 aliases
    assert _rel(dp.response(f), ref) < 1e-6
    # and far below Nyquist the plant times the hold alone is already close
    assert _rel(dp.response(f[:2]), plant.response(f[:2]) * hold_response(f[:2], FS_DWS)) < 1e-4


def test_zpk2ss_route_is_wrong_for_the_10th_order_fit():
    """Regression for issue 15.1: the old zpk2ss route was off by 1e-2..0.5; this one is exact."""
    plant = load_plant(ROOT / "plants" / "dws_fsm_h.yaml").to_zpk()
    A, B, C, D = modal_realization(plant)
    assert np.linalg.cond(A) < 1e6
    f = np.geomspace(1.0, 9000.0, 50)
    h = (C @ np.linalg.solve((1j * 2 * np.pi * f)[:, None, None] * np.eye(A.shape[0]) - A, B))[..., 0, 0] + D[0, 0]
    assert _rel(h, plant.k * 0 + Zpk(plant.zeros, plant.poles, plant.k).response(f)) < 1e-10


def _random_plant(rng: np.random.Generator, order: int, fs: float, max_rel_degree: int | None = None) -> Zpk:
    poles: list[complex] = []
    while len(poles) < order:
        w = 2 * np.pi * fs * 10 ** rng.uniform(-3.5, -0.4)
        if order - len(poles) >= 2 and rng.random() < 0.6:
            zeta = 10 ** rng.uniform(-2, -0.05)
            p = w * (-zeta + 1j * np.sqrt(1 - zeta**2))
            poles += [p, np.conj(p)]
        else:
            poles.append(-w)
    lo = 0 if max_rel_degree is None else max(0, order - max_rel_degree)
    nz = int(rng.integers(lo, order + 1))
    zeros: list[complex] = []
    while len(zeros) < nz:
        w = 2 * np.pi * fs * 10 ** rng.uniform(-3.5, 0.3)
        sign = 1 if rng.random() < 0.3 else -1
        if nz - len(zeros) >= 2 and rng.random() < 0.5:
            zeta = 10 ** rng.uniform(-2, -0.05)
            z = w * (sign * zeta + 1j * np.sqrt(1 - zeta**2))
            zeros += [z, np.conj(z)]
        else:
            zeros.append(sign * w)
    delay = rng.uniform(0, 3.7) / fs
    return Zpk(np.array(zeros), np.array(poles), 10 ** rng.uniform(-3, 3), delay)


@pytest.mark.parametrize("seed", range(16))
def test_random_stable_plants_up_to_order_12(seed):
    """Relative degree <= 3 (what fitted plants have): state space and root factors to 1e-6."""
    rng = np.random.default_rng(seed)
    fs = 1000.0
    order = 1 + seed % 12
    plant = _random_plant(rng, order, fs, max_rel_degree=3)
    dp = discretize_plant(plant, fs)
    f = np.geomspace(1e-4 * fs, 0.4999 * fs, 60)
    ref = modified_z_reference(plant, fs, f)
    assert _rel(dp.ss_response(f), ref) < 1e-6
    assert _rel(dp.response(f), ref) < 1e-6
    assert len(dp.poles_z) == order + dp.delay_samples + (dp.frac_delay > 0)


@pytest.mark.parametrize("seed", range(8))
def test_random_high_relative_degree_state_space_exact(seed):
    """Any relative degree (responses spanning 20 decades): the state space stays exact; the
    root factors may lose relative accuracy where |G_d| is > 1e9 below its peak (warned)."""
    rng = np.random.default_rng(100 + seed)
    fs = 1000.0
    order = 5 + seed
    plant = _random_plant(rng, order, fs)
    A, B, C, D, d, eps = zoh_state_space(plant, fs)
    f = np.geomspace(1e-4 * fs, 0.4999 * fs, 40)
    z = np.exp(2j * np.pi * f / fs)
    h = np.array([(C @ np.linalg.solve(zi * np.eye(A.shape[0]) - A, B))[0, 0] + D[0, 0] for zi in z]) * z**-d
    assert _rel(h, modified_z_reference(plant, fs, f)) < 1e-6
    # the root factors are either accurate, or warned about with the number, or refused
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always", DiscretizationWarning)
        try:
            dp = discretize_plant(plant, fs)
        except ExportError as exc:
            assert "root factors differ" in str(exc)
            return
    if dp.check_rel_error >= 1e-8:
        assert any("root factors differ" in str(x.message) for x in w)
    else:
        assert _rel(dp.response(f), modified_z_reference(plant, fs, f)) < 1e-6


def test_integrator_closed_form_and_extra_delay():
    k, fs = 3.0, 50.0
    dp = discretize_plant(Zpk([], [0.0], k), fs, delay_s=2.0 / fs)
    # k/s behind a ZOH: k T / (z - 1), then z^-2
    assert dp.delay_samples == 2 and dp.frac_delay == 0.0
    f = np.array([0.3, 3.0, 20.0])
    z = np.exp(2j * np.pi * f / fs)
    np.testing.assert_allclose(dp.response(f), k / fs / (z - 1) * z**-2, rtol=1e-12)


def test_first_order_lag_with_fractional_delay_closed_form():
    a, fs, eps = 7.0, 20.0, 0.3
    T = 1 / fs
    dp = discretize_plant(Zpk([], [-a], a, (1 + eps) * T), fs)
    f = np.array([0.01, 1.0, 9.0])
    z = np.exp(2j * np.pi * f / fs)
    rho = np.exp(-a * T)
    # y_k = rho y_{k-1} + (1 - e^{-a(1-eps)T}) u_{k-2} + (e^{-a(1-eps)T} - rho) u_{k-3}
    b0 = 1 - np.exp(-a * (1 - eps) * T)
    b1 = np.exp(-a * (1 - eps) * T) - rho
    ref = (b0 * z**-2 + b1 * z**-3) / (1 - rho / z)
    np.testing.assert_allclose(dp.response(f), ref, rtol=1e-12)


def test_matches_scipy_cont2discrete_without_delay():
    plant = Zpk([-30.0], [-5.0, -50 + 80j, -50 - 80j], 400.0)
    fs = 200.0
    num, den = signal.zpk2tf(plant.zeros, plant.poles, plant.k)
    numd, dend, _ = signal.cont2discrete((num, den), 1 / fs, method="zoh")
    f = np.geomspace(0.01, 99.0, 40)
    _, ref = signal.freqz(numd.ravel(), dend, worN=f, fs=fs)
    assert _rel(discretize_plant(plant, fs).response(f), ref) < 1e-9


def test_biproper_plant_with_fractional_delay():
    plant = Zpk([-20.0, -300.0], [-10.0, -100.0], 2.0, 0.37e-3)
    fs = 1000.0
    f = np.geomspace(0.1, 499.0, 50)
    assert _rel(discretize_plant(plant, fs).response(f), modified_z_reference(plant, fs, f)) < 1e-9


def test_state_space_with_delay_register_and_closed_loop_poles():
    plant = load_plant(ROOT / "plants" / "dws_fsm_v.yaml").to_zpk()
    dp = discretize_plant(plant, FS_DWS, delay_s=1.0 / FS_DWS)
    A, B, C, D = dp.ss(include_delay=True)
    f = np.array([3.0, 300.0, 3000.0])
    z = np.exp(2j * np.pi * f / FS_DWS)
    h = np.array([(C @ np.linalg.solve(zi * np.eye(A.shape[0]) - A, B))[0, 0] + D[0, 0] for zi in z])
    assert _rel(h, dp.response(f)) < 1e-9
    # closed loop with a gain: eigenvalues of A - B K C equal closed_loop_poles of the zpk form
    K = 0.2 / abs(dp.response(np.array([100.0]))[0])
    ev = np.linalg.eigvals(A - K * B @ C)
    dz = dp.to_discrete_zpk()
    cl, _ = closed_loop_poles(type(dz)(dz.zeros_z, dz.poles_z, dz.k * K, dz.fs_hz, 0))
    for p in cl:
        assert np.min(np.abs(ev - p)) < 1e-8


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"plant": Zpk([-1.0, -2.0], [-3.0], 1.0), "fs_hz": 10.0}, "2 zeros > 1 poles"),
        ({"plant": Zpk([], [-3.0], 1.0), "fs_hz": -1.0}, "fs_hz=-1.0"),
        ({"plant": Zpk([], [-3.0], 1.0), "fs_hz": 10.0, "hold": "foh"}, "hold='foh'"),
        ({"plant": Zpk([], [-3.0], 1.0), "fs_hz": 10.0, "delay_s": -1.0}, "expected >= 0"),
    ],
)
def test_bad_input_is_a_clear_error(kwargs, match):
    with pytest.raises(ExportError, match=match):
        discretize_plant(**kwargs)


def test_unknown_keyword_is_an_error():
    with pytest.raises(TypeError):
        discretize_plant(Zpk([], [-3.0], 1.0), 10.0, tau=1.0)
