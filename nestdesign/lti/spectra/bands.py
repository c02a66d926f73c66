"""Integrals and masks on spectra: band-limited rms (paper eq. 3) and the GRACE-FO noise shaping function."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.errors import AnalysisError

__all__ = ["band_limited_rms", "nsf"]


def band_limited_rms(
    f_hz: ArrayLike, asd: ArrayLike, f0_hz: float, f1_hz: float, *, method: str = "trapezoid"
) -> float:
    """Band-limited rms ``sigma = sqrt(int_{f0}^{f1} ASD(f)^2 df)`` (paper eq. 3).

    The integral uses the given grid.  ``method="trapezoid"``: trapezoid rule in f on ASD^2.
    ``method="powerlaw"``: exact for an ASD^2 that is a power law between neighbouring grid points
    (the natural model on a log-spaced LPSD grid; exact for ``f^-k`` spectra).  In both cases the
    band edges are added to the grid by log-log interpolation of ASD^2 when they fall between grid
    points.

    Parameters
    ----------
    f_hz : array_like, shape (n,)
        Frequency grid in Hz (strictly increasing).
    asd : array_like, shape (n,)
        Amplitude spectral density on ``f_hz`` (unit/sqrt(Hz)).
    f0_hz, f1_hz : float
        Band edges in Hz, inside the grid.
    method : {"trapezoid", "powerlaw"}
        Integration rule (see above).

    Returns
    -------
    float
        The rms in the ASD's unit.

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
    for f_a, f_b, p_a, p_b in zip(fa, fbb, pa, pbb, strict=True):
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
    """GRACE-FO noise shaping function ``NSF(f) = sqrt(1 + (f_c / f)^4)``.

    Parameters
    ----------
    f_hz : array_like
        Frequencies in Hz (> 0).
    f_c_hz : float
        Corner frequency in Hz.

    Returns
    -------
    ndarray
    """
    f = np.asarray(f_hz, dtype=float)
    return np.sqrt(1.0 + (f_c_hz / f) ** 4)
