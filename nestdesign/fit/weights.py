"""Per-point uncertainties for the fit residual ``log(H_model / H_data)``.

Every function returns the 1-sigma of *each* of the two residual components (log-magnitude
in nepers and phase in radians), i.e. of the relative error of ``h`` per quadrature:

* coherence + averages (Bendat & Piersol, *Random Data*, eq. 9.52-9.53): the normalised random
  error of |H| and the phase standard deviation are both ``sqrt((1 - g2) / (2 n g2))``;
* an absolute variance ``E|dh|^2`` or a normalised variance ``E|dh/h|^2`` (SR785 swept sine)
  is shared equally by the two quadratures: ``sigma = sqrt(var / (2 |h|^2))`` resp.
  ``sqrt(nv / 2)``;
* nothing known: the noise floor is *estimated* from the data themselves, before and without
  any rational model -- the second difference of ``log h`` along the (log-spaced) grid, whose
  variance is ``6 sigma^2`` for white noise on a smooth response; medians in a sliding window
  follow noise that changes across the band.  Where the local value rises above the global
  one it must also show the negative lag-1 correlation of white noise (see
  :func:`estimate_local_sigma`), so that the curvature of a sparsely sampled response cannot
  grow into a sigma that absorbs a misfit there.

The SR785 swept-sine "Normalized Variance" columns are not a variance (the manual calls values
near 1 a high signal-to-noise ratio; see :mod:`nestdesign.io.sr785`), so they never set weights.

Every statistical sigma is combined with a **systematic floor** (``floor``, a fraction of |H|,
default :data:`SYSTEMATIC_FLOOR`): ``sigma = hypot(sigma_stat, floor)``, so that a few
ultra-precise points cannot dominate a fit whose real limit is calibration.  The default 0.3 %
(0.026 dB / 0.17 deg) comes from the real files: the SR785's flat MCin2 measurement is matched
by a pure gain to a 90th-percentile |dH/H| of 0.34 %, the instrument's channel-match spec is
+-0.02 dB / +-0.5 deg, and the DTT DARM file's coherence (gamma^2 = 0.99999 at 5 averages)
would claim 0.1 %.

:func:`find_outliers` de-weights isolated spikes (mains lines, glitches, a notch no point
resolves) found model-free: a point far off the line through its two neighbours while the
neighbours agree with each other.  They are listed, never silently dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.errors import FitError
from nestdesign.response import FrequencyResponse

__all__ = ["Weights", "data_weights", "estimate_noise_sigma", "estimate_local_sigma",
           "find_outliers", "SIGMA_FLOOR", "ESTIMATED_FLOOR", "SYSTEMATIC_FLOOR"]

#: Smallest relative error ever assumed (0.01 dB / 0.06 deg): below it instrument calibration,
#: not noise, dominates, and chi-square would be meaningless.
SIGMA_FLOOR = 1e-3

#: Floor of an *estimated* noise level: the SR785 channel match (+-0.02 dB, +-0.5 deg) makes
#: smaller random-error claims from the data's own scatter meaningless.
ESTIMATED_FLOOR = 3e-3

#: Default systematic-error floor (fraction of |H|, per quadrature); see the module docstring.
SYSTEMATIC_FLOOR = 3e-3

#: A spike must stand this many (local) sigma and :data:`SPIKE_MIN` nepers off its neighbours.
SPIKE_Z = 6.0
SPIKE_MIN = 0.3
#: At most this fraction of the points is ever de-weighted as outliers.
OUTLIER_MAX_FRACTION = 0.05

_KINDS = ("auto", "coherence", "variance", "normalized_variance", "estimated", "uniform")


@dataclass(frozen=True)
class Weights:
    """Per-point sigma and how it was obtained.

    ``absolute`` is true when sigma comes from the file's quality figures (or the user), so that
    chi-square per degree of freedom should be ~1 for a correct model.  An ``estimated`` noise
    floor is used for the same test but reported as such; ``uniform`` has no scale at all.
    """

    sigma: NDArray[np.float64]
    kind: str
    absolute: bool
    floor: float = 0.0
    stat_sigma: NDArray[np.float64] | None = None
    deweighted: tuple[dict, ...] = ()


def _second_differences(h: ArrayLike) -> NDArray[np.float64]:
    lh = np.log(np.asarray(h, dtype=complex))
    d1 = np.diff(lh)
    d1 = d1.real + 1j * np.angle(np.exp(1j * d1.imag))
    d2 = np.diff(d1)
    return np.concatenate([d2.real, d2.imag])


def estimate_noise_sigma(h: ArrayLike) -> float:
    """Robust per-quadrature noise level of ``log h`` from second differences (see module doc)."""
    if np.size(h) < 5:
        return ESTIMATED_FLOOR
    parts = _second_differences(h)
    mad = np.median(np.abs(parts - np.median(parts)))
    return max(1.4826 * mad / np.sqrt(6.0), ESTIMATED_FLOOR)


def estimate_local_sigma(h: ArrayLike, window: int | None = None) -> NDArray[np.float64]:
    """Per-point noise level: the robust second-difference estimate in a sliding window.

    Swept-sine noise is rarely uniform across decades (low-frequency bins are noisier), so the
    scale is estimated locally: ``1.4826 * median|d2| / sqrt(6)`` over ``window`` neighbours
    (default max(17, n/4)), floored at :data:`ESTIMATED_FLOOR`.

    A second difference cannot tell noise from the curvature of a sparsely sampled response,
    but their correlation can: for white noise adjacent second differences correlate as
    ``E[d2_i d2_(i+1)] = -4 sigma^2``, for a smooth curve positively.  Wherever the local
    value exceeds the global median, it is limited to ``sqrt(-mean(d2_i d2_(i+1)) / 4)`` over
    the window (no less than the global value), so curvature never becomes "noise" that would
    absorb a misfit there.
    """
    n = int(np.size(h))
    if n < 12:
        return np.full(n, estimate_noise_sigma(h))
    parts = _second_differences(h)
    m = n - 2
    a = 0.5 * (np.abs(parts[:m]) + np.abs(parts[m:]))
    half = max(8, n // 8) if window is None else max(1, window // 2)
    loc = np.array([np.median(a[max(0, i - half) : i + half + 1]) for i in range(m)])
    # median|x| of a normal variable is 0.6745 sigma; d2 has variance 6 sigma^2
    loc = loc / 0.6745 / np.sqrt(6.0)
    glob = float(np.median(loc))
    prod = 0.5 * (parts[: m - 1] * parts[1:m] + parts[m : 2 * m - 1] * parts[m + 1 :])
    cov = np.array([-np.mean(prod[max(0, i - half) : min(m - 1, i + half + 1)])
                    for i in range(m)])
    white = np.sqrt(np.maximum(cov, 0.0) / 4.0)
    loc = np.where(loc > glob, np.minimum(loc, np.maximum(white, glob)), loc)
    loc = np.concatenate([[loc[0]], loc, [loc[-1]]])
    return np.maximum(loc, ESTIMATED_FLOOR)


def find_outliers(f_hz: NDArray, h: NDArray, sigma: NDArray) -> tuple[NDArray, tuple[dict, ...]]:
    """De-weight isolated spikes; returns (new sigma, records of the de-weighted points).

    For each interior point the deviation of ``log h`` from the line (in log f) through its two
    neighbours is compared with the same deviation two points away on either side (which does
    not involve the point).
    A point is a spike when its deviation exceeds :data:`SPIKE_MIN` nepers and
    :data:`SPIKE_Z` times both its sigma and the neighbours' deviations.  Its sigma is raised
    to the deviation (it still counts, as one point of unit weight in the chi-square, but
    cannot pull the model); at most :data:`OUTLIER_MAX_FRACTION` of the points, largest first.
    """
    n = h.size
    sig = np.asarray(sigma, float).copy()
    if n < 5:
        return sig, ()
    lh = np.log(h)
    x = np.log(f_hz)
    dev = np.zeros(n)
    for i in range(1, n - 1):
        t = (x[i] - x[i - 1]) / (x[i + 1] - x[i - 1])
        d = lh[i + 1] - lh[i - 1]
        d = d.real + 1j * np.angle(np.exp(1j * d.imag))
        e = lh[i] - (lh[i - 1] + t * d)
        dev[i] = abs(e.real + 1j * np.angle(np.exp(1j * e.imag)))
    cand = []
    for i in range(2, n - 2):
        # a spike at i also shows (halved) at i +- 1, whose lines pass through it; the points
        # two away do not involve i and must be quiet
        neigh = max(dev[i - 2], dev[i + 2], 1e-300)
        if dev[i] > SPIKE_MIN and dev[i] > SPIKE_Z * sig[i] and dev[i] > SPIKE_Z * neigh:
            cand.append(i)
    cand = sorted(cand, key=lambda i: -dev[i])[: int(OUTLIER_MAX_FRACTION * n)]
    recs = []
    for i in sorted(cand):
        recs.append({"f_hz": float(f_hz[i]), "deviation": round(float(dev[i]), 4),
                     "sigma_was": float(sig[i]),
                     "reason": "isolated spike off its neighbours (mains line, glitch or an "
                               "unresolved notch)"})
        sig[i] = max(sig[i], dev[i])
    return sig, tuple(recs)


def data_weights(resp: FrequencyResponse, weights: str | ArrayLike = "auto", *,
                 floor: float = SYSTEMATIC_FLOOR, outliers: bool = True) -> Weights:
    """Choose per-point sigma for ``resp``.

    Parameters
    ----------
    resp : FrequencyResponse
        The (band-limited) data.
    weights : str or array_like
        ``"auto"`` (variance, normalized variance, coherence+averages, else estimated),
        one of ``"coherence"``, ``"variance"``, ``"normalized_variance"``, ``"estimated"``,
        ``"uniform"``, or an array of per-point relative sigma (absolute weights).
    floor : float
        Systematic-error floor (fraction of |H|) combined with every sigma; 0 disables it.
    outliers : bool
        De-weight isolated spikes (:func:`find_outliers`); they are listed in
        ``Weights.deweighted``.

    Raises
    ------
    FitError
        If the requested quality figure is absent, or the array has the wrong length.
    """
    if not (np.isfinite(floor) and 0.0 <= floor < 1.0):
        raise FitError(f"floor: expected a fraction of |H| in [0, 1), got {floor!r}")
    w = _statistical(resp, weights)
    if w.kind == "uniform":
        return w
    sig = np.hypot(w.sigma, floor)
    recs: tuple[dict, ...] = ()
    if outliers:
        sig, recs = find_outliers(resp.f_hz, resp.h, sig)
    return Weights(sig, w.kind, w.absolute, floor, w.sigma, recs)


def _statistical(resp: FrequencyResponse, weights) -> Weights:
    n = resp.n_points
    mag = np.maximum(np.abs(resp.h), 1e-300)
    if not isinstance(weights, str):
        sig = np.asarray(weights, dtype=float).reshape(-1)
        if sig.size != n or not np.all(np.isfinite(sig)) or np.any(sig <= 0):
            raise FitError(
                f"weights: expected {n} finite positive relative sigmas, got {sig.size} values"
            )
        return Weights(np.maximum(sig, SIGMA_FLOOR), "user", True)
    if weights not in _KINDS:
        raise FitError(f"weights: unknown kind {weights!r}; expected one of {_KINDS} or an array")
    kind = weights
    if kind == "auto":
        if resp.variance is not None:
            kind = "variance"
        elif resp.normalized_variance is not None:
            kind = "normalized_variance"
        elif resp.coherence is not None and resp.averages is not None:
            kind = "coherence"
        else:
            kind = "estimated"
    if kind == "variance":
        if resp.variance is None:
            raise FitError(f"weights='variance' but {resp._label()} has no variance column")
        sig = np.sqrt(resp.variance / 2.0) / mag
    elif kind == "normalized_variance":
        if resp.normalized_variance is None:
            raise FitError(f"weights='normalized_variance' but {resp._label()} has none")
        sig = np.sqrt(resp.normalized_variance / 2.0)
    elif kind == "coherence":
        if resp.coherence is None or resp.averages is None:
            raise FitError(
                f"weights='coherence' needs coherence and averages; {resp._label()} has "
                f"coherence={'yes' if resp.coherence is not None else 'no'}, "
                f"averages={resp.averages}"
            )
        g2 = np.clip(resp.coherence, 1e-12, 1.0)
        sig = np.sqrt((1.0 - g2) / (2.0 * resp.averages * g2))
    elif kind == "estimated":
        return Weights(estimate_local_sigma(resp.h), "estimated", False)
    else:
        return Weights(np.full(n, 0.1), "uniform", False)
    return Weights(np.maximum(sig, SIGMA_FLOOR), kind, True)
