"""fit_plant on synthetic data with known truth: recovery within the reported uncertainty,
order selection, delay handling, known structure and loud failure."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from nestdesign import FitError, FitQualityWarning, FrequencyResponse
from nestdesign.fit import fit_plant

from fit_helpers import TWO_PI, match_roots, pair, synthetic

F = np.geomspace(1.0, 1e4, 300)


def _within_sigma(found, sig, truth, n_sigma=5.0):
    idx = match_roots(found, truth)
    for t, j in zip(np.asarray(truth, complex), idx):
        d = found[j] - t
        s = sig[j]
        assert abs(d.real) <= n_sigma * s.real + 1e-9 * abs(t), (t, found[j], s)
        assert abs(d.imag) <= n_sigma * s.imag + 1e-9 * abs(t), (t, found[j], s)


def test_resonance_with_delay_recovered_within_uncertainty():
    zeros = [-TWO_PI * 30.0]
    poles = pair(400.0, 20.0) + [-TWO_PI * 3.0]
    tau = 150e-6
    resp, _ = synthetic(zeros, poles, 5e5, F, delay_s=tau, seed=3)
    m = fit_plant(resp)
    assert (m.zeros.size, m.poles.size) == (1, 3)
    _within_sigma(m.poles, m.poles_sigma, poles)
    _within_sigma(m.zeros, m.zeros_sigma, zeros)
    assert abs(m.delay_s - tau) <= 5 * m.delay_sigma_s
    assert m.delay_sigma_s < 5e-6
    assert m.stats.reached_noise_floor
    assert 0.7 < m.stats.chi2_dof < 1.3
    assert m.stats.weights == "coherence"


def test_non_minimum_phase_zero_is_kept_in_rhp():
    zeros = [TWO_PI * 200.0]
    poles = [-TWO_PI * 10.0, -TWO_PI * 1000.0]
    resp, _ = synthetic(zeros, poles, -TWO_PI * 1000.0 * 10 / 200, F, seed=1)
    m = fit_plant(resp, delay=None)
    assert m.zeros.size == 1 and m.zeros[0].real > 0
    assert abs(m.zeros[0].real / (TWO_PI * 200.0) - 1) < 0.02
    assert not m.is_minimum_phase and m.is_stable
    assert m.delay_s == 0.0


def test_order_selection_prefers_the_true_size_and_forced_order_warns():
    poles = pair(50.0, 5.0) + pair(2000.0, 30.0)
    zeros = pair(700.0, 40.0)
    resp, _ = synthetic(zeros, poles, 1e6, F, seed=5)
    m = fit_plant(resp, delay=None)
    assert (m.zeros.size, m.poles.size) == (2, 4)
    tried = {(d["nz"], d["np"]) for d in m.stats.orders_tried}
    assert (0, 2) in tried  # smaller models were tried and rejected
    assert all(not d["passes"] for d in m.stats.orders_tried if d["nz"] + d["np"] < 6)
    # a forced wrong order: a 'failed' verdict warns, then raises unless accepted
    with pytest.warns(FitQualityWarning, match=r"failed: systematic \|dH/H\| up to"):
        with pytest.raises(FitError, match="accept_failed"):
            fit_plant(resp, delay=None, order=(0, 2))
    with pytest.warns(FitQualityWarning, match=r"chi2/dof \d"):
        bad = fit_plant(resp, delay=None, order=(0, 2), accept_failed=True)
    assert bad.stats.chi2_dof > 10 and not bad.stats.reached_noise_floor
    assert bad.stats.verdict == "failed" and bad.stats.worst_band_hz is not None
    assert m.stats.verdict == "good" and "consistent with the noise" in m.stats.verdict_detail


def test_fixed_integrator_and_relative_degree():
    poles = [0j, -TWO_PI * 100.0]
    resp, _ = synthetic([], poles, 2e4, F, seed=2)
    m = fit_plant(resp, fixed_poles=(0,), relative_degree=2, delay=None)
    assert np.any(m.poles == 0)
    assert m.poles.size - m.zeros.size == 2
    free = m.poles[m.poles != 0]
    assert abs(free[0] / (-TWO_PI * 100.0) - 1) < 5 * abs(m.poles_sigma[m.poles != 0][0]) / (TWO_PI * 100) + 1e-3


def test_delay_fixed_and_bounds_are_respected():
    poles = [-TWO_PI * 50.0]
    resp, _ = synthetic([], poles, TWO_PI * 50.0, F, delay_s=100e-6, seed=4)
    fixed = fit_plant(resp, delay=100e-6)
    assert fixed.delay_s == 100e-6 and fixed.delay_sigma_s is None
    bounded = fit_plant(resp, delay=(0.0, 50e-6))
    assert bounded.delay_s <= 50e-6 + 1e-12
    assert not bounded.stats.reached_noise_floor or bounded.poles.size > 1


def test_stable_true_never_returns_rhp_poles_on_unstable_data():
    poles = [TWO_PI * 20.0, -TWO_PI * 500.0]
    resp, _ = synthetic([], poles, 1e5, F, seed=6)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FitQualityWarning)
        m = fit_plant(resp, delay=None, order=(0, 2), stable=True, accept_failed=True)
    assert np.all(m.poles.real <= 0) and m.is_stable
    assert m.stats.verdict == "failed" and m.provenance["settings"]["stable"] is True
    free = fit_plant(resp, delay=None, order=(0, 2), stable=False)
    assert np.sum(free.poles.real > 0) == 1
    assert abs(free.poles[free.poles.real > 0][0].real / (TWO_PI * 20) - 1) < 0.02
    # the default ("auto") refits with RHP poles only because the stable fit failed, and says so
    with pytest.warns(FitQualityWarning, match=r"1 right-half-plane pole\(s\) \(20(\.\d+)? Hz\) "
                      r"allowed because the stable fit failed: .*--stable"):
        auto = fit_plant(resp, delay=None, order=(0, 2))
    np.testing.assert_allclose(np.sort_complex(auto.poles), np.sort_complex(free.poles), rtol=1e-9)
    assert auto.stats.verdict != "failed" and "allowed because" in auto.stats.verdict_detail
    assert auto.provenance["settings"]["stable"] is False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from nestdesign.report.plots.fit import plot_fit

    fig = plot_fit(resp, auto)  # the title says so too
    assert "1 right-half-plane pole(s)" in fig._suptitle.get_text()
    plt.close(fig)


def test_auto_stability_keeps_a_stable_fit_and_refuses_unknown_values():
    # a stable plant: "auto" is the stable fit (no unstable refit)
    resp, _ = synthetic([], [-TWO_PI * 20.0, -TWO_PI * 500.0], 1e5, F, seed=7)
    m = fit_plant(resp, delay=None, order=(0, 2))
    assert m.is_stable and m.provenance["settings"]["stable"] is True
    assert "right-half-plane" not in m.stats.verdict_detail
    with pytest.raises(FitError, match="stable must be"):
        fit_plant(resp, stable="yes")


def test_pure_noise_raises_fit_error():
    rng = np.random.default_rng(0)
    h = rng.standard_normal(F.size) + 1j * rng.standard_normal(F.size)
    with pytest.raises(FitError, match="noise"):
        fit_plant(FrequencyResponse(F, h))
    low_coh = FrequencyResponse(F, h, coherence=np.full(F.size, 0.05), averages=4)
    with pytest.raises(FitError, match="median relative error"):
        fit_plant(low_coh)


def test_wrong_data_with_claimed_quality_is_loud():
    rng = np.random.default_rng(1)
    h = np.exp(1j * rng.uniform(-np.pi, np.pi, F.size)) * 10 ** rng.uniform(-1, 1, F.size)
    resp = FrequencyResponse(F, h, coherence=np.full(F.size, 0.9999), averages=10)
    with pytest.raises((FitError, FitQualityWarning)) as info:
        with warnings.catch_warnings():
            warnings.simplefilter("error", FitQualityWarning)
            fit_plant(resp, delay=None)
    assert "chi2" in str(info.value) or "relative error" in str(info.value)


def test_unknown_keyword_and_bad_settings_are_errors():
    resp, _ = synthetic([], [-TWO_PI * 10.0], 1.0, F)
    with pytest.raises(TypeError):
        fit_plant(resp, ordr=(0, 1))
    with pytest.raises(FitError, match="order"):
        fit_plant(resp, order="three")
    with pytest.raises(FitError, match="delay"):
        fit_plant(resp, delay="soon")
    with pytest.raises(FitError, match="conjugate"):
        fit_plant(resp, fixed_poles=(complex(-1, 5),))
    with pytest.raises(FitError, match="relative_degree"):
        fit_plant(resp, order=(1, 3), relative_degree=1)


def test_band_limits_the_fit_and_provenance_records_settings():
    resp, _ = synthetic([], [-TWO_PI * 10.0], TWO_PI * 10.0, F, seed=8)
    m = fit_plant(resp, band_hz=(2.0, 500.0), delay=None, seed=11)
    assert m.band_hz[0] >= 2.0 and m.band_hz[1] <= 500.0
    assert m.provenance["seed"] == 11
    assert m.provenance["settings"]["band_hz"] == [2.0, 500.0]
    assert m.stats.n_points == int(np.sum((F >= 2) & (F <= 500)))


def test_reported_uncertainties_are_calibrated_over_noise_draws():
    # 1st-order lag + delay (the AOCS hexapod class): the pull (fit - truth) / sigma of pole and
    # delay over independent noise draws must look like a unit normal
    f = np.geomspace(1e-3, 1.0, 120)
    p_true, tau = -1 / 0.774, 0.1
    pulls = []
    for seed in range(12):
        resp, _ = synthetic([], [p_true], -p_true, f, delay_s=tau, seed=100 + seed, coherence=0.99)
        m = fit_plant(resp, order=(0, 1))
        pulls.append([(m.poles[0].real - p_true) / m.poles_sigma[0].real,
                      (m.delay_s - tau) / m.delay_sigma_s])
    pulls = np.array(pulls)
    assert np.all(np.abs(pulls) < 4.5)
    assert np.all(np.std(pulls, axis=0) < 1.6) and np.all(np.std(pulls, axis=0) > 0.5)


def test_normalized_variance_weights_reach_the_floor():
    poles = [-TWO_PI * 20.0] + pair(300.0, 10.0)
    f = F
    rng = np.random.default_rng(9)
    from nestdesign.lti.zpk import zpk_response

    h = zpk_response([], poles, 1e7, f)
    nv = np.full(f.size, 2e-4)  # E|dh/h|^2 -> 1e-2 per quadrature
    noise = 1e-2 * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size))
    m = fit_plant(FrequencyResponse(f, h * np.exp(noise), normalized_variance=nv), delay=None)
    assert m.stats.weights == "normalized_variance" and m.stats.absolute
    assert (m.zeros.size, m.poles.size) == (0, 3)
    assert 0.7 < m.stats.chi2_dof < 1.3
