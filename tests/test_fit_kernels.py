"""Fitting kernels as pure functions: vector fitting, numerator LS, NLS Jacobian, weights,
order tests and delay parsing, each against an independent reference."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from nestdesign import FitError, FrequencyResponse
from nestdesign.fit.delay import delay_grid, parse_delay
from nestdesign.fit.nls import refine
from nestdesign.fit.order import Candidate, choose, runs_z
from nestdesign.fit.vectfit import numerator_for_poles, vectfit_poles
from nestdesign.fit.weights import data_weights, estimate_noise_sigma
from nestdesign.lti.zpk import zpk_response

from fit_helpers import TWO_PI, pair

F = np.geomspace(0.1, 1e5, 400)  # six decades
W0 = TWO_PI * np.sqrt(F[0] * F[-1])
S = 1j * TWO_PI * F / W0


def _truth():
    z = np.array([-TWO_PI * 50.0, TWO_PI * 3e3])
    p = np.array([-TWO_PI * 1.0, *pair(1000.0, 50.0), -TWO_PI * 2e4])
    return z, p, 1e6


def test_vector_fit_and_numerator_are_exact_on_noise_free_data():
    z, p, k = _truth()
    h = zpk_response(z, p, k, F)
    wt = 1 / np.abs(h)
    poles = vectfit_poles(S, h, wt, 4, proper=False)
    np.testing.assert_allclose(np.sort_complex(poles * W0), np.sort_complex(p), rtol=1e-7)
    zeros, kn = numerator_for_poles(S, h, wt, poles, 2)
    np.testing.assert_allclose(np.sort_complex(zeros * W0), np.sort_complex(z), rtol=1e-7)
    assert kn * W0**2 == pytest.approx(k, rel=1e-7)



def _residual_of(st, h, sig):
    """The weighted log residual of ``refine`` written out again from nls' own pieces (unpack, roots,
    log_residual): an independent reference for its Jacobian and its bounded solution."""
    from nestdesign.fit import nls

    def fun(xx):
        zr, zc, pr, pc, g, t = nls._unpack(xx, st)
        ze, po = nls._roots(zr, zc, pr, pc)
        r = nls.log_residual(S, np.log(h), ze, po, np.exp(g), t) / sig
        return np.concatenate([r.real, r.imag])

    return fun


def test_nls_jacobian_matches_finite_differences_and_recovers_delay():
    z, p, k = _truth()
    tau = 1e-5
    h = zpk_response(z, p, k, F, tau)
    sig = np.full(F.size, 0.01)
    start_z, start_p = z * 1.05 / W0, p * np.array([1.1, 1.02, 1.02, 0.9]) / W0
    res = refine(S, h, sig, start_z, start_p, k / W0**2 * 0.8, tau=0.5 * tau * W0,
                 tau_bounds=(0.0, 1e-3 * W0))
    assert res.chi2 < 1e-12
    assert res.tau / W0 == pytest.approx(tau, rel=1e-6)
    np.testing.assert_allclose(np.sort_complex(res.poles * W0), np.sort_complex(p), rtol=1e-6)
    # analytic Jacobian at the optimum vs central differences of the residual
    x = res.x
    st = res.structure

    fun = _residual_of(st, h, sig)

    eps = 1e-6
    num = np.column_stack([(fun(x + eps * e) - fun(x - eps * e)) / (2 * eps) for e in np.eye(x.size)])
    np.testing.assert_allclose(res.jac, num, rtol=1e-4, atol=1e-4 * np.abs(num).max())



def test_nls_delay_held_at_its_bound_matches_the_bounded_trust_region_solution():
    """True delay 1e-5 s outside the bounds (0, 4e-6 s): the result sits on the bound with the
    chi2 of scipy's bounded trust-region solver on the same residual."""
    from scipy.optimize import least_squares

    from nestdesign.fit import nls

    z, p, k = np.array([]), np.array([-TWO_PI * 30.0]), 2e3  # no root can mimic the delay
    h = zpk_response(z, p, k, F, 1e-5)
    sig = np.full(F.size, 0.01)
    hi = 4e-6 * W0
    res = refine(S, h, sig, z / W0, p / W0, k / W0, tau=0.5 * hi, tau_bounds=(0.0, hi))
    assert res.tau == pytest.approx(hi, rel=1e-12)
    st = res.structure

    fun = _residual_of(st, h, sig)

    x0 = nls._pack(z / W0, p / W0, k / W0, 0.5 * hi, st)
    lo_b, hi_b = np.full(x0.size, -np.inf), np.full(x0.size, np.inf)
    lo_b[-1], hi_b[-1] = 0.0, hi
    ref = least_squares(fun, x0,
                        bounds=(lo_b, hi_b), method="trf", x_scale="jac", xtol=1e-12,
                        ftol=1e-12, gtol=1e-12, max_nfev=2000)
    assert ref.x[-1] == pytest.approx(hi, rel=1e-6)
    assert res.chi2 == pytest.approx(2 * ref.cost, rel=1e-6)


def test_bendat_piersol_and_variance_weights():
    f = np.geomspace(1, 100, 20)
    h = np.full(f.size, 2.0 + 0j)
    g2 = np.linspace(0.5, 0.99, f.size)
    w = data_weights(FrequencyResponse(f, h, coherence=g2, averages=8), floor=0.0)
    np.testing.assert_allclose(w.sigma, np.sqrt((1 - g2) / (16 * g2)))
    wf = data_weights(FrequencyResponse(f, h, coherence=g2, averages=8), floor=0.05)
    np.testing.assert_allclose(wf.sigma, np.hypot(np.sqrt((1 - g2) / (16 * g2)), 0.05))
    np.testing.assert_allclose(wf.stat_sigma, w.sigma)
    assert w.kind == "coherence" and w.absolute
    nv = np.full(f.size, 2e-4)
    w = data_weights(FrequencyResponse(f, h, normalized_variance=nv), floor=0.0)
    np.testing.assert_allclose(w.sigma, 0.01)
    var = np.full(f.size, 8e-4)  # |dh|^2 = 8e-4 -> |dh/h|^2 = 2e-4 -> per quadrature 1e-4
    w = data_weights(FrequencyResponse(f, h, variance=var), floor=0.0)
    np.testing.assert_allclose(w.sigma, 0.01)
    w = data_weights(FrequencyResponse(f, h))
    assert w.kind == "estimated" and not w.absolute
    with pytest.raises(FitError, match="coherence"):
        data_weights(FrequencyResponse(f, h), "coherence")


def test_noise_floor_estimate_recovers_known_sigma():
    z, p, k = _truth()
    h = zpk_response(z, p, k, F)
    rng = np.random.default_rng(2)
    sigma = 0.02
    hn = h * np.exp(sigma * (rng.standard_normal(F.size) + 1j * rng.standard_normal(F.size)))
    assert estimate_noise_sigma(hn) == pytest.approx(sigma, rel=0.15)


def test_runs_test_matches_normal_approximation_and_choose_prefers_smallest():
    rng = np.random.default_rng(0)
    zs = [runs_z(rng.standard_normal(500)) for _ in range(300)]
    assert abs(np.mean(zs)) < 0.2 and 0.8 < np.std(zs) < 1.2
    assert stats.kstest(zs, "norm").pvalue > 0.001
    trend = np.sin(np.linspace(0, 3, 500))
    assert runs_z(trend) < -10
    small = Candidate(0, 2, 3, 400.0, 397, 0.1, None)
    big = Candidate(1, 3, 5, 380.0, 395, 0.1, None)
    assert choose([big, small])[0] is small
    bad = Candidate(0, 1, 2, 4e4, 398, -20.0, None)
    assert choose([bad])[1] is False


def test_delay_parsing():
    f = np.geomspace(1, 1000, 10)
    assert parse_delay(None, f, 0.0).fixed and parse_delay("none", f, 0.0).hi == 0
    d = parse_delay("auto", f, -20.0)
    assert d.lo == 0 and d.hi == pytest.approx((20 + TWO_PI) / (TWO_PI * 1000))
    assert parse_delay(1e-3, f, 0).mode == "fixed"
    assert parse_delay((1e-4, 2e-4), f, 0).mode == "bounds"
    g = delay_grid(d)
    assert g[0] == 0 and g[-1] == pytest.approx(d.hi) and np.all(np.diff(g) > 0)
    for bad in ("later", -1.0, (2e-4, 1e-4)):
        with pytest.raises(FitError, match="delay"):
            parse_delay(bad, f, 0.0)
