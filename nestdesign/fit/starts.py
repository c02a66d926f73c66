"""Competing starts from weighted AAA: over-complete rational models that reach the noise floor
(or the largest allowed degree) on de-delayed data, refined by the same weighted NLS as the
vector-fitting order search (:mod:`.search`), so that both are judged by the same residual."""

from __future__ import annotations

import numpy as np

from nestdesign.fit.aaa import aaa_fit
from nestdesign.fit.nls import log_residual, refine
from nestdesign.fit.order import Candidate
from nestdesign.fit.problem import Problem, tau_bounds
from nestdesign.fit.search import MAX_RELATIVE_DEGREE, SEARCH_TOL, candidate

__all__ = ["aaa_candidates", "AAA_MAX_PAIRS", "AAA_REFINE"]

#: Largest AAA start: this many conjugate support pairs (rational degree 2 * n - 1).
AAA_MAX_PAIRS = 7
#: AAA starts refined by NLS (the best by their unrefined weighted residual).
AAA_REFINE = 2


def _delays(prob: Problem) -> list[float]:
    """Normalised delays to de-delay the data with before AAA: the lower bound, and for a free
    delay also the one that flattens the phase slope over the top half of the band."""
    out = [prob.delay.lo * prob.w0]
    if not prob.delay.fixed:
        half = slice(prob.s.size // 2, None)
        ph = np.unwrap(np.angle(prob.h[half]))
        x = np.abs(prob.s[half])
        if x.size >= 3:
            slope = -np.polyfit(x, ph, 1)[0]  # tau_n for exp(-s tau_n), s = j x
            lo, hi = prob.delay.lo * prob.w0, prob.delay.hi * prob.w0
            t = float(np.clip(slope, lo, hi))
            if t > lo * 1.01 + 1e-12:
                out.append(t)
    return out


def aaa_candidates(prob: Problem, nfz: int, nfp: int, relative_degree: int | None,
                   max_pairs: int = AAA_MAX_PAIRS, n_refine: int = AAA_REFINE) -> list[Candidate]:
    """AAA starts (per trial delay and degree cap), screened by their unrefined weighted
    residual; the best ``n_refine`` are refined and returned as order-selection candidates."""
    wt = 1.0 / (np.abs(prob.h) * prob.sigma)
    log_h = np.log(prob.h)
    starts: dict[tuple[int, int, float], tuple[float, object, float]] = {}
    for tau in _delays(prob):
        hd = prob.h * np.exp(prob.s * tau)
        for pairs in sorted({max(1, max_pairs - 3), max_pairs}):
            try:
                m = aaa_fit(prob.s, hd, wt, max_pairs=pairs, stable=prob.stable)
            except (np.linalg.LinAlgError, ValueError):
                continue
            rd = m.poles.size + nfp - m.zeros.size - nfz
            if relative_degree is not None and rd != relative_degree:
                continue
            if not 0 <= rd <= MAX_RELATIVE_DEGREE or m.poles.size == 0:
                continue
            with np.errstate(all="ignore"):
                r = log_residual(prob.s, log_h, m.zeros, m.poles, m.k, tau) / prob.sigma
            chi2 = float(np.sum(r.real**2 + r.imag**2))
            key = (m.zeros.size, m.poles.size, round(tau, 9))
            if np.isfinite(chi2) and (key not in starts or chi2 < starts[key][0]):
                starts[key] = (chi2, m, tau)
    out: list[Candidate] = []
    for _chi2, m, tau in sorted(starts.values(), key=lambda t: t[0])[:n_refine]:
        try:
            res = refine(prob.s, prob.h, prob.sigma, m.zeros, m.poles, m.k, tau=tau,
                         tau_bounds=tau_bounds(prob), stable=prob.stable, tol=SEARCH_TOL,
                         q_max=prob.q_max)
        except (np.linalg.LinAlgError, FloatingPointError, ValueError):
            continue
        if np.isfinite(res.chi2):
            out.append(candidate(prob, res, nfz, nfp))
    return out
