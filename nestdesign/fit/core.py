"""``fit_plant``: rational + delay model of a measured frequency response, at the noise floor.

Pipeline (all numerics on frequency-normalised data, ``s = j w / w0`` with ``w0`` the geometric
centre of the band):

1. per-point sigma from the file's quality figures, or an estimated noise floor
   (:mod:`.weights`); data with no usable signal raise :class:`~nestdesign.errors.FitError`;
2. known roots (``fixed_poles`` / ``fixed_zeros``) divided out;
3. for each candidate order, in order of increasing number of parameters: relaxed vector
   fitting for the poles on de-delayed data over a delay grid (:mod:`.vectfit`, :mod:`.delay`),
   the numerator by linear LS, then weighted output-error NLS of roots, gain and delay jointly
   (:mod:`.nls`);
4. the smallest model that passes the chi-square and whiteness tests wins (:mod:`.order`);
   otherwise the lowest BIC, with a :class:`~nestdesign.errors.FitQualityWarning` naming chi2.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.errors import FitError, FitQualityWarning
from nestdesign.fit.delay import DelaySpec, delay_grid, parse_delay
from nestdesign.fit.nls import NlsResult, log_residual, refine
from nestdesign.fit.order import Candidate, choose, whiteness_z
from nestdesign.fit.vectfit import numerator_for_poles, split_real_complex, vectfit_poles
from nestdesign.fit.weights import Weights, data_weights
from nestdesign.lti.zpk import pair_conjugates
from nestdesign.plant import FitCovariance, FitStats, PlantModel
from nestdesign.provenance import provenance_record
from nestdesign.response import FrequencyResponse

__all__ = ["fit_plant", "MAX_POLES", "MAX_RELATIVE_DEGREE"]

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
#: Points used by the vector-fitting pole relocation (the numerator and NLS use all).
VF_MAX_POINTS = 300
#: Vector-fitting iterations (on half as many points) when scanning the delay grid.
COARSE_ITER = 5


@dataclass(frozen=True)
class _Problem:
    s: NDArray[np.complex128]
    h: NDArray[np.complex128]  # data with fixed roots divided out
    sigma: NDArray[np.float64]
    w0: float
    stable: bool
    delay: DelaySpec
    n_obs: int
    robust: bool = False
    q_max: float = np.inf


#: Quality-factor cap of free complex poles: at least Q_MAX_MIN, else 4 / (median log spacing)
#: -- a resonance much narrower than the sampling is unidentifiable and would only fit noise.
Q_MAX_MIN = 50.0


def _q_max(f_hz: NDArray) -> float:
    d = float(np.median(np.diff(np.log(f_hz)))) if f_hz.size > 1 else 1.0
    return max(Q_MAX_MIN, 4.0 / max(d, 1e-12))


def _complete_roots(roots: Sequence[complex], label: str) -> NDArray[np.complex128]:
    arr = np.atleast_1d(np.asarray(list(roots), dtype=complex))
    if arr.size == 0:
        return arr
    if not np.all(np.isfinite(arr)):
        raise FitError(f"{label}: non-finite root in {arr}")
    try:
        return pair_conjugates(arr)
    except ValueError as exc:
        raise FitError(f"{label} (rad/s): {exc}; give both members of a complex pair") from None


def _factor(s: NDArray, zeros: NDArray, poles: NDArray) -> NDArray[np.complex128]:
    out = np.ones(s.shape, dtype=complex)
    for z in zeros:
        out = out * (s - z)
    for p in poles:
        out = out / (s - p)
    return out


def _candidates(order, nfz: int, nfp: int, relative_degree: int | None) -> list[tuple[int, int]]:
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

    def __init__(self, prob: _Problem) -> None:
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


def _fit_order(prob: _Problem, start) -> NlsResult:
    _, zeros, poles, k, tau = start
    bounds = None if prob.delay.fixed else (prob.delay.lo * prob.w0, prob.delay.hi * prob.w0)
    return refine(prob.s, prob.h, prob.sigma, zeros, poles, k, tau=tau, tau_bounds=bounds,
                  stable=prob.stable, robust=prob.robust, tol=SEARCH_TOL, q_max=prob.q_max)


def _root_sigmas(res: NlsResult, cov: NDArray) -> tuple[NDArray, NDArray, float, float | None]:
    """1-sigma of roots (re + 1j*im), gain and delay in normalised units."""
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    st = res.structure
    i = 0
    zs: list[complex] = []
    for _ in range(st.n_real_zeros):
        zs.append(complex(sd[i], 0.0))
        i += 1
    pair_z = res.zeros[st.n_real_zeros :: 2]
    for z in pair_z:
        v = complex(sd[i], abs(z.imag) * sd[i + 1])
        zs += [v, v]
        i += 2
    ps: list[complex] = []
    for p in res.poles[: st.n_real_poles]:
        ps.append(complex((abs(p.real) if st.stable else 1.0) * sd[i], 0.0))
        i += 1
    c = 0.5 / st.q_max
    for p in res.poles[st.n_real_poles :: 2]:
        if st.stable:  # re = -(e^a + c im), im = e^b
            g = np.array([-(abs(p.real) - c * abs(p.imag)), -c * abs(p.imag)])
            s_re = float(np.sqrt(max(g @ cov[i : i + 2, i : i + 2] @ g, 0.0)))
        else:
            s_re = sd[i]
        v = complex(s_re, abs(p.imag) * sd[i + 1])
        ps += [v, v]
        i += 2
    k_sig = abs(res.k) * sd[i]
    tau_sig = sd[i + 1] if st.fit_delay else None
    return np.array(zs, complex), np.array(ps, complex), float(k_sig), tau_sig


def fit_plant(
    response: FrequencyResponse,
    *,
    band_hz: tuple[float, float] | None = None,
    order: str | tuple[int, int] = "auto",
    delay: str | float | tuple[float, float] | None = "auto",
    weights: str | ArrayLike = "auto",
    stable: bool = True,
    relative_degree: int | None = None,
    fixed_poles: Sequence[complex] = (),
    fixed_zeros: Sequence[complex] = (),
    seed: int = 0,
) -> PlantModel:
    """Fit ``k prod(s - z) / prod(s - p) exp(-s tau)`` to a measured response.

    Parameters
    ----------
    response : FrequencyResponse
        The measurement (quality figures, if any, set the weights).
    band_hz : (fmin, fmax), optional
        Fit only this band (Hz).
    order : "auto" or (nz, np)
        Total numbers of zeros and poles (fixed roots included); ``"auto"`` selects the smallest
        model that reaches the noise floor (at most 10 free poles).
    delay : "auto", None, float or (lo, hi)
        ``"auto"`` estimates the pure delay jointly within [0, data-derived ceiling]; ``None`` or
        ``0`` fits none; a number fixes it (s); a pair bounds it (s).
    weights : str or array_like
        See :func:`nestdesign.fit.weights.data_weights`.
    stable : bool
        Forbid right-half-plane poles (zeros may lie in either half-plane).
    relative_degree : int, optional
        Force (number of poles - number of zeros), fixed roots included.
    fixed_poles, fixed_zeros : sequence of complex
        Known roots in rad/s (complex pairs given in full), e.g. ``fixed_poles=(0,)`` for an
        integrator; they are kept exactly.
    seed : int
        Recorded in the provenance; the algorithm itself is deterministic.

    Returns
    -------
    PlantModel

    Raises
    ------
    FitError
        Contradictory settings, or data no model fits (pure noise, a wrong file).

    Warns
    -----
    FitQualityWarning
        The chosen model does not reach the noise floor (chi2 per dof named).
    """
    if not isinstance(response, FrequencyResponse):
        raise FitError(f"fit_plant: expected a FrequencyResponse, got {type(response).__name__}")
    resp = response if band_hz is None else response.band(*band_hz)
    if resp.n_points < 4:
        raise FitError(f"{resp._label()}: only {resp.n_points} points in band; need at least 4")
    if np.any(resp.h == 0):
        raise FitError(f"{resp._label()}: response is exactly zero at some point; mask it first")
    wts: Weights = data_weights(resp, weights)
    med = float(np.median(wts.sigma))
    if med > NOISE_SIGMA:
        raise FitError(
            f"{resp._label()}: data are indistinguishable from noise (median relative error "
            f"{med:.3g} per point from {wts.kind} weights); check the file and the band"
        )
    fz = _complete_roots(fixed_zeros, "fixed_zeros")
    fp = _complete_roots(fixed_poles, "fixed_poles")
    if stable and np.any(fp.real > 0):
        raise FitError(f"fixed_poles {fp[fp.real > 0]} lie in the right half-plane but stable=True")
    w = resp.w_rad_s
    w0 = float(np.sqrt(w[0] * w[-1]))
    s = 1j * w / w0
    h = resp.h / _factor(s, fz / w0, fp / w0)
    dspec = parse_delay(delay, resp.f_hz, resp.phase_rad[-1] - resp.phase_rad[0])
    prob = _Problem(s, h, wts.sigma, w0, stable, dspec, 2 * resp.n_points,
                    robust=False, q_max=_q_max(resp.f_hz))
    init = _Initialiser(prob)

    groups: dict[int, list[tuple[int, int]]] = {}
    for nz, np_ in _candidates(order, fz.size, fp.size, relative_degree):
        groups.setdefault(nz + np_, []).append((nz, np_))
    cands: list[Candidate] = []
    best_bic, stale = np.inf, 0
    for m in sorted(groups):
        if m + 2 >= prob.n_obs:
            break
        linear, warm = [], []
        prev = sorted(cands, key=lambda c: c.chi2)[:2]
        for nz, np_ in groups[m]:
            try:
                linear.append((init.initial(nz, np_), nz, np_))
            except (FitError, np.linalg.LinAlgError, ValueError):
                pass
            warm += [(w, nz, np_) for w in _warm_starts(init, prev, nz, np_)]
        # refine the most promising linear starts of this size and the best grown model
        linear.sort(key=lambda t: t[0][0])
        warm.sort(key=lambda t: t[0][0])
        for start, nz, np_ in linear[:N_REFINE] + warm[:1]:
            try:
                res = _fit_order(prob, start)
            except (np.linalg.LinAlgError, FloatingPointError, ValueError):
                continue
            cands.append(Candidate(nz + fz.size, np_ + fp.size, res.structure.n_params, res.chi2,
                                   prob.n_obs - res.structure.n_params,
                                   whiteness_z(res.residual), res))
        if not cands:
            continue
        top = min(cands, key=lambda c: c.chi2)
        init.hint = top.result.tau
        if any(c.passes for c in cands):
            break
        b = min(c.bic() for c in cands)
        stale = 0 if b < best_bic else stale + 1
        best_bic = min(best_bic, b)
        if stale >= PATIENCE:
            break
    if not cands:
        raise FitError(f"{resp._label()}: no candidate order could be fitted")
    chosen, reached = choose(cands)
    if reached and order == "auto":
        chosen = _prune(prob, chosen, cands, relative_degree, fz.size, fp.size)
    prob, chosen, fz, fp = _simplify(prob, chosen, fz, fp)
    reached = reached and chosen.passes
    if not wts.absolute and wts.kind != "estimated":
        reached = False
    return _build_model(resp, chosen, reached, cands, prob, wts, fz, fp, {
        "band_hz": None if band_hz is None else list(band_hz),
        "order": order if isinstance(order, str) else list(order),
        "delay": delay if delay is None or isinstance(delay, (str, float, int)) else list(delay),
        "weights": weights if isinstance(weights, str) else "user array",
        "stable": stable,
        "relative_degree": relative_degree,
        "fixed_poles_rad_s": [[float(p.real), float(p.imag)] for p in fp],
        "fixed_zeros_rad_s": [[float(z.real), float(z.imag)] for z in fz],
    }, seed)


#: Roots this far below the band (x |s| min) act as s = 0 in band; this far above, as constants.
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


def _prune(prob: _Problem, chosen: Candidate, cands: list[Candidate], relative_degree,
           nfz: int, nfp: int) -> Candidate:
    """Backward elimination: while removing one root (or pair) of the chosen model and
    re-refining still passes the noise-floor tests, keep the smaller model.  Catches a forward
    search that reached the floor one or two roots late because a smaller start was trapped."""
    bounds = None if prob.delay.fixed else (prob.delay.lo * prob.w0, prob.delay.hi * prob.w0)
    log_h = np.log(prob.h)
    improved = True
    while improved:
        improved = False
        r: NlsResult = chosen.result
        trials = [(z, r.poles) for z in _drop_one(r.zeros)]
        trials += [(r.zeros, p) for p in _drop_one(r.poles)]
        best = None
        for zeros, poles in trials:
            rd = poles.size + nfp - zeros.size - nfz
            if relative_degree is not None and rd != relative_degree:
                continue
            if rd < 0:
                continue
            rr = log_residual(prob.s, log_h, zeros, poles, r.k, r.tau)
            off = rr.real.mean()
            pre = np.sum(((rr.real - off) / prob.sigma) ** 2 + (rr.imag / prob.sigma) ** 2)
            if pre > PRUNE_SCREEN * prob.n_obs:  # an essential root: no refinement recovers it
                continue
            try:
                res = refine(prob.s, prob.h, prob.sigma, zeros, poles, r.k * np.exp(-off),
                             tau=r.tau, tau_bounds=bounds, stable=prob.stable, robust=prob.robust,
                             tol=SEARCH_TOL, q_max=prob.q_max)
            except (np.linalg.LinAlgError, ValueError):
                continue
            n_par = res.structure.n_params
            c = Candidate(res.zeros.size + nfz, res.poles.size + nfp, n_par, res.chi2,
                          prob.n_obs - n_par, whiteness_z(res.residual), res)
            if c.passes and (best is None or c.chi2 < best.chi2):
                best = c
        if best is not None:
            cands.append(best)
            chosen, improved = best, True
    return chosen


def _polish(prob: _Problem, chosen: Candidate) -> Candidate:
    """Re-converge the chosen model at a tight tolerance."""
    r: NlsResult = chosen.result
    bounds = None if prob.delay.fixed else (prob.delay.lo * prob.w0, prob.delay.hi * prob.w0)
    try:
        r2 = refine(prob.s, prob.h, prob.sigma, r.zeros, r.poles, r.k, tau=r.tau,
                    tau_bounds=bounds, stable=prob.stable, robust=prob.robust, tol=1e-10,
                    max_nfev=400, q_max=prob.q_max)
    except (np.linalg.LinAlgError, ValueError):
        return chosen
    if not r2.chi2 <= chosen.chi2:
        return chosen
    n_par = r2.structure.n_params
    return Candidate(chosen.nz, chosen.np_, n_par, r2.chi2, prob.n_obs - n_par,
                     whiteness_z(r2.residual), r2)


def _simplify(prob: _Problem, chosen: Candidate, fz: NDArray, fp: NDArray):
    """Replace roots far below the band by roots at s = 0 and fold roots far above it into the
    gain, then re-refine; kept only if chi-square does not grow by more than 0.1 %."""
    res: NlsResult = chosen.result
    x_lo, x_hi = np.abs(prob.s).min(), np.abs(prob.s).max()
    lz, hz = np.abs(res.zeros) < SNAP_RATIO * x_lo, np.abs(res.zeros) > x_hi / SNAP_RATIO
    lp, hp = np.abs(res.poles) < SNAP_RATIO * x_lo, np.abs(res.poles) > x_hi / SNAP_RATIO
    if not (lz.any() or hz.any() or lp.any() or hp.any()):
        return prob, _polish(prob, chosen), fz, fp
    k = res.k * float(np.real(np.prod(-res.zeros[hz]) / np.prod(-res.poles[hp])))
    h = prob.h / prob.s ** (int(lz.sum()) - int(lp.sum()))
    prob2 = _Problem(prob.s, h, prob.sigma, prob.w0, prob.stable, prob.delay, prob.n_obs,
                     prob.robust, prob.q_max)
    bounds = None if prob.delay.fixed else (prob.delay.lo * prob.w0, prob.delay.hi * prob.w0)
    try:
        res2 = refine(prob2.s, prob2.h, prob2.sigma, res.zeros[~lz & ~hz], res.poles[~lp & ~hp], k,
                      tau=res.tau, tau_bounds=bounds, stable=prob.stable, robust=prob.robust,
                      tol=1e-10, max_nfev=400, q_max=prob.q_max)
    except (np.linalg.LinAlgError, ValueError):
        return prob, chosen, fz, fp
    if not res2.chi2 <= chosen.chi2 * 1.001 + 1e-9:
        return prob, _polish(prob, chosen), fz, fp
    fz2 = np.concatenate([fz, np.zeros(int(lz.sum()), complex)])
    fp2 = np.concatenate([fp, np.zeros(int(lp.sum()), complex)])
    n_par = res2.structure.n_params
    cand = Candidate(res2.zeros.size + fz2.size, res2.poles.size + fp2.size, n_par, res2.chi2,
                     prob.n_obs - n_par, whiteness_z(res2.residual), res2)
    return prob2, cand, fz2, fp2


def _best_per_order(cands: list[Candidate]) -> list[Candidate]:
    """One candidate per (nz, np): the lowest chi2, in the order first tried."""
    best: dict[tuple[int, int], Candidate] = {}
    for c in cands:
        key = (c.nz, c.np_)
        if key not in best or c.chi2 < best[key].chi2:
            best[key] = c
    return list(best.values())


def _build_model(resp, chosen: Candidate, reached: bool, cands, prob: _Problem, wts: Weights,
                 fz, fp, settings: dict[str, Any], seed: int) -> PlantModel:
    res: NlsResult = chosen.result
    w0 = prob.w0
    J = res.jac
    scale = max(1.0, chosen.chi2_dof) if wts.absolute else chosen.chi2_dof
    try:
        cov = np.linalg.pinv(J.T @ J) * scale
    except np.linalg.LinAlgError:
        cov = np.full((J.shape[1], J.shape[1]), np.nan)
    zsig, psig, ksig, tsig = _root_sigmas(res, cov)
    nz_tot, np_tot = res.zeros.size + fz.size, res.poles.size + fp.size
    gain_scale = w0 ** (np_tot - nz_tot)
    zeros = np.concatenate([res.zeros * w0, fz])
    poles = np.concatenate([res.poles * w0, fp])
    zs = np.concatenate([zsig * w0, np.zeros(fz.size, complex)])
    ps = np.concatenate([psig * w0, np.zeros(fp.size, complex)])
    r = log_residual(prob.s, np.log(prob.h), res.zeros, res.poles, res.k, res.tau)
    rel = np.abs(np.exp(r) - 1.0)
    rms, mx = float(np.sqrt(np.mean(rel**2))), float(np.max(rel))
    label = resp._label()
    med_log = float(np.median(np.abs(r)))
    if settings["order"] == "auto" and med_log > 1.0:
        raise FitError(
            f"{label}: no model in the allowed class fits (best: {chosen.nz} zeros / {chosen.np_} "
            f"poles, median |log(H_model/H_data)| {med_log:.3g}, chi2/dof {chosen.chi2_dof:.3g})"
        )
    if not reached:
        warnings.warn(
            f"{label}: fit did not reach the noise floor: chi2/dof = {chosen.chi2_dof:.3g} "
            f"({wts.kind} weights, {chosen.nz} zeros / {chosen.np_} poles, residual whiteness "
            f"z = {chosen.white_z:.2f}, rms |dH/H| = {rms:.3g})",
            FitQualityWarning,
            stacklevel=3,
        )
    stats = FitStats(
        n_points=resp.n_points,
        n_params=chosen.n_params,
        chi2=chosen.chi2,
        dof=chosen.dof,
        chi2_dof=chosen.chi2_dof,
        weights=wts.kind,
        absolute=wts.absolute,
        reached_noise_floor=reached,
        whiteness_z=chosen.white_z,
        rms_rel_error=rms,
        max_rel_error=mx,
        orders_tried=tuple(
            {"nz": c.nz, "np": c.np_, "chi2_dof": round(float(c.chi2_dof), 6),
             "whiteness_z": round(float(c.white_z), 3), "bic": round(float(c.bic()), 3),
             "passes": bool(c.passes)}
            for c in _best_per_order(cands)
        ),
        f_hz=resp.f_hz.copy(),
        residual=r,
        sigma=res.sigma.copy(),
    )
    return PlantModel(
        zeros=zeros,
        poles=poles,
        k=res.k * gain_scale,
        delay_s=res.tau / w0,
        band_hz=resp.band_hz,
        stats=stats,
        zeros_sigma=zs,
        poles_sigma=ps,
        k_sigma=ksig * gain_scale,
        delay_sigma_s=None if tsig is None else tsig / w0,
        fit_covariance=FitCovariance(
            names=tuple(res.structure.names()), x=res.x, matrix=cov, w0_rad_s=w0,
            structure={k: getattr(res.structure, k) for k in (
                "n_real_zeros", "n_pair_zeros", "n_real_poles", "n_pair_poles", "fit_delay", "stable", "q_max")},
            fixed_zeros_rad_s=fz, fixed_poles_rad_s=fp),
        provenance=provenance_record(resp.source, settings, seed),
        name=resp.name,
    )
