"""Summaries of Monte-Carlo samples: quantiles, the worst draw, binomial intervals of a yield."""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.stats import beta, norm

__all__ = ["QUANTILES", "summarize", "clopper_pearson", "wilson", "yield_interval", "WORSE"]

#: quantiles reported for every metric (name -> probability)
QUANTILES = {"q01": 0.01, "q05": 0.05, "q16": 0.16, "q84": 0.84, "q95": 0.95, "q99": 0.99}

#: which direction is worse per metric: "low" (margins), "high" (noise), "far" (from nominal, log)
WORSE = {
    "ugf_hz": "far", "phase_margin_deg": "low", "gain_margin_db": "low", "modulus_margin": "low",
    "disk_margin": "low", "delay_margin_s": "low", "stable": "low", "hard_goals_met": "low",
    "worst_margin_db": "low", "rms_rad": "high", "pointing_std_nested_rad": "high", "saa_peak_rad": "high",
}


def clopper_pearson(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Exact (Clopper-Pearson) two-sided interval of a binomial proportion ``k / n``."""
    if n <= 0:
        return (math.nan, math.nan)
    a = 1.0 - confidence
    lo = 0.0 if k == 0 else float(beta.ppf(a / 2, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1 - a / 2, k + 1, n - k))
    return lo, hi


def wilson(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``k / n``."""
    if n <= 0:
        return (math.nan, math.nan)
    z = float(norm.ppf(0.5 + confidence / 2))
    p = k / n
    den = 1 + z * z / n
    c = (p + z * z / (2 * n)) / den
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, c - h), min(1.0, c + h)


def yield_interval(k: int, n: int, confidence: float = 0.95) -> dict[str, Any]:
    """``{value, ci_low, ci_high, k, n, method, confidence}`` (Clopper-Pearson, Wilson alongside)."""
    lo, hi = clopper_pearson(k, n, confidence)
    wl, wh = wilson(k, n, confidence)
    return {"value": k / n if n else math.nan, "ci_low": lo, "ci_high": hi, "k": int(k), "n": int(n),
            "method": "clopper-pearson", "confidence": confidence, "wilson": [wl, wh]}


def _f(x: float) -> float | None:
    return float(x) if np.isfinite(x) else (None if np.isnan(x) else float(x))


def summarize(values: NDArray, indices: Sequence[int], nominal: float, metric: str,
              parameters: Mapping[int, Any]) -> dict[str, Any]:
    """Nominal, median, quantiles and the worst draw of one metric over the draws.

    NaN values (undefined: no crossover, a failed analysis) are left out of the quantiles and
    counted in ``n_undefined``; +-inf (an infinite gain margin) takes part as such.
    """
    v = np.asarray(values, dtype=float)
    idx = np.asarray(indices)
    ok = ~np.isnan(v)
    out: dict[str, Any] = {"nominal": _f(nominal), "n_undefined": int((~ok).sum())}
    if not ok.any():
        out.update({"median": None, **{k: None for k in QUANTILES}, "worst": None})
        return out
    vv, ii = v[ok], idx[ok]
    out["median"] = _f(float(np.quantile(vv, 0.5, method="inverted_cdf")))
    for k, q in QUANTILES.items():
        out[k] = _f(float(np.quantile(vv, q, method="inverted_cdf")))
    how = WORSE.get(metric, "low")
    if how == "far" and np.isfinite(nominal) and nominal > 0:
        score = np.abs(np.log(np.where(vv > 0, vv, np.nan) / nominal))
        j = int(np.nanargmax(score)) if np.isfinite(score).any() else 0
    elif how == "high":
        j = int(np.argmax(vv))
    else:
        j = int(np.argmin(vv))
    out["worst"] = {"value": _f(vv[j]), "index": int(ii[j]), "parameters": parameters.get(int(ii[j]))}
    return out
