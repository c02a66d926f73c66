"""Spectral estimation on a logarithmic frequency axis (LPSD).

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

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.errors import AnalysisError
from nestdesign.lti.spectra.spectrum import Spectrum, check_series, window_samples

__all__ = ["lpsd"]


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
    w = window_samples(window, L, kaiser_beta)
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
        Window.
    kaiser_beta : float
        Shape parameter of the Kaiser window.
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
    xa = check_series(x, fs_hz, overlap)
    n = xa.size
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
            while n < L:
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
