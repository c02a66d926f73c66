"""The verdict of a fit -- ``good``, ``usable`` or ``failed`` -- and the evidence it rests on.

``good``
    the residual is consistent with the noise: chi-square per degree of freedom within the
    chi-square acceptance band and the residual signs white (runs test), with weights from the
    file's quality figures or an estimated noise floor;
``usable``
    not consistent with the noise, but the *systematic* part of the residual -- the complex
    log-residual averaged over :data:`SMOOTH` neighbouring points, less :data:`NOISE_K` times
    its noise (``sigma sqrt(2 / SMOOTH)`` for the modulus) -- stays below :data:`USABLE_LEVEL` everywhere; the detail says
    how large it is and where (``max systematic |dH/H| 8 % at 610-1083 Hz``);
``failed``
    anything else.  :func:`nestdesign.fit.fit_plant` warns and raises unless told to accept it;
    ``nestdesign fit`` exits with status 1.

Averaging before judging keeps random scatter (which averages out) from being called
systematic, and keeps a misfit (which does not) from hiding inside a large sigma: the sigma only
enters as the noise of the average.  A chi2/dof far below 1 (< :data:`LOW_CHI2`) with weights
from the file says those weights are too large, by ~1/sqrt(chi2/dof).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["Verdict", "judge", "systematic_error", "worst_band", "USABLE_LEVEL", "LOW_CHI2",
           "SMOOTH"]

#: Largest systematic relative error (|dH/H|) a ``usable`` model may have.
USABLE_LEVEL = 0.2
#: chi2/dof below this says the weights are too large.
LOW_CHI2 = 0.25
#: Fewest consecutive points a failed fit's usable part (named in its detail) must span.
MIN_USABLE_RUN = 10
#: Points averaged to separate a systematic misfit from noise.
SMOOTH = 5
#: Noise allowance of the average, in its standard deviations (the maximum over a band of
#: ~100 averages of pure noise stays below ~3).
NOISE_K = 3.0


@dataclass(frozen=True)
class Verdict:
    """Outcome of :func:`judge`."""

    verdict: str
    detail: str
    worst_band_hz: tuple[float, float] | None
    systematic_max: float
    weights_too_large_by: float | None = None


def _window_sum(x: NDArray, n: int) -> NDArray:
    return np.convolve(x, np.ones(n), mode="same")


def systematic_error(r: NDArray, sigma: NDArray, n: int = SMOOTH) -> NDArray[np.float64]:
    """Per-point systematic |dH/H|: the inverse-variance weighted mean of the complex
    log-residual ``r`` over ``n`` neighbouring points (so de-weighted points hardly count), less
    NOISE_K times the noise of that mean, mapped to a relative error (>= 0)."""
    n = max(1, min(n, r.size))
    w = 1.0 / np.asarray(sigma, float) ** 2
    sw = _window_sum(w, n)
    rbar = (_window_sum(w * r.real, n) + 1j * _window_sum(w * r.imag, n)) / sw
    # sqrt(2 / sw) is the rms modulus of that mean's noise (_mean_noise)
    return np.expm1(np.maximum(np.abs(rbar) - NOISE_K * np.sqrt(2.0 / sw), 0.0))


def _mean_noise(sigma: NDArray, n: int = SMOOTH) -> NDArray[np.float64]:
    """rms modulus of the inverse-variance weighted mean of complex noise over ``n`` points."""
    n = max(1, min(n, np.size(sigma)))
    return np.sqrt(2.0 / _window_sum(1.0 / np.asarray(sigma, float) ** 2, n))


def true_runs(mask: NDArray) -> list[tuple[int, int]]:
    """``(first, last)`` indices of each run of consecutive True values of ``mask``."""
    ok = np.concatenate([[False], np.asarray(mask, bool), [False]])
    edges = np.flatnonzero(np.diff(ok.astype(int)))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def worst_band(f_hz: NDArray, sys_err: NDArray) -> tuple[float, float] | None:
    """The contiguous band around the largest systematic error where it exceeds half of it."""
    if sys_err.size == 0 or not np.any(sys_err > 0):
        return None
    i = int(np.argmax(sys_err))
    lo = hi = i
    half = 0.5 * sys_err[i]
    while lo > 0 and sys_err[lo - 1] >= half:
        lo -= 1
    while hi < sys_err.size - 1 and sys_err[hi + 1] >= half:
        hi += 1
    return float(f_hz[lo]), float(f_hz[hi])


def _band_text(band: tuple[float, float] | None) -> str:
    if band is None:
        return ""
    a, b = band
    return f" at {a:.4g} Hz" if a == b else f" at {a:.4g}-{b:.4g} Hz"


def _usable_part(f_hz: NDArray, sys_err: NDArray, sigma: NDArray) -> str:
    """For a failed fit: the widest run of at least :data:`MIN_USABLE_RUN` points whose
    systematic error stays within :data:`USABLE_LEVEL` where the data resolve that level (the
    noise allowance of the running mean below it), i.e. where this model could still serve."""
    resolved = NOISE_K * _mean_noise(sigma) < np.log1p(USABLE_LEVEL)
    runs = [(a, b) for a, b in true_runs((sys_err <= USABLE_LEVEL) & resolved) if b - a + 1 >= MIN_USABLE_RUN]
    if not runs:
        return ""
    a, b = max(runs, key=lambda r: np.log(f_hz[r[1]] / f_hz[r[0]]))
    return (f"; within {USABLE_LEVEL:.0%} only at {f_hz[a]:.4g}-{f_hz[b]:.4g} Hz "
            f"({b - a + 1} of {f_hz.size} points)")


def judge(f_hz: NDArray, r: NDArray, sigma: NDArray, *, chi2_dof: float, passes: bool,
          weights_kind: str, meaningful: bool, stat_dominates: bool,
          whiteness_z: float | None = None) -> Verdict:
    """Verdict of a fit from its complex log-residual ``r`` and per-point ``sigma``.

    Parameters
    ----------
    f_hz, r, sigma : ndarray
        Frequencies, residual ``log(H_model / H_data)``, per-quadrature sigma used.
    chi2_dof : float
        chi-square per degree of freedom.
    passes : bool
        chi-square and whiteness tests both passed.
    weights_kind : str
        Where sigma came from (named in the detail).
    meaningful : bool
        sigma is a noise statement (file quality figures, user sigma or the estimated floor);
        ``uniform`` weights can never make a fit ``good``.
    stat_dominates : bool
        The statistical sigma, not the systematic floor, dominates (only then does a small
        chi2 say the weights are wrong).
    whiteness_z : float, optional
        Runs-test z of the residual signs (named in the detail).
    """
    sys_err = systematic_error(r, sigma)
    smax = float(sys_err.max()) if sys_err.size else 0.0
    band = worst_band(f_hz, sys_err)
    rel = np.abs(np.expm1(r))
    white = "" if whiteness_z is None else f", residual whiteness z {whiteness_z:.2f}"
    stats = (f"chi2/dof {chi2_dof:.3g} with {weights_kind} weights{white}, median |dH/H| "
             f"{np.median(rel):.2%}")
    low = None
    if meaningful and chi2_dof < LOW_CHI2 and stat_dominates:
        low = float(1.0 / np.sqrt(max(chi2_dof, 1e-12)))
    if passes and meaningful:
        verdict, head = "good", "consistent with the noise"
    elif smax <= USABLE_LEVEL:
        verdict = "usable"
        head = (f"max systematic |dH/H| {smax:.1%}{_band_text(band)}" if smax > 0
                else "no systematic residual resolved")
        if not meaningful:
            head += " (uniform weights: no noise statement)"
    else:
        verdict = "failed"
        head = f"systematic |dH/H| up to {smax:.0%}{_band_text(band)}" + _usable_part(f_hz, sys_err, sigma)
    return Verdict(verdict, f"{verdict}: {head} ({stats})", band, smax, low)
