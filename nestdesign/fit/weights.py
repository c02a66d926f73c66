"""Per-point uncertainties for the fit residual ``log(H_model / H_data)``.

Every function returns the 1-sigma of *each* of the two residual components (log-magnitude
in nepers and phase in radians), i.e. of the relative error of ``h`` per quadrature:

* coherence + averages (Bendat & Piersol, *Random Data*, eq. 9.52-9.53): the normalised random
  error of |H| and the phase standard deviation are both ``sqrt((1 - g2) / (2 n g2))``;
* an absolute variance ``E|dh|^2`` or a normalised variance ``E|dh/h|^2`` (SR785 swept sine)
  is shared equally by the two quadratures: ``sigma = sqrt(var / (2 |h|^2))`` resp.
  ``sqrt(nv / 2)``;
* nothing known: the noise floor is *estimated* from the data themselves -- the second
  difference of ``log h`` along the (log-spaced) grid, whose variance is ``6 sigma^2`` for white
  noise on a smooth response; medians in a sliding window keep resonances from inflating it
  and follow noise that changes across the band.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.errors import FitError
from nestdesign.response import FrequencyResponse

__all__ = ["Weights", "data_weights", "estimate_noise_sigma", "estimate_local_sigma", "SIGMA_FLOOR", "ESTIMATED_FLOOR"]

#: Smallest relative error ever assumed (0.01 dB / 0.06 deg): below it instrument calibration,
#: not noise, dominates, and chi-square would be meaningless.
SIGMA_FLOOR = 1e-3

#: Floor of an *estimated* noise level: the SR785 channel match (+-0.02 dB, +-0.5 deg) makes
#: smaller random-error claims from the data's own scatter meaningless.
ESTIMATED_FLOOR = 3e-3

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
    """
    n = int(np.size(h))
    if n < 12:
        return np.full(n, estimate_noise_sigma(h))
    parts = _second_differences(h)
    m = n - 2
    a = 0.5 * (np.abs(parts[:m]) + np.abs(parts[m:]))
    half = max(8, n // 8) if window is None else max(1, window // 2)
    loc = np.array([np.median(a[max(0, i - half) : i + half + 1]) for i in range(m)])
    loc = np.concatenate([[loc[0]], loc, [loc[-1]]])
    # median|x| of a normal variable is 0.6745 sigma; d2 has variance 6 sigma^2
    return np.maximum(loc / 0.6745 / np.sqrt(6.0), ESTIMATED_FLOOR)


def data_weights(resp: FrequencyResponse, weights: str | ArrayLike = "auto") -> Weights:
    """Choose per-point sigma for ``resp``.

    Parameters
    ----------
    resp : FrequencyResponse
        The (band-limited) data.
    weights : str or array_like
        ``"auto"`` (variance, normalized variance, coherence+averages, else estimated),
        one of ``"coherence"``, ``"variance"``, ``"normalized_variance"``, ``"estimated"``,
        ``"uniform"``, or an array of per-point relative sigma (absolute weights).

    Raises
    ------
    FitError
        If the requested quality figure is absent, or the array has the wrong length.
    """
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
