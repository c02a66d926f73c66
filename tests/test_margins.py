"""Margins and stability on frequency grids, against analytic results and independent references.

References used: closed-form textbook results, roots of characteristic polynomials (numpy.roots on
low-order polynomials), Lambert W for the integrator-plus-delay loop, brute-force dense evaluation,
python-control's ``disk_margins`` and ``pade``.
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import control
import numpy as np
import pytest
from scipy.special import lambertw

from nestdesign.errors import AnalysisError, MarginWarning
from nestdesign.lti.grid import loop_grid
from nestdesign.analysis.margins import (
    MARGIN_KEYS,
    DiscreteZpk,
    Margins,
    closed_loop_poles,
    complementary,
    compute_margins,
    detect_integrators,
    disk_margin_ranges,
    nyquist_encirclements,
    pade_order_for,
    pade_zpk,
    sensitivity,
)
from nestdesign.lti.zpk import Zpk

TWO_PI = 2 * math.pi


def tf_func(num, den, delay_s=0.0):
    """L(f) from polynomial coefficients in s (independent of Zpk)."""

    def L(f):
        s = 1j * TWO_PI * np.asarray(f, dtype=float)
        return np.polyval(num, s) / np.polyval(den, s) * np.exp(-s * delay_s)

    return L


def margins_of(L, f, **kw):
    return compute_margins(f, L(f), L_func=L, **kw)


def dense_min_abs(g, lo, hi, n=400_001):
    f = np.geomspace(lo, hi, n)
    v = np.abs(g(f))
    i = int(np.argmin(v))
    return float(v[i]), float(f[i])


# --------------------------------------------------------------------------- integrator + delay


@pytest.mark.parametrize("k, tau", [(10.0, 0.02), (3.0, 0.1)])
def test_integrator_plus_delay_analytic(k, tau):
    L = tf_func([k], [1, 0], tau)
    f = loop_grid(1e-3, 1e3)
    m = margins_of(L, f, integrators=1)
    # |L| = k/omega -> omega_c = k
    assert m.crossovers_hz == pytest.approx((k / TWO_PI,), rel=1e-10)
    assert m.ugf_hz == pytest.approx(k / TWO_PI, rel=1e-10)
    # phase = -90 - omega tau (deg) -> PM = 90 - k tau
    assert m.phase_margin_deg == pytest.approx(90.0 - math.degrees(k * tau), abs=1e-8)
    # phase crossover: omega tau = pi/2 -> GM = -20 log10(k / omega_pc) = 20 log10(pi / (2 k tau))
    w_pc = math.pi / (2 * tau)
    assert m.phase_crossovers_hz[0] == pytest.approx(w_pc / TWO_PI, rel=1e-10)
    assert m.gain_margins_db[0] == pytest.approx(20 * math.log10(math.pi / (2 * k * tau)), abs=1e-8)
    assert m.gain_margin_db == pytest.approx(m.gain_margins_db[0])
    # the next phase crossovers are at omega tau = pi/2 + 2 pi n
    for n, fp in enumerate(m.phase_crossovers_hz[:3]):
        assert fp == pytest.approx((math.pi / 2 + TWO_PI * n) / tau / TWO_PI, rel=1e-9)
    # extra delay that closes the loop: k (tau + dtau) = pi/2
    assert m.delay_margin_s == pytest.approx(math.pi / (2 * k) - tau, rel=1e-9)
    assert m.stable is True and m.encirclements == 0
    # no model and no P: the count assumes P = 0 and the verdict says so
    assert m.stability_method == "nyquist-grid (P assumed 0)" and m.open_loop_poles_known is False
    # modulus margin: brute force
    mm, fmm = dense_min_abs(lambda x: 1 + L(x), 1e-2, 10 * w_pc / TWO_PI)
    assert m.modulus_margin == pytest.approx(mm, rel=1e-6)
    assert m.modulus_margin_hz == pytest.approx(fmm, rel=1e-3)
    assert m.s_peak_db == pytest.approx(-20 * math.log10(mm), abs=1e-5)


def test_integrator_plus_delay_closed_loop_poles_match_lambert_w():
    k, tau = 10.0, 0.02
    model = Zpk([], [0.0], k, tau)
    f = loop_grid(1e-3, 1e3)
    m = compute_margins(f, model.response(f), rational=model, integrators=1)
    assert m.stability_method == "both" and m.stable is True
    # s + k exp(-s tau) = 0  ->  s tau = W0(-k tau): the rightmost closed-loop pole pair
    s0 = complex(lambertw(-k * tau, 0)) / tau
    p = np.asarray(m.closed_loop_poles)
    nearest = p[np.argmin(np.abs(p - s0))]
    assert abs(nearest - s0) < 1e-5 * abs(s0)  # Padé error (0.5 deg phase tolerance)
    assert max(p.real) == pytest.approx(s0.real, rel=1e-5)


@pytest.mark.parametrize("use_rational", [False, True])
def test_integrator_plus_delay_unstable(use_rational):
    k, tau = 100.0, 0.02  # k tau = 2 > pi/2
    model = Zpk([], [0.0], k, tau)
    f = loop_grid(1e-3, 1e4)
    kw = {"rational": model} if use_rational else {"L_func": model.response}
    m = compute_margins(f, model.response(f), integrators="auto", **kw)
    assert m.integrators == 1
    assert m.stable is False
    assert m.encirclements == -2  # two closed-loop poles in the RHP
    assert m.phase_margin_deg == pytest.approx(90.0 - math.degrees(k * tau), abs=1e-8)
    assert m.phase_margin_deg < 0 and m.gain_margin_db < 0
    assert m.delay_margin_s is None and m.disk_margin == 0.0
    if use_rational:
        s0 = complex(lambertw(-k * tau, 0)) / tau
        assert s0.real > 0
        assert max(np.real(m.closed_loop_poles)) == pytest.approx(s0.real, rel=1e-4)


# --------------------------------------------------------------------------- 2nd order + integrator


@pytest.mark.parametrize(
    "K, zeta, wn, stable", [(20.0, 0.3, 100.0, True), (80.0, 0.3, 100.0, False)]
)
def test_second_order_plus_integrator(K, zeta, wn, stable):
    num, den = [K * wn**2], [1, 2 * zeta * wn, wn**2, 0]
    L = tf_func(num, den)
    f = loop_grid(1e-2, 1e4)
    with warnings.catch_warnings():
        warnings.simplefilter("error", MarginWarning)
        m = margins_of(L, f, integrators=1)
    # |L|^2 = 1: K^2 wn^4 = x ((wn^2 - x)^2 + 4 zeta^2 wn^2 x), x = omega^2
    quad = np.polyadd(np.polymul([-1, wn**2], [-1, wn**2]), [4 * zeta**2 * wn**2, 0])
    cubic = np.polymul([1, 0], quad)
    cubic = np.polysub(cubic, [K**2 * wn**4])
    x = np.sort([r.real for r in np.roots(cubic) if abs(r.imag) < 1e-6 * abs(r) and r.real > 0])
    wc = np.sqrt(x)
    assert np.array(m.crossovers_hz) == pytest.approx(wc / TWO_PI, rel=1e-9)
    pm = [180 - 90 - math.degrees(math.atan2(2 * zeta * wn * w, wn**2 - w**2)) for w in wc]
    assert m.phase_margins_deg == pytest.approx(pm, abs=1e-7)
    # phase crossover exactly at wn, |L(j wn)| = K / (2 zeta wn)
    assert m.phase_crossovers_hz == pytest.approx((wn / TWO_PI,), rel=1e-10)
    assert m.gain_margin_db == pytest.approx(-20 * math.log10(K / (2 * zeta * wn)), abs=1e-8)
    # Routh: stable iff K < 2 zeta wn; cross-check against the characteristic roots
    cl = np.roots(np.polyadd(den, num))
    assert (max(cl.real) < 0) == stable
    assert m.stable is stable
    assert m.encirclements == (0 if stable else -2)
    # T peak and S peak: brute force
    smin, _ = dense_min_abs(lambda q: 1 + L(q), 1e-1, 1e3)
    assert m.modulus_margin == pytest.approx(smin, rel=1e-6)
    fd = np.geomspace(1e-2, 1e4, 400_001)
    tmax = np.max(np.abs(complementary(L(fd))))
    assert m.t_peak_db == pytest.approx(20 * math.log10(tmax), abs=1e-6)


# --------------------------------------------------------------------------- multiple crossovers


def test_multiple_crossovers_collocated_resonance():
    # L = k/s (s^2/wz^2 + s/(Q wz) + 1) / (s^2/wp^2 + s/(Q wp) + 1): |L| rises above 1 near wp
    k, wz, wp, Q = 100.0, 300.0, 400.0, 50.0
    nz = [1 / wz**2, 1 / (Q * wz), 1]
    dp = [1 / wp**2, 1 / (Q * wp), 1]
    num, den = np.polymul([k], nz), np.polymul(dp, [1, 0])
    L = tf_func(num, den)
    f = loop_grid(1e-2, 1e4)
    m = margins_of(L, f, integrators=1)
    # |N(jw)|^2 - |D(jw)|^2 = 0 as a polynomial in w (real coefficients, even)
    def mag2_poly(c):
        jw = np.poly1d([1j, 0])
        p = np.poly1d([0])
        for a in c:
            p = p * jw + a
        return (p * np.poly1d(np.conj(p.coeffs))).coeffs  # |p(jw)|^2 for real w

    d = np.polysub(mag2_poly(num), mag2_poly(den))
    r = np.roots(np.real_if_close(d, tol=1e6).real)
    wc = np.sort([x.real for x in r if abs(x.imag) < 1e-6 * abs(x) and x.real > 0])
    assert len(wc) == 3
    assert np.array(m.crossovers_hz) == pytest.approx(wc / TWO_PI, rel=1e-8)
    pm = [float(((np.degrees(np.angle(L(w / TWO_PI))) + 180 + 180) % 360) - 180) for w in wc]
    assert m.phase_margins_deg == pytest.approx(pm, abs=1e-6)
    # designated UGF = highest-frequency downward crossing; the hint selects another
    assert m.ugf_hz == pytest.approx(wc[2] / TWO_PI, rel=1e-8)
    m_hint = margins_of(L, f, integrators=1, ugf_hint_hz=15.0)
    assert m_hint.ugf_hz == pytest.approx(wc[0] / TWO_PI, rel=1e-8)
    assert m_hint.phase_margin_deg == pytest.approx(pm[0], abs=1e-6)
    # phase never reaches -180: no phase crossover, GM infinite -> null in JSON
    assert m.phase_crossovers_hz == () and m.gain_margin_db == math.inf
    assert json.loads(json.dumps(m.to_dict(), allow_nan=False))["gain_margin_db"] is None
    # stability against the characteristic roots
    assert max(np.roots(np.polyadd(den, num)).real) < 0
    assert m.stable is True
    # delay margin: min over crossovers of PM / omega
    dm = min(math.radians(p) % TWO_PI / w for p, w in zip(pm, wc))
    assert m.delay_margin_s == pytest.approx(dm, rel=1e-8)


# --------------------------------------------------------------------------- conditionally stable


def test_conditionally_stable_loop():
    # L = K (1 + s)^2 / (s^3 (1 + s/100)^2): phase -270 at DC, above -180 between the crossovers
    K = 5.0
    num = np.polymul([K], [1, 2, 1])
    den = np.polymul([1, 0, 0, 0], np.polymul([1 / 100, 1], [1 / 100, 1]))
    L = tf_func(num, den)
    f = loop_grid(1e-3, 1e4)
    m = margins_of(L, f, integrators="auto")
    assert m.integrators == 3
    # phase crossovers: atan(w) - atan(w/100) = 45 deg  ->  w^2 - 99 w + 100 = 0
    w_pc = np.sort(np.roots([1, -99, 100]).real)
    assert np.array(m.phase_crossovers_hz) == pytest.approx(w_pc / TWO_PI, rel=1e-9)
    gms = [-20 * math.log10(abs(L(w / TWO_PI))) for w in w_pc]
    assert m.gain_margins_db == pytest.approx(gms, abs=1e-8)
    assert gms[0] < 0 < gms[1]
    # reported GM: smallest magnitude, sign kept (the lower, negative one here)
    assert m.gain_margin_db == pytest.approx(min(gms, key=abs), abs=1e-8)
    assert m.gain_margin_db < 0
    cl = np.roots(np.polyadd(den, np.concatenate([np.zeros(len(den) - len(num)), num])))
    assert max(cl.real) < 0
    assert m.stable is True and m.encirclements == 0
    # lowering the gain below the lower margin destabilises it: the grid sees that too
    K2 = K * 10 ** (gms[0] / 20) * 0.8
    L2 = tf_func(np.polymul([K2], [1, 2, 1]), den)
    cl2 = np.roots(np.polyadd(den, np.concatenate([np.zeros(2), np.polymul([K2], [1, 2, 1])])))
    assert max(cl2.real) > 0
    m2 = margins_of(L2, f, integrators=3)
    assert m2.stable is False and m2.encirclements == -2


# --------------------------------------------------------------------------- unstable plants, P > 0


def test_open_loop_unstable_plant_needs_P():
    model = Zpk([], [1.0], 2.0)  # L = 2/(s - 1): closed-loop pole at -1
    f = loop_grid(1e-3, 1e3)
    L = model.response(f)
    m_ok = compute_margins(f, L, L_func=model.response, open_loop_rhp_poles=1)
    assert m_ok.stable is True and m_ok.encirclements == 1
    m_bad = compute_margins(f, L, L_func=model.response, open_loop_rhp_poles=0)
    assert m_bad.stable is False
    # a P below the model's own count is corrected from the model (with a note)
    with pytest.warns(MarginWarning, match="the model has 1 unstable poles"):
        m_both = compute_margins(f, L, rational=model, open_loop_rhp_poles=0)
    assert m_both.stable is True and m_both.stability_method == "both"
    assert m_both.open_loop_rhp_poles == 1 and m_both.open_loop_poles_known
    # P defaults to the model's count
    m_auto = compute_margins(f, L, rational=model)
    assert m_auto.stable is True and m_auto.open_loop_rhp_poles == 1
    assert m_both.closed_loop_poles == pytest.approx((-1.0 + 0j,))


@pytest.mark.parametrize("K, n_ccw", [(4.0, 0), (10.0, -2)])
def test_third_order_lag(K, n_ccw):
    # L = K / (s + 1)^3: stable iff K < 8
    L = tf_func([K], [1, 3, 3, 1])
    f = loop_grid(1e-3, 1e3)
    m = margins_of(L, f)
    assert m.encirclements == n_ccw and m.stable is (K < 8)
    assert m.phase_crossovers_hz == pytest.approx((math.sqrt(3) / TWO_PI,), rel=1e-10)
    assert m.gain_margin_db == pytest.approx(20 * math.log10(8 / K), abs=1e-8)


def test_double_integrator_with_lead():
    # L = K (s + 1) / (s^2 (s + 10)), char. s^3 + 10 s^2 + K s + K: stable iff 10 K > K -> all K > 0
    for K in (2.0, 20.0):
        L = tf_func([K, K], [1, 10, 0, 0])
        f = loop_grid(1e-3, 1e4)
        m = margins_of(L, f, integrators="auto")
        assert m.integrators == 2
        assert m.stable is True and m.encirclements == 0
    # with a lag instead of a lead the double integrator is unstable: L = K / (s^2 (s + 1))
    L = tf_func([2.0], [1, 1, 0, 0])
    m = margins_of(L, loop_grid(1e-3, 1e3), integrators=2)
    assert m.stable is False and m.encirclements == -2
    assert max(np.roots([1, 1, 0, 2]).real) > 0


def test_grid_only_measured_data_matches_model():
    """Without L_func (raw FRD): interpolation in log f; close to the refined values."""
    K, zeta, wn = 20.0, 0.3, 100.0
    L = tf_func([K * wn**2], [1, 2 * zeta * wn, wn**2, 0])
    f = loop_grid(1e-2, 1e4, points_per_decade=400)
    m_grid = compute_margins(f, L(f), integrators=1)
    m_model = margins_of(L, f, integrators=1)
    assert m_grid.ugf_hz == pytest.approx(m_model.ugf_hz, rel=1e-4)
    assert m_grid.phase_margin_deg == pytest.approx(m_model.phase_margin_deg, abs=0.01)
    assert m_grid.gain_margin_db == pytest.approx(m_model.gain_margin_db, abs=0.01)
    assert m_grid.modulus_margin == pytest.approx(m_model.modulus_margin, rel=1e-3)
    assert m_grid.modulus_margin >= m_model.modulus_margin  # grid min is never below the truth
    assert m_grid.stable is True


# ------------------------------------------------------------------------ discrete, sharp resonance


def _discrete_resonant_loop(fs=10_000.0, fr=4500.0, Q=500.0, c=0.02, ugf_rad_s=TWO_PI * 100):
    """L(z) = K T/(z-1) z^-1 (1 + c (R(z) - 1)), R: unit-DC-gain Q = 500 resonance."""
    T = 1 / fs
    wr = TWO_PI * fr
    p = wr * (-1 / (2 * Q) + 1j * math.sqrt(1 - 1 / (4 * Q * Q)))
    zp = np.exp(np.array([p, np.conj(p)]) * T)
    Rd = np.real(np.poly(zp))
    Rn = float(np.real((1 - zp[0]) * (1 - zp[1])))
    Nn = (1 - c) * Rd + np.array([0.0, 0.0, c * Rn])
    num = np.polymul([ugf_rad_s * T], Nn)
    den = np.polymul(np.polymul([1, -1], [1, 0]), Rd)

    def L(f):
        z = np.exp(1j * TWO_PI * np.asarray(f, dtype=float) * T)
        return np.polyval(num, z) / np.polyval(den, z)

    return L, num, den, fs


def test_discrete_sharp_resonance_vs_dense_and_python_control():
    L, num, den, fs = _discrete_resonant_loop()
    f = loop_grid(0.1, None, nyquist_hz=fs / 2)
    m = compute_margins(f, L(f), L_func=L, integrators=1, discrete_fs_hz=fs)
    # brute force: fine linear grid over the resonance and a log grid elsewhere
    fd = np.concatenate([np.geomspace(0.1, fs / 2, 50_001), np.linspace(4480, 4510, 300_001)])
    a = np.abs(1 + L(fd))
    i = int(np.argmin(a))
    assert a[i] < 0.05  # the resonance brings the curve close to -1
    assert m.modulus_margin == pytest.approx(a[i], rel=1e-5)
    assert m.modulus_margin <= a[i] * (1 + 1e-12)  # refinement finds a point at least as good
    assert m.modulus_margin_hz == pytest.approx(fd[i], abs=0.01)
    # closed-loop poles inside the unit circle
    assert max(abs(np.roots(np.polyadd(den, num)))) < 1
    assert m.stable is True and m.encirclements == 0
    sys = control.tf(num, den, 1 / fs)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sm_best = control.stability_margins(sys)[2]
        sm_frd = control.stability_margins(sys, method="frd")[2]
    # python-control's minimum of |1 + L| can never be below the true one (brute force above)
    assert min(sm_best, sm_frd) >= a[i] * (1 - 1e-4)
    if control.__version__.startswith("0.10."):
        # 0.10 ('best' -> polynomial method, 'frd' on its default 1000-point grid) misses the
        # minimum by more than an order of magnitude (0.92 and 0.65 against 0.0276)
        assert sm_best > 10 * a[i] and sm_frd > 10 * a[i]


def test_discrete_resonance_found_with_features_and_without_model():
    L, num, den, fs = _discrete_resonant_loop()
    ref = 0.0276022970  # from the dense test above (rel 1e-5)
    f = loop_grid(0.1, None, nyquist_hz=fs / 2, features_hz=[(4500.0, 500.0)], refine=401)
    m = compute_margins(f, L(f), integrators=1, discrete_fs_hz=fs)  # raw data only
    assert m.modulus_margin == pytest.approx(ref, rel=2e-3)


def test_discrete_unstable_and_nyquist_checks():
    L, num, den, fs = _discrete_resonant_loop(ugf_rad_s=TWO_PI * 2000)
    assert max(abs(np.roots(np.polyadd(den, num)))) > 1
    f = loop_grid(0.1, None, nyquist_hz=fs / 2)
    m = compute_margins(f, L(f), L_func=L, integrators=1, discrete_fs_hz=fs)
    assert m.stable is False
    with pytest.raises(AnalysisError, match="Nyquist"):
        compute_margins(f[f < 0.45 * fs], L(f[f < 0.45 * fs]), integrators=1, discrete_fs_hz=fs)
    with pytest.raises(AnalysisError, match="exceeds"):
        ff = loop_grid(0.1, fs)
        compute_margins(ff, L(ff), integrators=1, discrete_fs_hz=fs)


def test_discrete_simple_integrator_analytic():
    # L(z) = a / (z - 1): closed-loop pole 1 - a, stable iff 0 < a < 2; phase crossover at Nyquist
    fs = 100.0
    for a, stable in ((0.5, True), (2.5, False)):
        def L(f, a=a):
            return a / (np.exp(1j * TWO_PI * np.asarray(f) / fs) - 1)

        f = loop_grid(1e-3, None, nyquist_hz=fs / 2)
        m = compute_margins(f, L(f), L_func=L, integrators=1, discrete_fs_hz=fs)
        assert m.stable is stable
        # |L| = a / (2 sin(w T / 2)) = 1
        wc = 2 * fs * math.asin(a / 2) if a < 2 else None
        if wc is not None:
            assert m.ugf_hz == pytest.approx(wc / TWO_PI, rel=1e-10)
            # phase of 1/(e^{jwT}-1) = -pi/2 - wT/2
            assert m.phase_margin_deg == pytest.approx(90 - math.degrees(wc / fs / 2), abs=1e-7)
        # at Nyquist L = -a/2
        assert m.gain_margin_db == pytest.approx(-20 * math.log10(a / 2), abs=1e-6)


# --------------------------------------------------------------------------- disk margin, modulus


def test_disk_margin_closed_form():
    # L = k / (s (s + a)): max |S - 1/2| = sqrt(1 + 4k/a^2)/2 at omega = sqrt(k)
    k, a = 1.0, 1.0
    L = tf_func([k], [1, a, 0])
    f = loop_grid(1e-3, 1e3)
    m = margins_of(L, f, integrators=1)
    alpha = 2 / math.sqrt(1 + 4 * k / a**2)
    assert m.disk_margin == pytest.approx(alpha, rel=1e-10)
    hi = 20 * math.log10((2 + alpha) / (2 - alpha))
    assert m.disk_gain_margin_db == pytest.approx((-hi, hi), rel=1e-9)
    dpm = math.degrees(2 * math.atan(alpha / 2))
    assert m.disk_phase_margin_deg == pytest.approx(dpm, rel=1e-9)


def test_disk_margin_vs_python_control():
    num, den = [20.0 * 1e4], [1, 60.0, 1e4, 0]
    L = tf_func(num, den)
    f = loop_grid(1e-2, 1e4)
    m = margins_of(L, f, integrators=1)
    w = TWO_PI * np.geomspace(1e-2, 1e4, 20_001)
    dm, dgm, dpm = control.disk_margins(control.tf(num, den), w)
    assert m.disk_margin == pytest.approx(dm, rel=1e-5)
    assert m.disk_margin <= dm * (1 + 1e-12)  # the refined max of |S - 1/2| is >= the grid's
    assert m.disk_gain_margin_db[1] == pytest.approx(dgm, rel=1e-5)
    assert m.disk_phase_margin_deg == pytest.approx(dpm, rel=1e-5)


def test_disk_margin_ranges_limits():
    assert disk_margin_ranges(2.0)[0] == (-math.inf, math.inf)
    assert disk_margin_ranges(2.0)[1] == pytest.approx(90.0)
    gm, pm = disk_margin_ranges(0.0)
    assert gm == (0.0, 0.0) and pm == 0.0


def test_modulus_margin_is_inverse_s_peak():
    L = tf_func([50.0], [1, 3, 3, 1])  # K = 50 > 8 would be unstable; use K = 5
    L = tf_func([5.0], [1, 3, 3, 1])
    f = loop_grid(1e-3, 1e2)
    m = margins_of(L, f)
    fd = np.geomspace(1e-3, 1e2, 500_001)
    smax = np.max(np.abs(sensitivity(L(fd))))
    assert m.modulus_margin == pytest.approx(1 / smax, rel=1e-8)
    assert m.s_peak_db == pytest.approx(20 * math.log10(smax), abs=1e-7)
    tmax = np.max(np.abs(complementary(L(fd))))
    assert m.t_peak_db == pytest.approx(20 * math.log10(tmax), abs=1e-7)


# --------------------------------------------------------------------------- Nyquist counting


def test_nyquist_encirclements_circles():
    t = np.linspace(0, TWO_PI, 400, endpoint=False)
    assert nyquist_encirclements(-1 + 0.5 * np.exp(1j * t)) == 1
    assert nyquist_encirclements(-1 + 0.5 * np.exp(-1j * t)) == -1
    t2 = np.linspace(0, TWO_PI, 800, endpoint=False)
    assert nyquist_encirclements(-1 + 0.5 * np.exp(2j * t2)) == 2
    assert nyquist_encirclements(2 + 0.5 * np.exp(1j * t)) == 0
    with pytest.raises(AnalysisError, match="-1"):
        nyquist_encirclements(np.array([-1.0 + 0j, 1.0, 1j]))


def test_detect_integrators():
    f = loop_grid(1e-3, 1e3)
    assert detect_integrators(f, tf_func([1], [1, 1])(f)) == 0
    assert detect_integrators(f, tf_func([1], [1, 1, 0])(f)) == 1
    assert detect_integrators(f, tf_func([1, 1], [1, 10, 0, 0])(f)) == 2
    assert detect_integrators(f, tf_func([1], [1, 0, 0, 0])(f)) == 3


# --------------------------------------------------------------------------- Padé


@pytest.mark.parametrize("order", [1, 3, 6, 12])
def test_pade_matches_python_control(order):
    tau = 0.01
    num, den = control.pade(tau, order)
    f = np.geomspace(0.1, 1000, 301)
    s = 1j * TWO_PI * f
    ref = np.polyval(num, s) / np.polyval(den, s)
    got = pade_zpk(tau, order).response(f)
    assert np.max(np.abs(got - ref)) < 1e-8
    assert np.all(pade_zpk(tau, order).poles.real < 0)


def test_pade_order_meets_phase_tolerance():
    for x in (0.5, 2.0, 8.0, 20.0):
        n = pade_order_for(1.0, x)
        z = pade_zpk(1.0, n).response(np.array([x / TWO_PI]))[0]
        assert abs(math.degrees(np.angle(z * np.exp(1j * x)))) < 0.5
        if n > 1:  # and it is the smallest such order
            z1 = pade_zpk(1.0, n - 1).response(np.array([x / TWO_PI]))[0]
            assert abs(math.degrees(np.angle(z1 * np.exp(1j * x)))) >= 0.5


def test_closed_loop_poles_against_polynomial_roots():
    # L = 5 (s + 2) / (s (s + 1) (s^2 + 0.4 s + 4)); char = den + num
    model = Zpk([-2.0], [0.0, -1.0, -0.2 + 1.98997487j, -0.2 - 1.98997487j], 5.0)
    den = np.real(np.poly(model.poles))
    num = 5.0 * np.real(np.poly(model.zeros))
    ref = np.sort_complex(np.roots(np.polyadd(den, num)))
    got, order = closed_loop_poles(model)
    assert order == 0 and got.size == ref.size
    for r in ref:
        assert np.min(np.abs(got - r)) < 1e-9 * abs(r)
    # conjugate pairs are exact
    assert np.sort_complex(got) == pytest.approx(np.sort_complex(np.conj(got)), abs=0)


# --------------------------------------------------------------------------- API contracts


def test_to_dict_keys_and_json():
    L = tf_func([10.0], [1, 0], 0.02)
    f = loop_grid(1e-3, 1e3)
    m = margins_of(L, f, integrators=1)
    d = m.to_dict()
    assert tuple(d) == MARGIN_KEYS
    assert set(d) == {
        "ugf_hz", "crossovers_hz", "phase_margin_deg", "phase_margins_deg", "gain_margin_db",
        "gain_margins_db", "phase_crossovers_hz", "delay_margin_s", "modulus_margin",
        "modulus_margin_hz", "s_peak_db", "s_peak_hz", "t_peak_db", "t_peak_hz", "disk_margin",
        "disk_gain_margin_db", "disk_phase_margin_deg", "stable", "stability_method",
        "encirclements", "open_loop_rhp_poles", "open_loop_poles_known", "stability_detail",
        "f_min_hz", "f_max_hz",
    }
    back = json.loads(json.dumps(d, allow_nan=False))
    assert back["ugf_hz"] == pytest.approx(10 / TWO_PI)
    assert back["stable"] is True and back["encirclements"] == 0
    assert back["f_min_hz"] == 1e-3 and back["f_max_hz"] == 1e3
    # a loop with no crossover and no phase crossover: nulls, still valid JSON
    m0 = compute_margins(f, 0.5 / (1 + 1j * f))
    d0 = json.loads(json.dumps(m0.to_dict(), allow_nan=False))
    assert d0["ugf_hz"] is None and d0["phase_margin_deg"] is None
    assert d0["gain_margin_db"] is None and d0["delay_margin_s"] is None
    assert m0.delay_margin_s == math.inf and m0.crossovers_hz == ()
    assert d0["disk_gain_margin_db"] == [None, None]
    assert isinstance(m0, Margins)


def test_bad_inputs_raise():
    f = loop_grid(1e-2, 1e2)
    L = 1 / (1j * f)
    with pytest.raises(TypeError):
        compute_margins(f, L, bogus=1)
    with pytest.raises(AnalysisError, match="strictly increasing"):
        compute_margins(f[::-1], L)
    with pytest.raises(AnalysisError, match="shape"):
        compute_margins(f, L[:-1])
    with pytest.raises(AnalysisError, match="finite"):
        compute_margins(f, np.where(f > 1, np.nan, L))
    with pytest.raises(AnalysisError, match="integrators"):
        compute_margins(f, L, integrators=-1)
    with pytest.raises(AnalysisError, match="open_loop_rhp_poles"):
        compute_margins(f, L, open_loop_rhp_poles=1.5)
    with pytest.raises(AnalysisError, match="discrete_fs_hz"):
        compute_margins(f, L, rational=DiscreteZpk([], [1.0], 0.1, fs_hz=1e3))
    with pytest.raises(AnalysisError, match="differs"):
        compute_margins(f, L, rational=DiscreteZpk([], [1.0], 0.1, fs_hz=1e3), discrete_fs_hz=200.0)
    with pytest.raises(AnalysisError, match="rational"):
        compute_margins(f, L, rational="1/s")
    assert issubclass(AnalysisError, ValueError)


def test_warnings():
    f = loop_grid(1e-2, 1e2)
    with pytest.warns(MarginWarning, match="grid end"):
        compute_margins(f, 1e3 / (1j * TWO_PI * f), integrators=1)
    with pytest.warns(MarginWarning, match="integrators"):
        compute_margins(f, 1e3 / (1j * TWO_PI * f) ** 2 / (1 + 1j * f / 10) ** 2)


# ------------------------------------------------------------------------- discrete rational models


def test_discrete_rational_poles_exact_delay():
    # L(z) = a z^-d / (z - 1): characteristic z^(d+1) - z^d + a = 0
    fs = 1000.0
    for a, d in ((0.3, 2), (0.9, 2), (0.5, 0)):
        model = DiscreteZpk([], [1.0], a, fs_hz=fs, delay_samples=d)
        f = loop_grid(1e-2, None, nyquist_hz=fs / 2)
        m = compute_margins(f, model.response(f), rational=model, integrators=1, discrete_fs_hz=fs)
        ref = np.roots(np.concatenate([[1.0, -1.0], np.zeros(d - 1 if d else 0), [a]])
                       if d else [1.0, a - 1.0])
        stable = bool(max(abs(ref)) < 1)
        assert m.stability_method == "both" and m.stable is stable
        assert (m.encirclements == 0) is stable  # the grid agrees
        for r in ref:
            assert np.min(np.abs(np.asarray(m.closed_loop_poles) - r)) < 1e-9


def test_discrete_loop_with_continuous_model_keeps_grid_verdict():
    # sampled loop: continuous integrator k/s seen through a ZOH + 1 sample, vs its continuous Zpk
    fs, k = 100.0, 2 * math.pi * 8.0  # ugf 8 Hz at fs = 100 Hz: stable sampled and continuous
    T = 1 / fs

    def Ld(f):
        z = np.exp(1j * TWO_PI * np.asarray(f) * T)
        return k * T / (z - 1) / z

    cont = Zpk([], [0.0], k, 1.5 * T)  # hold + one sample ~ 1.5 T of delay
    f = loop_grid(1e-2, None, nyquist_hz=fs / 2)
    m = compute_margins(f, Ld(f), L_func=Ld, rational=cont, integrators=1, discrete_fs_hz=fs)
    assert m.stable is True and m.stability_method == "nyquist-grid"
    assert max(np.real(m.closed_loop_poles)) < 0
    # a gain at which the sampled loop is unstable while the 1.5 T model still claims stability
    # (z^2 - z + kT = 0 leaves the unit circle at kT = 1; the continuous model at k 1.5 T = pi/2)
    k2 = 1.02 * fs
    assert k2 * 1.5 * T < math.pi / 2

    def Ld2(f):
        z = np.exp(1j * TWO_PI * np.asarray(f) * T)
        return k2 * T / (z - 1) / z

    with pytest.warns(MarginWarning, match="reporting the grid"):
        m2 = compute_margins(f, Ld2(f), L_func=Ld2, rational=Zpk([], [0.0], k2, 1.5 * T),
                             integrators=1, discrete_fs_hz=fs)
    assert max(abs(np.roots([1.0, -1.0, k2 * T]))) > 1
    assert m2.stable is False


def test_discrete_zero_at_nyquist_is_moved():
    # Tustin integrator k T/2 (z + 1)/(z - 1) is exactly 0 at Nyquist
    fs, k = 1000.0, 2 * math.pi * 20
    T = 1 / fs

    def L(f):
        z = np.exp(1j * TWO_PI * np.asarray(f) * T)
        return k * T / 2 * (z + 1) / (z - 1) / z

    f = loop_grid(1e-2, None, nyquist_hz=fs / 2)
    h = L(f)
    h[-1] = 0.0  # exact zero (rounding leaves ~1e-17)
    m = compute_margins(f, h, L_func=L, integrators=1, discrete_fs_hz=fs)
    assert m.stable is True
    assert m.f_max_hz == pytest.approx(fs / 2 * (1 - 1e-6))
    assert m.ugf_hz == pytest.approx(20.0, rel=0.01)
    # closed loop: z^2 - z + kT/2 (z + 1) = 0
    assert max(abs(np.roots([1.0, -1.0 + k * T / 2, k * T / 2]))) < 1


# --------------------------------------------------------------------------- real SR785 data

REALDATA = Path(__file__).resolve().parents[1].parent / "shared" / "realdata" / "sr785"


def test_real_sr785_open_loop_matches_python_control_frd():
    """Measured open loop (SR785, 100 points, 30 Hz-100 kHz): raw-grid margins vs python-control."""
    path = REALDATA / "gautamvenugopalan_labutils_CM_OL.dat"
    assert path.exists(), f"{path}: the real SR785 file (../shared/realdata) is missing"
    from nestdesign.io import read_response

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the reader reports the dropped wrap row
        r = read_response(path)
    m = compute_margins(r.f_hz, r.h, integrators="auto")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, sm, wpc, wgc, wms = control.stability_margins(
            control.frd(r.h, TWO_PI * r.f_hz), returnall=True)
    assert len(m.crossovers_hz) == len(wgc) == 1
    # python-control interpolates with splines, nestdesign linearly in (ln f, ln|L|, phase):
    # on a 100-point sweep they agree to 0.05 % in UGF and 0.1 deg in PM
    assert m.ugf_hz == pytest.approx(wgc[0] / TWO_PI, rel=5e-4)
    assert m.phase_margin_deg == pytest.approx(pm[0], abs=0.1)
    # the modulus margin on raw data is the grid minimum of |1 + L|
    assert m.modulus_margin == np.min(np.abs(1 + r.h))
    assert m.modulus_margin == pytest.approx(np.min(sm), rel=2e-3)
    assert m.integrators == 2 and m.stable is True and m.encirclements == 0


# --------------------------------------------------------------------------- randomised verdicts


def _random_continuous_loop(rng):
    n_int = int(rng.integers(0, 3))
    poles, P = [], 0
    for _ in range(int(rng.integers(1, 5))):
        w = 10 ** rng.uniform(-1, 2)
        sign = -1 if rng.random() < 0.88 else 1
        if rng.random() < 0.4:
            z = rng.uniform(0.02, 0.9)
            poles += [w * (sign * z + 1j * math.sqrt(1 - z * z)),
                      w * (sign * z - 1j * math.sqrt(1 - z * z))]
            P += 2 if sign > 0 else 0
        else:
            poles.append(sign * w)
            P += 1 if sign > 0 else 0
    zeros = [(-1 if rng.random() < 0.8 else 1) * 10 ** rng.uniform(-1, 2)
             for _ in range(int(rng.integers(0, len(poles) + n_int)))]
    k = 10 ** rng.uniform(-2, 3) * (1 if rng.random() < 0.9 else -1)
    return Zpk(zeros, poles + [0.0] * n_int, k), n_int, P


def test_random_continuous_loops_grid_verdict_matches_characteristic_roots():
    """Nyquist count (integrators, RHP open-loop poles, negative gains) vs numpy.roots."""
    from nestdesign.lti.grid import feature_frequencies

    rng = np.random.default_rng(20261214)
    checked = n_unstable = 0
    for _ in range(80):
        model, n_int, P = _random_continuous_loop(rng)
        char = np.polyadd(np.real(np.poly(model.poles)), model.k * np.real(np.poly(model.zeros)))
        rmax = float(np.max(np.roots(char).real))
        if abs(rmax) < 1e-6:
            continue
        f = loop_grid(1e-4, 1e5, features_hz=feature_frequencies(model))
        with warnings.catch_warnings():
            warnings.simplefilter("error", MarginWarning)  # and no reliability warning either
            m = compute_margins(f, model.response(f), L_func=model.response, integrators=n_int,
                                open_loop_rhp_poles=P)
        assert m.stable is (rmax < 0)
        n_rhp = int(np.sum(np.roots(char).real > 0))
        assert P - m.encirclements == n_rhp
        checked += 1
        n_unstable += rmax > 0
    assert checked > 70 and 10 < n_unstable < checked - 10


def test_random_discrete_loops_grid_verdict_matches_characteristic_roots():
    rng = np.random.default_rng(7)
    fs = 1000.0
    checked = n_unstable = 0
    for _ in range(80):
        n_int = int(rng.integers(0, 3))
        poles, P = [], 0
        for _ in range(int(rng.integers(1, 4))):
            r = rng.uniform(0.2, 1.0) if rng.random() < 0.9 else rng.uniform(1.05, 1.5)
            th = rng.uniform(0.01, math.pi - 0.01)
            if rng.random() < 0.5:
                poles += [r * np.exp(1j * th), r * np.exp(-1j * th)]
                P += 2 if r > 1 else 0
            else:
                poles.append(r * (1 if rng.random() < 0.7 else -1))
                P += 1 if r > 1 else 0
        zeros = list(rng.uniform(-1.5, 1.5, int(rng.integers(0, len(poles) + n_int + 1))))
        d = int(rng.integers(0, 3))
        k = 10 ** rng.uniform(-3, 1) * (1 if rng.random() < 0.9 else -1)
        model = DiscreteZpk(zeros, poles + [1.0] * n_int, k, fs, d)
        den = np.real(np.poly(np.concatenate([model.poles_z, np.zeros(d)])))
        rts = np.roots(np.polyadd(den, k * np.real(np.poly(model.zeros_z))))
        if abs(np.max(np.abs(rts)) - 1) < 1e-6:
            continue
        f = loop_grid(1e-3, None, nyquist_hz=fs / 2)
        with warnings.catch_warnings():
            warnings.simplefilter("error", MarginWarning)
            m = compute_margins(f, model.response(f), L_func=model.response, integrators=n_int,
                                open_loop_rhp_poles=P, discrete_fs_hz=fs)
        stable = bool(np.max(np.abs(rts)) < 1)
        assert m.stable is stable
        assert P - m.encirclements == int(np.sum(np.abs(rts) > 1))
        checked += 1
        n_unstable += not stable
    assert checked > 70 and 10 < n_unstable < checked - 10


def test_discrete_phase_crossover_at_nyquist_only_when_real_and_negative():
    fs = 100.0
    T = 1 / fs

    def tustin(f):  # k T/2 (z + 1)/(z - 1): ~0 at Nyquist, phase -90 deg: no phase crossover
        z = np.exp(1j * TWO_PI * np.asarray(f) * T)
        return 0.5 * (z + 1) / (z - 1)

    f = loop_grid(1e-2, None, nyquist_hz=fs / 2)
    m = compute_margins(f, tustin(f), L_func=tustin, integrators=1, discrete_fs_hz=fs)
    assert m.phase_crossovers_hz == () and m.gain_margin_db == math.inf

    def delayed(f):  # 0.5 / (z - 1) / z: at Nyquist L = +0.25 (phase crossover elsewhere)
        z = np.exp(1j * TWO_PI * np.asarray(f) * T)
        return 0.5 / (z - 1) / z

    m2 = compute_margins(f, delayed(f), L_func=delayed, integrators=1, discrete_fs_hz=fs)
    # phase -90 - 1.5 w T = -180 at w T = pi/3; |L| = 0.5 / (2 sin(pi/6)) = 0.5
    assert m2.phase_crossovers_hz == pytest.approx((fs / 6,), rel=1e-10)
    assert m2.gain_margin_db == pytest.approx(20 * math.log10(2), abs=1e-9)
    # the grid ending just below Nyquist, no model: the last value is taken as the Nyquist value
    g = f.copy()
    g[-1] = fs / 2 * (1 - 1e-4)
    m3 = compute_margins(g, (lambda x: 0.5 / (np.exp(1j * TWO_PI * x * T) - 1))(g), integrators=1,
                         discrete_fs_hz=fs)
    assert m3.phase_crossovers_hz == (fs / 2,)
    assert m3.gain_margin_db == pytest.approx(20 * math.log10(4), abs=1e-6)


def test_pure_integrator_delay_margin_and_infinite_gm():
    k = 7.0
    L = tf_func([k], [1, 0])
    m = margins_of(L, loop_grid(1e-3, 1e4), integrators=1)
    assert m.phase_margin_deg == pytest.approx(90.0, abs=1e-9)
    assert m.delay_margin_s == pytest.approx(math.pi / (2 * k), rel=1e-10)
    assert m.gain_margin_db == math.inf and m.phase_crossovers_hz == ()
    assert m.disk_margin == pytest.approx(2.0, rel=1e-9)  # |S - 1/2| = 1/2 on the whole axis
    assert m.disk_gain_margin_db == (-math.inf, math.inf)


@pytest.mark.parametrize("k_tau, stable", [(1.55, True), (1.59, False)])
def test_delay_loop_near_the_stability_boundary(k_tau, stable):
    # k/s e^{-s tau} is stable iff k tau < pi/2 = 1.5708: PM = +1.2 deg and -1.1 deg here
    k = 20.0
    model = Zpk([], [0.0], k, k_tau / k)
    f = loop_grid(1e-3, 1e4)
    m = compute_margins(f, model.response(f), rational=model, integrators=1)
    assert m.stable is stable and m.encirclements == (0 if stable else -2)
    assert m.phase_margin_deg == pytest.approx(90 - math.degrees(k_tau), abs=1e-8)
    s0 = complex(lambertw(-k_tau, 0)) / (k_tau / k)  # rightmost exact root
    assert (s0.real < 0) is stable
    assert max(np.real(m.closed_loop_poles)) == pytest.approx(s0.real, abs=1e-3 * abs(s0))
