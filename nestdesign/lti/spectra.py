"""Spectral estimation on a logarithmic axis (LPSD), Welch ASDs, band-limited rms, NSF and noise synthesis.

LPSD follows Tröbs & Heinzel 2006 (Measurement 39, 120), equation numbers as in that paper:

* frequencies ``f_j = f_min exp(j g / (J - 1))`` with ``g = ln f_max - ln f_min`` (12, 13);
* desired resolution ``r'_j = f_j (exp(g / (J - 1)) - 1)`` (15); reference resolutions
  ``r_avg = fs/N (1 + (1 - xi)(K_des - 1))`` (16) and ``r_min = fs/N (1 + (1 - xi)(K_min - 1))``
  (17); ``r''_j`` = ``r'_j`` if it exceeds ``r_avg``, else ``sqrt(r_avg r'_j)`` if that exceeds
  ``r_min``, else ``r_min`` (18);
* segment length ``L_j = round(fs / r''_j)`` (19), actual resolution ``r_j = fs / L_j`` (20),
  fractional bin ``m_j = f_j / r_j`` (7);
* per segment: remove the mean (4), window (5), a single DFT term at ``m_j`` (6); average
  ``|X|^2`` over the ``K_j`` segments (8) and calibrate with ``S1 = sum w``, ``S2 = sum w^2``:
  ``PSD = 2 <|X|^2> / (fs S2)`` (29), ``PS = 2 <|X|^2> / S1^2`` (28), ``ENBW = fs S2 / S1^2``.

Implementation notes (our own code).  With the default 50 % overlap, ``L_j`` is rounded to an even
number so that the segment shift is exactly ``L_j / 2``; the data are then reshaped (no copy) into
half-segments and one BLAS matrix product per bin gives the windowed DFT term and the mean of every
half; a segment is the sum of two neighbouring halves.  The cost is one pass over the data per
frequency (``~ J N`` multiply-adds, as in the paper) at memory bandwidth.  Other overlaps use a
strided segment view.  Segments start at sample 0 and advance by the shift; samples after the last
whole segment are not used (as in the reference implementation).  Mean removal (detrend order 0)
is exact: the window's DFT term times the segment mean is subtracted.

Acceleration (Hann, 50 % overlap, ``accelerate=True``): for bins whose segments are long compared
with the bin's period, the single-bin DFT of every half-segment is assembled from block moments of
the data (``M[q, p] = sum_u x[qB+u] v_u^p``, computed once per block size ``B`` and cached), using
the Hann kernel as a sum of three complex exponentials and their 16-term Taylor series inside a
block (error ~1e-18 of the block sum).  Such bins cost ``~ 16 N / B`` instead of ``N``; ``L_j`` is
rounded to a multiple of ``2 B`` with ``B <= L_j / 32``.  ``min_bin`` (LTPDA's ``b_min`` idea) keeps
the fractional bin ``m_j`` away from the window's main lobe around DC.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from nestdesign.errors import AnalysisError

__all__ = [
    "Spectrum",
    "lpsd",
    "welch_asd",
    "band_limited_rms",
    "nsf",
    "gaussian_noise_from_psd",
]


@dataclass(frozen=True)
class Spectrum:
    """A one-sided spectral estimate.

    Attributes
    ----------
    f_hz : ndarray
        Bin frequencies in Hz (strictly increasing).
    psd : ndarray
        One-sided power spectral density (unit^2/Hz).
    asd : ndarray
        ``sqrt(psd)`` (unit/sqrt(Hz)).
    enbw_hz : ndarray
        Equivalent noise bandwidth of each bin in Hz.
    n_averages : ndarray of int
        Number of averaged segments per bin.
    resolution_hz : ndarray
        Frequency resolution ``fs / L`` of each bin in Hz.
    method : str
        ``"lpsd"`` or ``"welch"``.
    window : str
        Window name.
    overlap : float
        Segment overlap fraction.
    fs_hz : float
        Sampling rate of the analysed series.
    """

    f_hz: NDArray[np.float64]
    psd: NDArray[np.float64]
    enbw_hz: NDArray[np.float64]
    n_averages: NDArray[np.int64]
    resolution_hz: NDArray[np.float64]
    method: str
    window: str
    overlap: float
    fs_hz: float
    asd: NDArray[np.float64] = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "asd", np.sqrt(self.psd))

    def relative_sigma(self) -> NDArray[np.float64]:
        """Approximate relative standard deviation of the PSD estimate per bin (``1/sqrt(K_eff)``).

        For 50 % overlapped Hann segments the effective number of independent averages is
        ``K / (1 + 2 c^2)`` with ``c^2 = 0.028`` (Welch's overlap correlation); other cases use ``K``.
        """
        k = self.n_averages.astype(float)
        c2 = 0.0278 if (self.window == "hann" and abs(self.overlap - 0.5) < 1e-9) else 0.0
        k_eff = k / (1.0 + 2.0 * c2 * np.clip(1.0 - 1.0 / k, 0.0, None))
        return 1.0 / np.sqrt(k_eff)


def _window(name: str, n: int, kaiser_beta: float) -> NDArray[np.float64]:
    if name == "hann":
        return signal.get_window("hann", n, fftbins=True)
    if name == "kaiser":
        return signal.get_window(("kaiser", kaiser_beta), n, fftbins=True)
    if name in ("boxcar", "rect"):
        return np.ones(n)
    raise AnalysisError(f"window={name!r}: expected 'hann', 'kaiser' or 'boxcar'")


def _check_series(x: ArrayLike, fs_hz: float) -> NDArray[np.float64]:
    a = np.asarray(x, dtype=float)
    if a.ndim != 1 or a.size < 16:
        raise AnalysisError(f"x: expected a 1-D series of at least 16 samples, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise AnalysisError("x: contains NaN or inf")
    if not (np.isfinite(fs_hz) and fs_hz > 0):
        raise AnalysisError(f"fs_hz={fs_hz!r}: expected a positive sampling rate")
    return np.ascontiguousarray(a)


def _phasor(theta: float, n: int) -> NDArray[np.complex128]:
    """``exp(-1j * theta * k)`` for ``k = 0..n-1`` as an outer product of two short phasor tables."""
    b = max(1, int(np.sqrt(n)))
    rows = -(-n // b)
    fine = np.exp(-1j * theta * np.arange(b))
    coarse = np.exp(-1j * theta * b * np.arange(rows))
    return (coarse[:, None] * fine[None, :]).ravel()[:n]


def _kernel(window: str, L: int, m: float, kaiser_beta: float) -> tuple[NDArray[np.complex128], float, float]:
    """Windowed DFT kernel ``w_k exp(-2 pi i m k / L)`` and the window sums S1, S2."""
    ph = _phasor(2.0 * np.pi * m / L, L)
    if window == "hann":  # periodic Hann from the phasor table of one cycle: exact sums known
        c = _phasor(2.0 * np.pi / L, L).real
        w = 0.5 - 0.5 * c
        return w * ph, 0.5 * L, 0.375 * L
    w = _window(window, L, kaiser_beta)
    return w * ph, float(w.sum()), float(np.dot(w, w))


def _lpsd_bin(x: NDArray[np.float64], L: int, shift: int, wc: NDArray[np.complex128]) -> tuple[float, int]:
    """Mean ``|X|^2`` of the mean-removed, windowed single-bin DFT over all segments, and K."""
    n = x.size
    k_seg = (n - L) // shift + 1
    w0 = wc.sum()  # DFT term of the window alone (for the mean removal)
    if 2 * shift == L:
        h = shift
        halves = x[: (k_seg + 1) * h].reshape(k_seg + 1, h)
        # columns: Re/Im of the first-half kernel, Re/Im of the second-half kernel, plain sum
        kern = np.empty((h, 5))
        kern[:, 0], kern[:, 1] = wc[:h].real, wc[:h].imag
        kern[:, 2], kern[:, 3] = wc[h:].real, wc[h:].imag
        kern[:, 4] = 1.0
        q = halves @ kern
        xr = q[:-1, 0] + q[1:, 2]
        xi = q[:-1, 1] + q[1:, 3]
        mean = (q[:-1, 4] + q[1:, 4]) / L
    else:
        segs = np.lib.stride_tricks.as_strided(
            x, shape=(k_seg, L), strides=(shift * x.strides[0], x.strides[0]), writeable=False
        )
        kern = np.empty((L, 3))
        kern[:, 0], kern[:, 1], kern[:, 2] = wc.real, wc.imag, 1.0
        q = segs @ kern
        xr, xi, mean = q[:, 0], q[:, 1], q[:, 2] / L
    xr = xr - mean * w0.real
    xi = xi - mean * w0.imag
    return float(np.mean(xr * xr + xi * xi)), int(k_seg)


_P_MOM = 16
_FACT = np.array([math.factorial(p) for p in range(_P_MOM)], dtype=float)


def _moments(x: NDArray[np.float64], B: int, cache: dict[int, NDArray[np.float64]]) -> NDArray[np.float64]:
    """Block moments ``M[q, p] = sum_u x[qB + u] v_u^p`` with ``v_u = (u - (B-1)/2) / B`` (cached per B)."""
    M = cache.get(B)
    if M is None:
        nb = x.size // B
        v = (np.arange(B) - (B - 1) / 2.0) / B
        M = x[: nb * B].reshape(nb, B) @ (v[:, None] ** np.arange(_P_MOM)[None, :])
        cache[B] = M
    return M


def _lpsd_bin_hann_moments(
    x: NDArray[np.float64], L: int, m: float, B: int, cache: dict[int, NDArray[np.float64]]
) -> tuple[float, int]:
    """Same as :func:`_lpsd_bin` for the periodic Hann window at 50 % overlap, from block moments.

    The windowed kernel is a sum of three complex exponentials, ``w_i e^{-i theta i} = 0.5
    e^{-i theta i} - 0.25 e^{-i (theta - Omega) i} - 0.25 e^{-i (theta + Omega) i}``; inside a block
    of ``B`` samples each exponential is its Taylor series in the centred offset, so a block's
    contribution is ``phase * sum_p (-i alpha B)^p / p! * M[q, p]``.  With ``(theta + Omega) B <= 1``
    the truncation after 16 terms is below ``0.5^16 / 16! ~ 1e-18`` of the block sum.  Requires
    ``L / 2`` to be a multiple of ``B``.
    """
    h = L // 2
    n = x.size
    k_seg = (n - L) // h + 1
    nbh = h // B
    q = (k_seg + 1) * nbh
    M = _moments(x, B, cache)[:q]
    om = 2.0 * np.pi / L
    theta = om * m
    alphas = np.array([theta, theta - om, theta + om])
    amps = np.array([0.5, -0.25, -0.25])
    p = np.arange(_P_MOM)
    coef = (-1j * alphas[:, None] * B) ** p[None, :] / _FACT[None, :]  # (3, P)
    C = np.zeros((_P_MOM, 7))
    C[:, 0:3], C[:, 3:6], C[0, 6] = coef.real.T, coef.imag.T, 1.0
    tm = M @ C
    t = (tm[:, :3] + 1j * tm[:, 3:6]).reshape(k_seg + 1, nbh, 3)
    ph = np.exp(-1j * alphas[None, :] * (np.arange(nbh)[:, None] * B + (B - 1) / 2.0))  # (nbh, 3)
    hh = np.einsum("jbe,be->je", t, ph)  # (halves, 3)
    xk = (hh[:-1] + hh[1:] * np.exp(-1j * alphas * h)[None, :]) @ amps
    sums = tm[:, 6].reshape(k_seg + 1, nbh).sum(axis=1)
    mean = (sums[:-1] + sums[1:]) / L
    den = 1.0 - np.exp(-1j * alphas)
    geo = np.where(np.abs(den) > 1e-12, (1.0 - np.exp(-1j * alphas * L)) / np.where(np.abs(den) > 1e-12, den, 1.0), L)
    w0 = complex(np.dot(amps, geo))
    xk = xk - mean * w0
    return float(np.mean(xk.real**2 + xk.imag**2)), int(k_seg)


def _moment_block(L: int, m: float) -> int:
    """Largest power-of-two block with ``(theta + Omega) B <= 1`` and ``B <= L / 32`` (0: none >= 32)."""
    bmax = min(L / (2.0 * np.pi * (m + 1.0)), L / 32.0)
    if bmax < 32:
        return 0
    return 1 << int(math.floor(math.log2(bmax)))


def lpsd(
    x: ArrayLike,
    fs_hz: float,
    *,
    f_min_hz: float | None = None,
    f_max_hz: float | None = None,
    n_freq: int = 300,
    k_des: int = 100,
    k_min: int = 2,
    overlap: float = 0.5,
    window: str = "hann",
    kaiser_beta: float = 14.0,
    min_bin: float = 4.0,
    accelerate: bool = True,
) -> Spectrum:
    """PSD / ASD on a logarithmic frequency axis (LPSD, Tröbs & Heinzel 2006).

    Parameters
    ----------
    x : array_like
        Real time series (1-D, uniformly sampled).
    fs_hz : float
        Sampling rate in Hz.
    f_min_hz, f_max_hz : float, optional
        First and last frequency.  Defaults: ``f_min = 4 r_min`` (so even the longest segments see
        the lowest bin at least 4 resolution bins away from DC, clear of the mean removal) and
        ``f_max = 0.4 fs`` (below Nyquist, where a single-bin DFT is still well defined).
    n_freq : int
        Number of log-spaced frequencies ``J_des``.
    k_des, k_min : int
        Desired and minimum number of averages.
    overlap : float
        Segment overlap fraction ``xi`` in [0, 1).
    window : {"hann", "kaiser", "boxcar"}
        Window; ``kaiser_beta`` sets the Kaiser shape.
    min_bin : float
        Smallest fractional bin ``m_j = f_j / r_j`` allowed (the LTPDA ``b_min`` idea): where the
        rule (18) would give ``m_j < min_bin``, the resolution is reduced to ``f_j / min_bin`` (not
        below ``r_min``).  Bins within the window's main lobe of DC are biased by the mean
        removal and, for steep (red) spectra, by leakage; 0 reproduces the paper's rule exactly.
    accelerate : bool
        Hann window at 50 % overlap only: where a bin's segments are long compared with its period,
        compute the single-bin DFTs from cached block moments (exact to ~1e-16, see
        :func:`_lpsd_bin_hann_moments`) instead of a pass over the data; ``L_j`` is then rounded to
        a multiple of ``2 B`` (``B <= L/32``: the resolution ``r_j`` changes by at most 1/32).

    Returns
    -------
    Spectrum
        With ``f_hz``, ``psd``, ``asd``, ``enbw_hz``, ``n_averages``, ``resolution_hz``.

    Raises
    ------
    AnalysisError
        On a series that is too short, non-finite, or inconsistent frequency limits.
    """
    xa = _check_series(x, fs_hz)
    n = xa.size
    if not (0.0 <= overlap < 1.0):
        raise AnalysisError(f"overlap={overlap!r}: expected 0 <= overlap < 1")
    if n_freq < 2 or k_des < 1 or k_min < 1 or k_min > k_des:
        raise AnalysisError(f"n_freq={n_freq}, k_des={k_des}, k_min={k_min}: expected n_freq >= 2, 1 <= k_min <= k_des")
    r_avg = fs_hz / n * (1.0 + (1.0 - overlap) * (k_des - 1))
    r_min = fs_hz / n * (1.0 + (1.0 - overlap) * (k_min - 1))
    f_min = 4.0 * r_min if f_min_hz is None else float(f_min_hz)
    f_max = 0.4 * fs_hz if f_max_hz is None else float(f_max_hz)
    if not (0.0 < f_min < f_max <= fs_hz / 2.0):
        raise AnalysisError(
            f"f_min_hz={f_min!r}, f_max_hz={f_max!r}: expected 0 < f_min < f_max <= fs/2 = {fs_hz / 2:g}"
        )
    g = np.log(f_max) - np.log(f_min)
    j = np.arange(n_freq)
    f = f_min * np.exp(j * g / (n_freq - 1))
    r_des = f * (np.exp(g / (n_freq - 1)) - 1.0)
    r2 = np.where(r_des >= r_avg, r_des, np.sqrt(r_avg * r_des))
    if min_bin > 0:
        r2 = np.minimum(r2, f / min_bin)
    r2 = np.where(r2 > r_min, r2, r_min)
    even = abs(overlap - 0.5) < 1e-12
    psd = np.empty(n_freq)
    enbw = np.empty(n_freq)
    kk = np.empty(n_freq, dtype=np.int64)
    res = np.empty(n_freq)
    moments: dict[int, NDArray[np.float64]] = {}
    for i in range(n_freq):
        L = int(round(fs_hz / r2[i]))
        if even:
            L = 2 * max(1, int(round(L / 2.0)))
        L = min(max(L, 4), n - (n % 2 if even else 0))
        shift = L // 2 if even else max(1, int(round(L * (1.0 - overlap))))
        B = _moment_block(L, f[i] * L / fs_hz) if (accelerate and even and window == "hann") else 0
        if B:
            L = 2 * B * max(1, int(round(L / (2.0 * B))))
            while L > n:
                L -= 2 * B
            m = f[i] * L / fs_hz
            while B >= 32 and (2.0 * np.pi * (m + 1.0) / L) * B > 1.0:
                B //= 2
        if B >= 32 and L >= 4 * B:
            p, k_seg = _lpsd_bin_hann_moments(xa, L, f[i] * L / fs_hz, B, moments)
            s1, s2 = 0.5 * L, 0.375 * L
        else:
            shift = L // 2 if even else shift
            wc, s1, s2 = _kernel(window, L, f[i] * L / fs_hz, kaiser_beta)
            p, k_seg = _lpsd_bin(xa, L, shift, wc)
        psd[i] = 2.0 * p / (fs_hz * s2)
        enbw[i] = fs_hz * s2 / s1**2
        kk[i] = k_seg
        res[i] = fs_hz / L
    return Spectrum(f, psd, enbw, kk, res, "lpsd", window, float(overlap), float(fs_hz))


def welch_asd(
    x: ArrayLike,
    fs_hz: float,
    *,
    nperseg: int | None = None,
    overlap: float = 0.5,
    window: str = "hann",
    kaiser_beta: float = 14.0,
    drop_dc: bool = True,
) -> Spectrum:
    """Welch PSD / ASD (``scipy.signal.welch``, mean detrend, one-sided density) as a :class:`Spectrum`.

    Parameters
    ----------
    x : array_like
        Real time series.
    fs_hz : float
        Sampling rate in Hz.
    nperseg : int, optional
        Segment length; default ``len(x) // 8`` (about 15 averages at 50 % overlap).
    overlap : float
        Overlap fraction in [0, 1).
    window : {"hann", "kaiser", "boxcar"}
        Window.
    drop_dc : bool
        Drop the DC bin (default).
    """
    xa = _check_series(x, fs_hz)
    if not (0.0 <= overlap < 1.0):
        raise AnalysisError(f"overlap={overlap!r}: expected 0 <= overlap < 1")
    nseg = xa.size // 8 if nperseg is None else int(nperseg)
    if not (4 <= nseg <= xa.size):
        raise AnalysisError(f"nperseg={nseg}: expected 4 <= nperseg <= len(x) = {xa.size}")
    w = _window(window, nseg, kaiser_beta)
    noverlap = int(round(overlap * nseg))
    f, p = signal.welch(xa, fs=fs_hz, window=w, nperseg=nseg, noverlap=noverlap, detrend="constant")
    k_seg = (xa.size - noverlap) // (nseg - noverlap)
    if drop_dc:
        f, p = f[1:], p[1:]
    enbw = fs_hz * float(np.dot(w, w)) / float(w.sum()) ** 2
    return Spectrum(
        f,
        p,
        np.full(f.size, enbw),
        np.full(f.size, k_seg, dtype=np.int64),
        np.full(f.size, fs_hz / nseg),
        "welch",
        window,
        float(overlap),
        float(fs_hz),
    )


def band_limited_rms(
    f_hz: ArrayLike, asd: ArrayLike, f0_hz: float, f1_hz: float, *, method: str = "trapezoid"
) -> float:
    """Band-limited rms ``sigma = sqrt(int_{f0}^{f1} ASD(f)^2 df)`` (paper eq. 3).

    The integral uses the given grid.  ``method="trapezoid"``: trapezoid rule in f on ASD^2.
    ``method="powerlaw"``: exact for an ASD^2 that is a power law between neighbouring grid points
    (the natural model on a log-spaced LPSD grid; exact for ``f^-k`` spectra).  In both cases the
    band edges are added to the grid by log-log interpolation of ASD^2 when they fall between grid
    points.

    Raises
    ------
    AnalysisError
        If ``[f0, f1]`` is not inside the grid, or the arrays are inconsistent.
    """
    f = np.asarray(f_hz, dtype=float)
    a = np.asarray(asd, dtype=float)
    if f.ndim != 1 or f.shape != a.shape or f.size < 2 or np.any(np.diff(f) <= 0):
        raise AnalysisError("f_hz, asd: expected equal-length 1-D arrays with strictly increasing f")
    if not (f[0] <= f0_hz < f1_hz <= f[-1]):
        raise AnalysisError(
            f"band [{f0_hz:g}, {f1_hz:g}] Hz: expected inside the grid [{f[0]:g}, {f[-1]:g}] Hz"
        )
    if method not in ("trapezoid", "powerlaw"):
        raise AnalysisError(f"method={method!r}: expected 'trapezoid' or 'powerlaw'")
    p = a * a
    inside = (f > f0_hz) & (f < f1_hz)
    if np.any(p <= 0):
        pe = np.interp([f0_hz, f1_hz], f, p)
    else:
        pe = np.exp(np.interp(np.log([f0_hz, f1_hz]), np.log(f), np.log(p)))
    fb = np.concatenate([[f0_hz], f[inside], [f1_hz]])
    pb = np.concatenate([[pe[0]], p[inside], [pe[1]]])
    if method == "trapezoid":
        return float(np.sqrt(np.sum(0.5 * (pb[1:] + pb[:-1]) * np.diff(fb))))
    fa, fbb, pa, pbb = fb[:-1], fb[1:], pb[:-1], pb[1:]
    total = 0.0
    for f_a, f_b, p_a, p_b in zip(fa, fbb, pa, pbb):
        if p_a <= 0 or p_b <= 0:
            total += 0.5 * (p_a + p_b) * (f_b - f_a)
            continue
        lr = np.log(f_b / f_a)
        k = np.log(p_b / p_a) / lr
        if abs(k + 1.0) < 1e-12:
            total += p_a * f_a * lr
        else:
            total += p_a * f_a / (k + 1.0) * ((f_b / f_a) ** (k + 1.0) - 1.0)
    return float(np.sqrt(total))


def nsf(f_hz: ArrayLike, f_c_hz: float = 3e-3) -> NDArray[np.float64]:
    """GRACE-FO noise shaping function ``NSF(f) = sqrt(1 + (f_c / f)^4)``."""
    f = np.asarray(f_hz, dtype=float)
    return np.sqrt(1.0 + (f_c_hz / f) ** 4)


def gaussian_noise_from_psd(
    psd: Callable[[NDArray[np.float64]], NDArray],
    n: int,
    fs_hz: float,
    rng: np.random.Generator,
) -> NDArray[np.float64]:
    """Synthesise Gaussian series with a given one-sided PSD (matrix) by FFT (frequency-domain method).

    Parameters
    ----------
    psd : callable
        ``psd(f_hz)`` for the rfft frequencies ``f_hz[1:]`` (DC excluded, set to zero) returning
        either an array ``(n_f,)`` (one series) or ``(n_f, p, p)`` Hermitian one-sided PSD matrices
        (p jointly Gaussian series).
    n : int
        Number of samples.
    fs_hz : float
        Sampling rate.
    rng : numpy.random.Generator
        Random source (seeded by the caller).

    Returns
    -------
    ndarray
        ``(n,)`` or ``(p, n)``.  The process is periodic with period ``n / fs``; its periodogram
        expectation equals the PSD on the DFT grid.
    """
    nf = n // 2 + 1
    f = np.arange(1, nf) * fs_hz / n
    p = np.asarray(psd(f))
    scale = np.sqrt(n * fs_hz / 2.0)
    if p.ndim == 1:
        z = (rng.standard_normal(nf - 1) + 1j * rng.standard_normal(nf - 1)) / np.sqrt(2.0)
        spec = np.zeros(nf, complex)
        spec[1:] = z * np.sqrt(np.clip(p, 0.0, None)) * scale
        if n % 2 == 0:
            spec[-1] = spec[-1].real * 2.0
        return np.fft.irfft(spec, n)
    dim = p.shape[1]
    lam, vec = np.linalg.eigh(p)  # robust matrix square root (PSD matrices may be singular)
    lchol = vec * np.sqrt(np.clip(lam, 0.0, None))[:, None, :]
    z = (rng.standard_normal((nf - 1, dim)) + 1j * rng.standard_normal((nf - 1, dim))) / np.sqrt(2.0)
    spec = np.zeros((dim, nf), complex)
    spec[:, 1:] = np.einsum("fij,fj->if", lchol, z) * scale
    if n % 2 == 0:
        spec[:, -1] = spec[:, -1].real * 2.0
    return np.fft.irfft(spec, n, axis=1)
