"""Degenerate roots of a chosen model -- duplicates, complex poles at the Q cap, roots far
outside the band -- and their removal (except below the band) by refitting without them.

A degenerate root is removed (alone, or with the nearest root of the other kind and the same
type, which keeps the relative degree) and the rest refined by the same NLS; the smaller model
replaces the chosen one when it is as good by the criterion the choice used: it still passes
the noise-floor tests if the chosen one did, otherwise its Bayesian information criterion, with
chi-square rescaled by the chosen model's chi2/dof (the residual scale the data show), is no
higher.  A complex pole at the Q cap (its Q undetermined by the data) is also restarted well
damped; that refit of the same size replaces a chosen model that passes the noise-floor tests
when it passes them too, and otherwise when it has fewer degenerate roots and a (rescaled)
chi-square at most 1 higher.  Roots that no such refit can spare stay, and
:func:`nestdesign.fit.result.root_flags` names them.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from nestdesign.fit.nls import NlsResult
from nestdesign.fit.order import Candidate
from nestdesign.fit.problem import Problem, tau_bounds
from nestdesign.fit.search import PRUNE_SCREEN, refit_without

__all__ = ["degenerate", "repair", "DUPLICATE_TOL", "OUTSIDE", "Q_CAP_FRACTION", "MAX_ROUNDS"]

#: Roots closer than this (relative) are duplicates.
DUPLICATE_TOL = 1e-2
#: Roots this far outside the band (factor) are degenerate.
OUTSIDE = 10.0
#: A complex pole with Q at or above this fraction of the cap sits at the cap.
Q_CAP_FRACTION = 0.98
#: At most this many roots (or pairs) removed.
MAX_ROUNDS = 6


def _up(roots: NDArray) -> NDArray:
    return roots[roots.imag >= 0]


def degenerate(roots: NDArray, x_band: tuple[float, float], q_max: float | None,
               n_fixed: int = 0) -> list[tuple[complex, str]]:
    """``(root, reason)`` for each degenerate free root (upper-half-plane representative).

    Parameters
    ----------
    roots : ndarray
        Roots (conjugate pairs complete), fixed roots last; any consistent unit.
    x_band : (lo, hi)
        The band in the same unit (``|s|`` of its edges).
    q_max : float or None
        Q cap of complex poles (``None`` for zeros, which have none).
    n_fixed : int
        Trailing fixed roots, which are never degenerate.
    """
    up = _up(np.asarray(roots, dtype=complex)[: len(roots) - n_fixed])
    return [(up[i], why) for i, why in degenerate_positions(up, x_band, q_max)]


def degenerate_positions(up: NDArray, x_band: tuple[float, float], q_max: float | None) -> list[tuple[int, str]]:
    """``(index, reason)`` of each degenerate root among upper-half-plane free roots ``up`` (see
    :func:`degenerate`); by position, so that of two equal roots only the second is a duplicate."""
    lo, hi = x_band
    out: list[tuple[int, str]] = []
    for i, r in enumerate(up):
        mag = abs(r)
        if any(abs(r - o) <= DUPLICATE_TOL * max(mag, 1e-300) for o in up[:i]):
            out.append((i, "duplicate"))
        if (q_max is not None and r.imag > 0 and r.real < 0 and np.isfinite(q_max)
                and mag / (2 * -r.real) >= Q_CAP_FRACTION * q_max):
            out.append((i, "Q cap"))
        if mag > OUTSIDE * hi or 0 < mag < lo / OUTSIDE:
            out.append((i, "outside"))
    return out


def _without(roots: NDArray, r: complex) -> NDArray:
    """``roots`` less ``r`` (and its conjugate when complex)."""
    i = int(np.argmin(np.abs(roots - r)))
    out = np.delete(roots, i)
    if r.imag != 0:
        out = np.delete(out, int(np.argmin(np.abs(out - np.conj(r)))))
    return out


def _partner(roots: NDArray, r: complex) -> complex | None:
    """The root of ``roots`` of the same type (real / pair) nearest to ``r``."""
    up = _up(roots)
    same = up[(up.imag > 0) == (r.imag > 0)]
    return None if same.size == 0 else complex(same[np.argmin(np.abs(same - r))])


def _bad(res: NlsResult, prob: Problem) -> tuple[list, list]:
    """Degenerate zeros and poles of ``res`` (normalised units)."""
    x_band = (float(np.abs(prob.s).min()), float(np.abs(prob.s).max()))
    return (degenerate(res.zeros, x_band, None),
            degenerate(res.poles, x_band, prob.q_max if prob.stable else None))


def _trials(res: NlsResult, prob: Problem) -> list[tuple[NDArray, NDArray]]:
    """Models without one duplicate, Q-cap or far-above-the-band root.  Roots far below the
    band are left to :func:`~nestdesign.fit.search.simplify` (such a root acts as an
    integrator or differentiator in the band: essential, not removable)."""
    hi = float(np.abs(prob.s).max())
    bad_z, bad_p = ([b for b in bad if b[1] != "outside" or abs(b[0]) > hi] for bad in _bad(res, prob))
    out = []
    for r, _ in bad_z:
        out.append((_without(res.zeros, r), res.poles))
        p = _partner(res.poles, r)
        if p is not None:
            out.append((_without(res.zeros, r), _without(res.poles, p)))
    for r, why in bad_p:
        out.append((res.zeros, _without(res.poles, r)))
        if why == "Q cap":  # the same pair restarted well damped (Q 0.7): a refit, not a removal
            p = abs(r) * np.exp(1j * (np.pi - np.arccos(1 / 1.4)))
            out.append((res.zeros, np.concatenate([_without(res.poles, r), [p, np.conj(p)]])))
        z = _partner(res.zeros, r)
        if z is not None:
            out.append((_without(res.zeros, z), _without(res.poles, r)))
    return out


def _n_bad(c: Candidate, prob: Problem) -> int:
    return sum(len(b) for b in _bad(c.result, prob))


def _as_good(trial: Candidate, chosen: Candidate, prob: Problem) -> bool:
    if chosen.passes:
        return trial.passes
    scale = max(1.0, chosen.chi2_dof)
    d_chi2 = (trial.chi2 - chosen.chi2) / scale
    if trial.n_params == chosen.n_params:  # a refit of the same size: fewer degenerate roots
        return d_chi2 <= 1.0 and _n_bad(trial, prob) < _n_bad(chosen, prob)
    return d_chi2 <= (chosen.n_params - trial.n_params) * np.log(prob.n_obs)


def _rank(c: Candidate) -> tuple:
    """Passing models first, then the fewest parameters, then the lowest chi2."""
    return (not c.passes, c.n_params, c.chi2)


def repair(prob: Problem, chosen: Candidate, cands: list[Candidate], relative_degree,
           nfz: int, nfp: int) -> Candidate:
    """Remove degenerate roots of ``chosen`` while a refit without them is as good (see the
    module docstring); refined trials are appended to ``cands``."""
    bounds = tau_bounds(prob)
    log_h = np.log(prob.h)
    for _ in range(MAX_ROUNDS):
        r: NlsResult = chosen.result
        best = None
        for zeros, poles in _trials(r, prob):
            c = refit_without(prob, r, zeros, poles, nfz, nfp, relative_degree, bounds, log_h,
                              screen=PRUNE_SCREEN * max(prob.n_obs, chosen.chi2), sign_free=True)
            if c is not None and _as_good(c, chosen, prob) and (best is None or _rank(c) < _rank(best)):
                best = c
        if best is None:
            break
        cands.append(best)
        chosen = best
    return chosen
