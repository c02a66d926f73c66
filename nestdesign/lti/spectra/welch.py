"""Welch PSD / ASD as a :class:`~nestdesign.lti.spectra.Spectrum` (linear frequency axis)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from nestdesign.errors import AnalysisError
from nestdesign.lti.spectra.spectrum import Spectrum, check_series, window_samples

__all__ = ["welch_asd"]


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
    kaiser_beta : float
        Shape parameter of the Kaiser window.
    drop_dc : bool
        Drop the DC bin (default).

    Returns
    -------
    Spectrum
    """
    xa = check_series(x, fs_hz, overlap)
    nseg = xa.size // 8 if nperseg is None else int(nperseg)
    if not (4 <= nseg <= xa.size):
        raise AnalysisError(f"nperseg={nseg}: expected 4 <= nperseg <= len(x) = {xa.size}")
    w = window_samples(window, nseg, kaiser_beta)
    noverlap = int(round(overlap * nseg))
    from scipy import signal  # deferred: scipy.signal takes ~1.5 s to import, and specs/tuning never need it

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
