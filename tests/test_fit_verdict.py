"""Verdicts, weights and starts: good / usable / failed with the numbers that justify them,
spikes de-weighted and listed, weights that are too large named, the weighted AAA start."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from nestdesign import FitError, FitQualityWarning, FrequencyResponse
from nestdesign.fit import fit_plant
from nestdesign.fit.aaa import aaa_fit
from nestdesign.fit.result import root_flags
from nestdesign.fit.verdict import judge, systematic_error, worst_band
from nestdesign.fit.weights import estimate_local_sigma, find_outliers
from nestdesign.lti.zpk import zpk_response

from fit_helpers import TWO_PI, pair, synthetic

F = np.geomspace(1.0, 1e4, 120)


def test_weighted_aaa_recovers_a_rational_function_and_stops_at_the_noise_floor():
    poles = np.array(pair(30.0, 8.0) + [-TWO_PI * 800.0])
    zeros = np.array([-TWO_PI * 200.0])
    w0 = TWO_PI * 100.0
    s = 1j * TWO_PI * F / w0
    h = zpk_response(zeros, poles, 1e6, F)
    m = aaa_fit(s, h, np.full(F.size, 1e4) / np.abs(h), max_pairs=6)  # sigma = 1e-4
    got = np.sort_complex(m.poles * w0)
    assert got.size == 3
    np.testing.assert_allclose(got, np.sort_complex(poles), rtol=1e-4)
    np.testing.assert_allclose(m.zeros * w0, zeros, rtol=1e-4)
    assert m.wrms <= 1.0
    # a degree cap is honoured and the error it leaves is reported
    m2 = aaa_fit(s, h, np.full(F.size, 1e4) / np.abs(h), max_pairs=1)
    assert m2.n_support == 2 and m2.wrms > 1.0


def test_systematic_error_ignores_white_noise_but_not_a_smooth_misfit():
    rng = np.random.default_rng(1)
    sig = np.full(200, 0.05)
    noise = sig * (rng.standard_normal(200) + 1j * rng.standard_normal(200))
    assert systematic_error(noise, sig).max() < 0.02  # scatter averages out
    bump = noise + 0.3 * np.exp(-0.5 * ((np.arange(200) - 150) / 6.0) ** 2)
    se = systematic_error(bump, sig)
    assert np.expm1(0.15) < se.max() < np.expm1(0.3)
    lo, hi = worst_band(np.arange(200.0), se)
    assert lo < 150 < hi and hi - lo < 30


def test_judge_good_usable_failed_and_low_chi2():
    f = np.geomspace(1, 1e3, 60)
    sig = np.full(60, 0.01)
    r = np.zeros(60, complex)
    v = judge(f, r, sig, chi2_dof=1.0, passes=True, weights_kind="coherence", meaningful=True,
              stat_dominates=True)
    assert v.verdict == "good"
    r2 = r + 0.08 * (f > 300)
    v = judge(f, r2, sig, chi2_dof=30.0, passes=False, weights_kind="coherence",
              meaningful=True, stat_dominates=True)
    assert v.verdict == "usable" and "Hz" in v.detail
    assert v.systematic_max == pytest.approx(np.expm1(0.08 - 3 * 0.01 * np.sqrt(2 / 5)), rel=1e-6)
    assert v.worst_band_hz[0] > 250
    v = judge(f, r + 0.5 * (f > 300), sig, chi2_dof=900.0, passes=False,
              weights_kind="coherence", meaningful=True, stat_dominates=True)
    assert v.verdict == "failed"
    # where the model still serves is named: below 300 Hz (one bad point in a 5-point mean of
    # 0.5 / 5 = 10 % stays within 20 %)
    n_ok = int(np.sum(f < 300))
    assert f"within 20% only at 1-{f[n_ok - 1]:.4g} Hz ({n_ok} of 60 points)" in v.detail
    # ... but not where the noise could hide a 20 % error
    v = judge(f, r + 0.5 * (f > 300), np.where(f < 300, 0.5, 0.01), chi2_dof=900.0,
              passes=False, weights_kind="coherence", meaningful=True, stat_dominates=True)
    assert v.verdict == "failed" and "within 20%" not in v.detail
    v = judge(f, r, sig, chi2_dof=0.04, passes=True, weights_kind="coherence", meaningful=True,
              stat_dominates=True)
    assert v.weights_too_large_by == pytest.approx(5.0)
    v = judge(f, r, sig, chi2_dof=0.04, passes=True, weights_kind="coherence", meaningful=True,
              stat_dominates=False)  # the systematic floor dominates: no blame on the weights
    assert v.weights_too_large_by is None


def test_weights_too_large_warns_with_the_factor():
    resp, _ = synthetic([], [-TWO_PI * 100.0], TWO_PI * 100.0, F, coherence=0.999, seed=3)
    sig = np.full(F.size, 10 * np.sqrt(0.001 / (20 * 0.999)))  # 10x the true noise
    with pytest.warns(FitQualityWarning, match=r"too large by ~\d+(\.\d)?x"):
        fit_plant(resp, weights=sig, delay=None, floor=0.0)


def test_spike_is_deweighted_and_listed_and_the_fit_survives_it():
    resp, truth = synthetic([], pair(40.0, 3.0), (TWO_PI * 40) ** 2, F, coherence=0.9999, seed=4)
    h = resp.h.copy()
    i = int(np.argmin(np.abs(F - 50.0)))  # a mains line
    h[i] *= 3.0 * np.exp(0.7j)
    bad = FrequencyResponse(F, h, coherence=resp.coherence, averages=resp.averages)
    _, recs = find_outliers(F, h, np.full(F.size, 3e-3))
    assert [round(r["f_hz"], 6) for r in recs] == [round(float(F[i]), 6)]
    m = fit_plant(bad, delay=None)
    assert [d["f_hz"] for d in m.stats.deweighted] == [pytest.approx(F[i])]
    rel = np.abs(m.response(F) / truth - 1)
    assert np.median(rel) < 5e-3 and m.poles.size == 2
    assert "de-weighted 1 point" in str(m)


def test_estimated_floor_cannot_absorb_a_misfit_in_a_sparse_region():
    # noisy data, then sparse points over a steep roll-off: their second differences are
    # curvature (positively correlated), not noise; where the noise really is larger (the
    # first decade), the estimate follows it
    rng = np.random.default_rng(3)
    f = np.concatenate([np.geomspace(1, 100, 80), np.geomspace(150, 5000, 12)])
    h = zpk_response([], pair(200.0, 1.0) + pair(400.0, 1.0), (TWO_PI * 200) ** 2 * (TWO_PI * 400) ** 2, f)
    sig_true = np.where(f < 2.5, 0.05, 0.005)
    hn = h * np.exp(sig_true * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)))
    sig = estimate_local_sigma(hn)
    assert np.median(sig[f > 150]) < 2.5 * 0.005
    assert 0.4 * 0.05 < np.median(sig[f < 2]) < 2 * 0.05


def test_root_flags_name_duplicates_q_cap_and_far_roots():
    p = np.array(pair(10.0, 50.0) + pair(10.0001, 50.0) + [-TWO_PI * 1e6])
    flags = root_flags(np.array([], complex), p, (1.0, 1e3), q_max=50.0)
    text = " | ".join(flags)
    assert "duplicate pole at 10 Hz" in text
    assert "at the Q cap 50" in text
    assert "far outside the band" in text and "1e+06 Hz" in text


def test_failed_fit_raises_after_warning_and_accept_returns_it():
    rng = np.random.default_rng(0)
    f = np.geomspace(1, 1e3, 80)
    h = np.exp(3j * rng.standard_normal(f.size)) * (1 + 10 * rng.random(f.size))
    resp = FrequencyResponse(f, h, coherence=np.full(f.size, 0.99999), averages=10)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(FitError):
            fit_plant(resp, order=(0, 1))
        m = fit_plant(resp, order=(0, 1), accept_failed=True)
    assert m.stats.verdict == "failed"


def test_repair_removes_a_duplicate_pole_zero_pair_the_data_do_not_need():
    from nestdesign.fit.delay import parse_delay
    from nestdesign.fit.nls import refine
    from nestdesign.fit.problem import Problem
    from nestdesign.fit.repair import degenerate, repair
    from nestdesign.fit.search import candidate

    poles = np.array(pair(100.0, 5.0) + [-TWO_PI * 1000.0])
    resp, h0 = synthetic([], poles, 1e8, F, coherence=0.9999, seed=3)
    w0 = TWO_PI * np.sqrt(F[0] * F[-1])
    s = 1j * TWO_PI * F / w0
    sig = np.full(F.size, float(np.sqrt((1 - 0.9999) / (2 * 10 * 0.9999))))
    prob = Problem(s, resp.h, sig, w0, True, parse_delay(None, F, 0.0), 2 * F.size)
    # the true model plus a duplicate of its resonance cancelled by a zero pair beside it
    extra_p, extra_z = np.array(pair(100.2, 5.0)), np.array(pair(100.4, 5.0))
    start_p = np.concatenate([poles, extra_p]) / w0
    res = refine(s, resp.h, sig, extra_z / w0, start_p, 1e8 / w0**3, max_nfev=1)
    chosen = candidate(prob, res)
    x_band = (abs(s[0]), abs(s[-1]))
    assert any(why == "duplicate" for _, why in degenerate(res.poles, x_band, None))
    cands = [chosen]
    fixed = repair(prob, chosen, cands, None, 0, 0)
    assert (fixed.nz, fixed.np_) == (0, 3) and fixed.passes and fixed in cands
    assert not degenerate(fixed.result.poles, x_band, None)
    np.testing.assert_allclose(np.sort_complex(fixed.result.poles * w0), np.sort_complex(poles),
                               rtol=2e-3)


def test_gap_flags_name_a_resonance_between_sparse_points_only():
    from nestdesign.fit.result import gap_flags

    p = np.array(pair(100.0, 30.0) + [-TWO_PI * 5.0])
    k = (TWO_PI * 100.0) ** 2 * TWO_PI * 5.0
    sparse = np.array([10.0, 20.0, 50.0, 90.0, 115.0, 200.0, 400.0])  # the peak (+29.5 dB) between 90 and 115
    (flag,) = gap_flags([], p, k, 0.0, sparse)
    assert "90-115 Hz" in flag and "not constrained by the data" in flag
    dense = np.geomspace(10.0, 400.0, 400)  # 1 % spacing resolves Q 30 (3 % wide)
    assert gap_flags([], p, k, 0.0, dense) == []


def test_root_flags_name_only_the_second_of_two_equal_roots():
    """Two identical pole pairs and two identical real poles: one duplicate each (by position, not
    by value: matching by value flagged both copies)."""
    from nestdesign.fit.result import root_flags

    p = np.array([-10 + 100j, -10 - 100j, -10 + 100j, -10 - 100j, -5.0, -5.0])
    flags = root_flags(np.array([]), p, (1.0, 100.0), 50.0)
    assert sorted(flags) == ["duplicate pole at 0.7958 Hz", "duplicate pole at 15.99 Hz (Q 5.02)"]
