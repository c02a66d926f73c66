"""LPSD / Welch / band-limited rms / NSF / PSD synthesis against analytic references."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from nestdesign.errors import AnalysisError
from nestdesign.lti.spectra import (
    band_limited_rms,
    gaussian_noise_from_psd,
    lpsd,
    nsf,
    welch_asd,
)

FS = 50.0


@pytest.fixture(scope="module")
def white():
    return np.random.default_rng(11).standard_normal(400_000) * 2.0


def _zscores(spec, psd_true):
    """Per-bin deviation of the estimate in units of the estimator's sigma."""
    return (spec.psd / psd_true - 1.0) / spec.relative_sigma()


def test_lpsd_white_noise_level_and_confidence(white):
    s = lpsd(white, FS, n_freq=120)
    truth = 2.0 * 4.0 / FS  # one-sided PSD of white noise of variance 4
    z = _zscores(s, truth)
    assert np.all(np.abs(z) < 5.0)
    well = s.n_averages >= 200
    assert well.sum() > 40
    # the average over well-averaged bins is unbiased to well below a percent
    assert abs(np.mean(s.psd[well]) / truth - 1.0) < 0.01
    assert np.all(np.diff(s.f_hz) > 0)
    assert np.allclose(s.asd, np.sqrt(s.psd))
    # Hann ENBW = 1.5 bins
    assert np.allclose(s.enbw_hz / s.resolution_hz, 1.5, rtol=1e-9)


def test_lpsd_coloured_noise_matches_filter_response():
    rng = np.random.default_rng(5)
    a = 0.995
    x = signal.lfilter([1.0], [1.0, -a], rng.standard_normal(400_000))
    s = lpsd(x, FS, n_freq=100, f_min_hz=2e-3)
    w = 2 * np.pi * s.f_hz / FS
    truth = 2.0 / FS / np.abs(1.0 - a * np.exp(-1j * w)) ** 2
    z = _zscores(s, truth)
    assert np.all(np.abs(z) < 5.0), np.max(np.abs(z))
    well = s.n_averages >= 100
    assert abs(np.mean(s.psd[well] / truth[well]) - 1.0) < 0.02


def test_lpsd_sine_power_calibration():
    # PS = PSD * ENBW of a bin centred on a sine equals A^2 / 2
    n = 200_000
    s0 = lpsd(np.zeros(n) + np.random.default_rng(0).standard_normal(n) * 1e-9, FS, n_freq=50)
    f0 = s0.f_hz[30]
    t = np.arange(n) / FS
    amp = 3.0
    s = lpsd(amp * np.sin(2 * np.pi * f0 * t + 0.3) + 1e-9, FS, n_freq=50)
    ps = s.psd[30] * s.enbw_hz[30]
    assert ps == pytest.approx(amp**2 / 2, rel=1e-3)


def test_lpsd_kaiser_and_general_overlap_agree_with_theory(white):
    truth = 2.0 * 4.0 / FS
    for kw in ({"window": "kaiser", "kaiser_beta": 10.0}, {"overlap": 0.3}):
        s = lpsd(white, FS, n_freq=60, **kw)
        well = s.n_averages >= 200
        assert abs(np.mean(s.psd[well]) / truth - 1.0) < 0.02


def test_lpsd_mean_removal_is_exact(white):
    a = lpsd(white[:100_000], FS, n_freq=40)
    b = lpsd(white[:100_000] + 1e3, FS, n_freq=40)
    assert np.allclose(a.psd, b.psd, rtol=1e-6)


def test_welch_matches_lpsd_on_white_noise(white):
    w = welch_asd(white, FS, nperseg=4096)
    truth = 2.0 * 4.0 / FS
    assert abs(np.median(w.psd) / truth - 1.0) < 0.02
    assert w.n_averages[0] == (white.size - 2048) // 2048
    assert w.method == "welch" and w.f_hz[0] > 0


def test_bad_inputs_raise():
    with pytest.raises(AnalysisError, match="f_min_hz"):
        lpsd(np.ones(1000), FS, f_min_hz=30.0, f_max_hz=40.0)
    with pytest.raises(AnalysisError, match="window"):
        lpsd(np.ones(1000), FS, window="flattop9")
    with pytest.raises(AnalysisError, match="1-D"):
        lpsd(np.ones((10, 10)), FS)
    with pytest.raises(AnalysisError, match="band"):
        band_limited_rms([1, 2, 3], [1, 1, 1], 0.5, 2.0)


def test_band_limited_rms_power_law_exact_and_trapezoid_converges():
    a0 = 2.5e-6  # ASD = a0 / f  -> int ASD^2 df = a0^2 (1/f0 - 1/f1)
    f0, f1 = 3e-3, 67e-3
    exact = a0 * np.sqrt(1 / f0 - 1 / f1)
    f = np.logspace(-4, 0, 41)  # coarse grid, band edges between grid points
    got = band_limited_rms(f, a0 / f, f0, f1, method="powerlaw")
    assert got == pytest.approx(exact, rel=1e-12)
    fine = np.logspace(-4, 0, 4001)
    trap = band_limited_rms(fine, a0 / fine, f0, f1)
    assert trap == pytest.approx(exact, rel=1e-4)
    coarse_trap = band_limited_rms(f, a0 / f, f0, f1)
    assert abs(coarse_trap / exact - 1) > 1e-3  # trapezoid on a coarse log grid is biased


def test_band_limited_rms_parseval_on_white_noise(white):
    w = welch_asd(white, FS, nperseg=2048)
    sig = band_limited_rms(w.f_hz, w.asd, w.f_hz[0], w.f_hz[-1])
    assert sig == pytest.approx(2.0, rel=0.01)


def test_nsf_values():
    assert nsf(3e-3) == pytest.approx(np.sqrt(2.0))
    assert nsf(2e-3) == pytest.approx(2.462, abs=1e-3)
    assert nsf(10e-3) == pytest.approx(1.004, abs=1e-3)


def test_gaussian_synthesis_scalar_and_matrix():
    rng = np.random.default_rng(3)
    n, fs = 2**17, 4.0
    x = gaussian_noise_from_psd(lambda f: np.full(f.shape, 0.5), n, fs, rng)
    assert np.var(x) == pytest.approx(0.5 * fs / 2, rel=0.02)
    w = welch_asd(x, fs, nperseg=1024)
    assert np.median(w.psd) == pytest.approx(0.5, rel=0.05)

    def mat(f):
        m = np.empty((f.size, 2, 2), complex)
        m[:, 0, 0], m[:, 1, 1] = 1.0, 4.0
        m[:, 0, 1] = m[:, 1, 0] = 1.5  # correlation 0.75
        return m

    y = gaussian_noise_from_psd(mat, n, fs, rng)
    c = np.cov(y)
    assert c[0, 0] == pytest.approx(2.0, rel=0.03)
    assert c[1, 1] == pytest.approx(8.0, rel=0.03)
    assert c[0, 1] / np.sqrt(c[0, 0] * c[1, 1]) == pytest.approx(0.75, abs=0.02)


def test_cross_check_against_gpl_lpsd_package(white):
    lp = pytest.importorskip("lpsd")  # optional, GPL: never a dependency
    pd = pytest.importorskip("pandas")
    x = white[:100_000]
    df = pd.DataFrame({"x": x}, index=np.arange(x.size) / FS)
    out = lp.lpsd(df)
    col = [c for c in out.columns if "psd" in str(c).lower()][0]
    f_ref = np.asarray(out.index, dtype=float)
    p_ref = np.asarray(out[col], dtype=float)
    ok = (f_ref > 0.05) & (f_ref < 10.0)
    ours = lpsd(x, FS, n_freq=200)
    ratio = np.interp(f_ref[ok], ours.f_hz, ours.psd) / p_ref[ok]
    assert abs(np.median(ratio) - 1.0) < 0.05


def test_moment_accelerated_bins_equal_the_direct_single_bin_dft():
    from nestdesign.lti.spectra.lpsd import _kernel, _lpsd_bin, _lpsd_bin_hann_moments

    x = np.random.default_rng(4).standard_normal(300_000) + 3.0  # offset: mean removal must be exact
    for L, m, B in ((4096, 4.3, 64), (65536, 7.9, 1024), (196608, 5.2, 2048)):
        a = _lpsd_bin_hann_moments(x, L, m, B, {})
        b = _lpsd_bin(x, L, L // 2, _kernel("hann", L, m, 14.0)[0])
        assert a[1] == b[1]
        assert a[0] == pytest.approx(b[0], rel=1e-10)


def test_accelerated_and_direct_lpsd_agree_on_coloured_noise():
    x = signal.lfilter([1.0], [1.0, -0.99], np.random.default_rng(6).standard_normal(200_000))
    a = lpsd(x, FS, n_freq=60)
    b = lpsd(x, FS, n_freq=60, accelerate=False)
    assert np.array_equal(a.f_hz, b.f_hz)
    # only the segment lengths differ (rounded to block multiples, <= 1/32): same spectrum statistically
    assert np.all(np.abs(a.resolution_hz / b.resolution_hz - 1) <= 1 / 32 + 1e-12)
    assert abs(np.mean(np.log(a.psd / b.psd))) < 0.02
