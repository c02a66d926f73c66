"""Order search: linear (vector-fitting) starts per order over a delay grid, grown warm starts,
weighted NLS refinement, backward elimination and simplification of the chosen model.

All functions work on a :class:`~nestdesign.fit.problem.Problem` (normalised units).
"""

from __future__ import annotations

import contextlib
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from nestdesign.errors import FitError
from nestdesign.fit.delay import delay_grid
from nestdesign.fit.nls import NlsResult, log_residual, refine
from nestdesign.fit.order import Candidate, whiteness_z
from nestdesign.fit.problem import Problem, tau_bounds
from nestdesign.fit.vectfit import numerator_for_poles, split_real_complex, vectfit_poles

__all__ = ["order_candidates", "forward_search", "prune", "simplify", "candidate",
           "MAX_POLES", "MAX_RELATIVE_DEGREE", "SEARCH_TOL"]

MAX_POLES = 10
MAX_RELATIVE_DEGREE = 4
#: Median per-point sigma above which the data are treated as noise (no model can be claimed).
NOISE_SIGMA = 0.5
#: Stop the automatic search after this many parameter counts without a BIC improvement.
PATIENCE = 4
#: Linear starts refined by NLS per parameter count.
N_REFINE = 1
#: Orders (free poles) for which the whole delay grid is scanned.
GRID_ORDERS = MAX_POLES
#: Backward elimination refines a reduced model only if its unrefined chi2/n is below this.
PRUNE_SCREEN = 20.0
#: Solver tolerance while screening orders; the chosen model is polished to 1e-10.
SEARCH_TOL = 1e-5
#: Tolerance and evaluation budget of the final polish (and of the simplified model).
POLISH_TOL = 1e-8
POLISH_NFEV = 60
#: Points used by the vector-fitting pole relocation (the numerator and NLS use all).
VF_MAX_POINTS = 300
#: Vector-fitting iterations (on half as many points) when scanning the delay grid.
COARSE_ITER = 5


def candidate(prob: Problem, res: NlsResult, nfz: int = 0, nfp: int = 0) -> Candidate:
    """Wrap a refined model as an order-selection candidate."""
    n_par = res.structure.n_params
    return Candidate(res.zeros.size + nfz, res.poles.size + nfp, n_par, res.chi2,
                     prob.n_obs - n_par, whiteness_z(res.residual), res)


def order_candidates(order, nfz: int, nfp: int, relative_degree: int | None) -> list[tuple[int, int]]:
    """Free (nz, np) pairs, ordered by parameter count."""
    if order != "auto":
        try:
            nz_t, np_t = (int(v) for v in order)
        except (TypeError, ValueError):
            raise FitError(f"order: expected 'auto' or (nz, np), got {order!r}") from None
        nz, np_ = nz_t - nfz, np_t - nfp
        if nz < 0 or np_ < 0:
            raise FitError(
                f"order=({nz_t}, {np_t}) is smaller than the fixed roots "
                f"({nfz} zeros, {nfp} poles)"
            )
        if relative_degree is not None and np_t - nz_t != relative_degree:
            raise FitError(
                f"order=({nz_t}, {np_t}) contradicts relative_degree={relative_degree}"
            )
        return [(nz, np_)]
    out = []
    for np_ in range(0, MAX_POLES + 1):
        for nz in range(0, np_ + nfp - nfz + 1):
            rd = (np_ + nfp) - (nz + nfz)
            if relative_degree is not None:
                if rd != relative_degree:
                    continue
            elif not 0 <= rd <= MAX_RELATIVE_DEGREE:
                continue
            out.append((nz, np_))
    if not out:
        raise FitError(
            f"no order is compatible with relative_degree={relative_degree} and the fixed roots "
            f"({nfz} zeros, {nfp} poles)"
        )
    return sorted(out, key=lambda t: (t[0] + t[1], t[1]))


class _Initialiser:
    """Linear initial models: vector-fit poles per (n_poles, delay), the delay from a grid.

    The grid is scanned with a few cheap vector-fit iterations; the winning delay (and the
    delay of the best refined model so far, ``hint``) get a fully converged vector fit.
    """

    def __init__(self, prob: Problem) -> None:
        self.prob = prob
        self.taus = delay_grid(prob.delay) * prob.w0
        self.cache: dict[tuple[int, float, int], NDArray] = {}
        self.wt = 1.0 / (np.abs(prob.h) * prob.sigma)
        self.log_h = np.log(prob.h)
        self.hint: float | None = None
        self.grid_best: float | None = None
        n = prob.s.size
        # pole relocation on at most VF_MAX_POINTS points (evenly in index, ends kept)
        self.sub = np.unique(np.linspace(0, n - 1, min(n, VF_MAX_POINTS)).round().astype(int))
        self.sub_coarse = np.unique(
            np.linspace(0, n - 1, min(n, VF_MAX_POINTS // 2)).round().astype(int))

    def _poles(self, n: int, tau: float, n_iter: int) -> NDArray:
        key = (n, float(tau), n_iter)
        if key not in self.cache:
            p = self.prob
            idx = self.sub if n_iter > COARSE_ITER else self.sub_coarse
            hd = p.h[idx] * np.exp(p.s[idx] * tau)
            self.cache[key] = vectfit_poles(p.s[idx], hd, self.wt[idx], n, stable=p.stable,
                                            n_iter=n_iter)
        return self.cache[key]

    def _model(self, nz: int, poles: NDArray, tau: float, idx: NDArray | None = None):
        """Numerator and chi2 for given poles and delay (on the points ``idx``, default all)."""
        p = self.prob
        sl = slice(None) if idx is None else idx
        s, h, wt = p.s[sl], p.h[sl], self.wt[sl]
        zeros, k = numerator_for_poles(s, h * np.exp(s * tau), wt, poles, nz)
        if k == 0 or not np.isfinite(k) or not np.all(np.isfinite(zeros)):
            return None
        r = log_residual(s, self.log_h[sl], zeros, poles, k, tau) / p.sigma[sl]
        return float(np.sum(r.real**2 + r.imag**2)), zeros, poles, k, tau

    def initial(self, nz: int, np_: int):
        """Best linear model (chi2, zeros, poles, k, tau) of this order, normalised units.

        The full delay grid is scanned only while no refined model exists yet (``hint`` is
        None) or for the first orders; afterwards the refined delay of the best model so far and
        the grid's earlier winner are the candidates (the NLS moves the delay jointly anyway).
        """
        grid = self.hint is None or np_ <= GRID_ORDERS
        coarse = None
        if grid:
            for tau in self.taus:
                m = self._model(nz, self._poles(np_, tau, COARSE_ITER), tau, self.sub_coarse)
                if m is not None and (coarse is None or m[0] < coarse[0]):
                    coarse = m
            if coarse is not None and np_ > 0:
                self.grid_best = coarse[4]
            finals = [] if coarse is None else [coarse[4]]
        else:
            finals = [self.grid_best if self.grid_best is not None else self.taus[0]]
        if self.hint is not None and not self.prob.delay.fixed and self.hint not in finals:
            finals.append(self.hint)
        best = None  # the coarse chi2 is on a subsample; compare on all points only
        for tau in finals:
            m = self._model(nz, self._poles(np_, tau, 20), tau)
            if m is not None and (best is None or m[0] < best[0]):
                best = m
        if best is None:
            raise FitError("linear initialisation failed for every delay candidate")
        return best


def _warm_starts(init: _Initialiser, prev: list[Candidate], nz: int, np_: int) -> list[tuple]:
    """Grow refined smaller models by the missing roots, placed where their residual peaks:
    one or two real roots, a complex pair, or a resonance/antiresonance doublet (a pole pair and
    a zero pair, slightly detuned) -- the step a lightly damped mode needs, which one-root
    growth can never take."""
    p = init.prob
    out = []
    for c in prev:
        r: NlsResult = c.result
        dz, dp = nz - r.zeros.size, np_ - r.poles.size
        if dz < 0 or dp < 0 or dz + dp == 0 or not (dz + dp <= 2 or (dz, dp) == (2, 2)):
            continue
        res = log_residual(p.s, init.log_h, r.zeros, r.poles, r.k, r.tau) / p.sigma
        mag = np.convolve(np.abs(res), np.ones(5) / 5, mode="same")
        x = abs(p.s[int(np.argmax(mag))])

        def grow(n: int, xx: float) -> list[complex]:
            if n == 2:
                re, im = -xx / 6.0, xx * np.sqrt(1 - 1 / 36.0)  # Q = 3
                return [complex(re, im), complex(re, -im)]
            return [complex(-xx, 0.0)] * n

        zeros = np.concatenate([r.zeros, grow(dz, x / 1.03)]) if dz else r.zeros
        poles = np.concatenate([r.poles, grow(dp, x * 1.03)]) if dp else r.poles
        k = r.k * x ** (dp - dz)
        rr = log_residual(p.s, init.log_h, zeros, poles, k, r.tau) / p.sigma
        out.append((float(np.sum(rr.real**2 + rr.imag**2)), zeros, poles, k, r.tau))
    return out


def _fit_order(prob: Problem, start) -> NlsResult:
    _, zeros, poles, k, tau = start
    bounds = tau_bounds(prob)
    return refine(prob.s, prob.h, prob.sigma, zeros, poles, k, tau=tau, tau_bounds=bounds,
                  stable=prob.stable, robust=prob.robust, tol=SEARCH_TOL, q_max=prob.q_max)



def forward_search(prob: Problem, order, nfz: int, nfp: int, relative_degree,
                   cands: list[Candidate], max_params: int | None = None,
                   min_params: int = 0) -> None:
    """Grow the model order (from ``min_params`` parameters) until a candidate reaches the
    noise floor, the BIC stalls for ``PATIENCE`` sizes, or ``max_params`` is exceeded; refined
    candidates are appended to ``cands``."""
    init = _Initialiser(prob)
    groups: dict[int, list[tuple[int, int]]] = {}
    for nz, np_ in order_candidates(order, nfz, nfp, relative_degree):
        groups.setdefault(nz + np_, []).append((nz, np_))
    best_bic, stale = np.inf, 0
    first = len(cands)  # earlier entries (other starts) do not stop this search
    for m in sorted(groups):
        if m + 1 < min_params:
            continue
        if m + 2 >= prob.n_obs or (max_params is not None and m + 1 > max_params):
            break
        linear, warm = [], []
        prev = sorted(cands[first:], key=lambda c: c.chi2)[:2]
        for nz, np_ in groups[m]:
            with contextlib.suppress(FitError, np.linalg.LinAlgError, ValueError):  # no linear start
                linear.append((init.initial(nz, np_), nz, np_))
            warm += [(w, nz, np_) for w in _warm_starts(init, prev, nz, np_)]
        # refine the most promising linear starts of this size and the best grown model
        linear.sort(key=lambda t: t[0][0])
        warm.sort(key=lambda t: t[0][0])
        for start, _nz, _np in linear[:N_REFINE] + warm[:1]:
            try:
                res = _fit_order(prob, start)
            except (np.linalg.LinAlgError, FloatingPointError, ValueError):
                continue
            cands.append(candidate(prob, res, nfz, nfp))
        own = cands[first:]
        if not own:
            continue
        top = min(own, key=lambda c: c.chi2)
        init.hint = top.result.tau
        if any(c.passes for c in own):
            break
        b = min(c.bic() for c in own)
        stale = 0 if b < best_bic else stale + 1
        best_bic = min(best_bic, b)
        if stale >= PATIENCE:
            break


SNAP_RATIO = 1e-3


def _drop_one(roots: NDArray) -> list[NDArray]:
    """Every way of removing one real root or one conjugate pair."""
    rr, cc = split_real_complex(roots)
    out = []
    for i in range(rr.size):
        pairs = np.ravel([[c, np.conj(c)] for c in cc])
        out.append(np.concatenate([np.delete(rr, i).astype(complex), pairs]))
    for i in range(cc.size):
        keep = np.delete(cc, i)
        out.append(np.concatenate([rr.astype(complex), np.ravel([[c, np.conj(c)] for c in keep])]))
    return [np.asarray(o, dtype=complex) for o in out]


def refit_without(prob: Problem, r: NlsResult, zeros: NDArray, poles: NDArray, nfz: int, nfp: int,
                  relative_degree, bounds, log_h: NDArray, *, screen: float,
                  sign_free: bool = False) -> Candidate | None:
    """The model ``r`` refined again on a reduced root set ``zeros``/``poles`` (the gain and delay of
    ``r`` as the start, its log-magnitude offset taken out), or None when the reduced set breaks the
    relative degree, fails the screen (weighted residual of the unrefined start above ``screen``: an
    essential root no refinement recovers) or the refinement fails.

    ``sign_free``: the removed roots may include right-half-plane real roots, whose removal flips the
    gain's sign; the start takes the sign that fits the phase, and the screen judges the phase
    residual wrapped to +-pi.
    """
    rd = poles.size + nfp - zeros.size - nfz
    if rd < 0 or (relative_degree is not None and rd != relative_degree):
        return None
    rr = log_residual(prob.s, log_h, zeros, poles, r.k, r.tau)
    off = rr.real.mean()
    k, ph = r.k, rr.imag
    if sign_free:
        flip = abs(np.angle(np.mean(np.exp(1j * rr.imag)))) > np.pi / 2
        k = -r.k if flip else r.k
        ph = np.angle(np.exp(1j * (rr.imag + np.pi if flip else rr.imag)))
    pre = np.sum(((rr.real - off) / prob.sigma) ** 2 + (ph / prob.sigma) ** 2)
    if pre > screen:
        return None
    try:
        res = refine(prob.s, prob.h, prob.sigma, zeros, poles, k * np.exp(-off), tau=r.tau,
                     tau_bounds=bounds, stable=prob.stable, robust=prob.robust, tol=SEARCH_TOL,
                     q_max=prob.q_max)
    except (np.linalg.LinAlgError, ValueError):
        return None
    return candidate(prob, res, nfz, nfp)


def prune(prob: Problem, chosen: Candidate, cands: list[Candidate], relative_degree,
          nfz: int, nfp: int) -> Candidate:
    """Backward elimination: while removing one root (or pair) of the chosen model and
    re-refining still passes the noise-floor tests, keep the smaller model.  Catches a forward
    search that reached the floor one or two roots late because a smaller start was trapped."""
    bounds = tau_bounds(prob)
    log_h = np.log(prob.h)
    improved = True
    while improved:
        improved = False
        r: NlsResult = chosen.result
        trials = [(z, r.poles) for z in _drop_one(r.zeros)]
        trials += [(r.zeros, p) for p in _drop_one(r.poles)]
        best = None
        for zeros, poles in trials:
            c = refit_without(prob, r, zeros, poles, nfz, nfp, relative_degree, bounds, log_h,
                              screen=PRUNE_SCREEN * prob.n_obs)
            if c is not None and c.passes and (best is None or c.chi2 < best.chi2):
                best = c
        if best is not None:
            cands.append(best)
            chosen, improved = best, True
    return chosen


def _polish(prob: Problem, chosen: Candidate) -> Candidate:
    """Re-converge the chosen model at a tight tolerance."""
    r: NlsResult = chosen.result
    bounds = tau_bounds(prob)
    try:
        r2 = refine(prob.s, prob.h, prob.sigma, r.zeros, r.poles, r.k, tau=r.tau,
                    tau_bounds=bounds, stable=prob.stable, robust=prob.robust, tol=POLISH_TOL,
                    max_nfev=POLISH_NFEV, q_max=prob.q_max)
    except (np.linalg.LinAlgError, ValueError):
        return chosen
    if not r2.chi2 <= chosen.chi2:
        return chosen
    return candidate(prob, r2, chosen.nz - r2.zeros.size, chosen.np_ - r2.poles.size)


def simplify(prob: Problem, chosen: Candidate, fz: NDArray, fp: NDArray,
             keep_degree: bool = False):
    """Replace roots far below the band by roots at s = 0 and fold roots far above it into the
    gain (not with ``keep_degree``: that would change the relative degree), then re-refine;
    kept only if chi-square does not grow by more than 0.1 %."""
    res: NlsResult = chosen.result
    x_lo, x_hi = np.abs(prob.s).min(), np.abs(prob.s).max()
    lz, lp = np.abs(res.zeros) < SNAP_RATIO * x_lo, np.abs(res.poles) < SNAP_RATIO * x_lo
    hz = (np.abs(res.zeros) > x_hi / SNAP_RATIO) & (not keep_degree)
    hp = (np.abs(res.poles) > x_hi / SNAP_RATIO) & (not keep_degree)
    if not (lz.any() or hz.any() or lp.any() or hp.any()):
        return prob, _polish(prob, chosen), fz, fp
    k = res.k * float(np.real(np.prod(-res.zeros[hz]) / np.prod(-res.poles[hp])))
    h = prob.h / prob.s ** (int(lz.sum()) - int(lp.sum()))
    prob2 = replace(prob, h=h)
    bounds = tau_bounds(prob)
    try:
        res2 = refine(prob2.s, prob2.h, prob2.sigma, res.zeros[~lz & ~hz], res.poles[~lp & ~hp], k,
                      tau=res.tau, tau_bounds=bounds, stable=prob.stable, robust=prob.robust,
                      tol=POLISH_TOL, max_nfev=POLISH_NFEV, q_max=prob.q_max)
    except (np.linalg.LinAlgError, ValueError):
        return prob, chosen, fz, fp
    if not res2.chi2 <= chosen.chi2 * 1.001 + 1e-9:
        return prob, _polish(prob, chosen), fz, fp
    fz2 = np.concatenate([fz, np.zeros(int(lz.sum()), complex)])
    fp2 = np.concatenate([fp, np.zeros(int(lp.sum()), complex)])
    return prob2, candidate(prob, res2, fz2.size, fp2.size), fz2, fp2
