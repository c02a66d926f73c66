"""Frequency grids for loop analysis, and root / extremum refinement on them.

A loop is analysed on a logarithmic grid that is made dense around the frequencies where
something happens (lightly damped poles and zeros, crossovers) and that, for a sampled-data loop,
ends exactly at the Nyquist frequency (the lesson of the tuning anchors: a grid that stops at
0.45 fs can certify an unstable loop).  When a model ``L_func(f_hz)`` is available, crossings are
located by bracketing on the grid and Brent's method on ``log f``, extrema by bounded scalar
minimisation around the grid extrema, and the grid itself can be densified where the Nyquist curve
moves fast as seen from the critical point -1.

All frequencies are in Hz; the refinement variable is ``u = ln f``.
"""

from __future__ import annotations

import math
from types import ModuleType
from typing import Callable, Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.errors import AnalysisError
from nestdesign.lti.zpk import Zpk

__all__ = [
    "loop_grid",
    "feature_frequencies",
    "refine_crossings",
    "refine_extrema",
    "refine_extrema_shared",
    "densify",
    "check_grid",
]

ResponseFunc = Callable[[NDArray[np.float64]], NDArray[np.complex128]]


def _scipy_optimize() -> ModuleType:
    """``scipy.optimize``, imported on first use: only the scalar refinement paths need it, and it
    costs ~0.2 s to import (the analysis uses the vectorized paths)."""
    import scipy.optimize  # deferred: import cost

    return scipy.optimize

#: half-width of a feature cluster, in half-power bandwidths f0 / (2 Q)
CLUSTER_HALF_WIDTHS = 10.0
#: Q assumed for a feature given as a bare frequency (a crossover, a broad resonance)
DEFAULT_FEATURE_Q = 20.0
#: points per cluster when ``refine`` is not given
DEFAULT_CLUSTER_POINTS = 81


def check_grid(f_hz: ArrayLike, name: str = "f_hz") -> NDArray[np.float64]:
    """Validate a frequency grid: 1-D, finite, > 0, strictly increasing; return it as floats.

    Raises
    ------
    AnalysisError
        Naming the first offending index and value.
    """
    f = np.asarray(f_hz, dtype=float)
    if f.ndim != 1 or f.size < 2:
        raise AnalysisError(
            f"{name}: expected a 1-D grid of at least 2 frequencies, got shape {f.shape}"
        )
    bad = np.flatnonzero(~np.isfinite(f) | (f <= 0))
    if bad.size:
        i = int(bad[0])
        raise AnalysisError(f"{name}[{i}] = {float(f[i])!r}: frequencies must be finite and > 0 Hz")
    step = np.flatnonzero(np.diff(f) <= 0)
    if step.size:
        i = int(step[0])
        raise AnalysisError(
            f"{name}[{i + 1}] = {float(f[i + 1])!r} <= {name}[{i}] = {float(f[i])!r}: "
            "frequencies must be strictly increasing"
        )
    return f


def _parse_features(features_hz: Iterable) -> list[tuple[float, float]]:
    out = []
    for i, item in enumerate(features_hz):
        if np.ndim(item) == 0:
            f0, q = float(item), DEFAULT_FEATURE_Q
        else:
            vals = list(item)
            if len(vals) != 2:
                raise AnalysisError(
                    f"features_hz[{i}] = {item!r}: expected a frequency or (f_hz, q)"
                )
            f0, q = float(vals[0]), float(vals[1])
        if not (np.isfinite(f0) and f0 > 0):
            raise AnalysisError(f"features_hz[{i}] = {f0!r}: expected a finite frequency > 0 Hz")
        if not (np.isfinite(q) and q > 0):
            raise AnalysisError(f"features_hz[{i}]: q = {q!r}: expected a finite Q > 0")
        out.append((f0, max(q, 0.5)))
    return out


def _cluster(f0: float, q: float, n: int) -> NDArray[np.float64]:
    """``n`` points around ``f0``, densest at the centre (sinh spacing), +-10 half-bandwidths wide.

    For Q <= 5 the cluster is geometric (a half-width of 10 f0/(2Q) would reach f = 0).
    """
    a = np.arcsinh(CLUSTER_HALF_WIDTHS)
    u = np.sinh(np.linspace(-a, a, n)) / CLUSTER_HALF_WIDTHS  # in [-1, 1], dense at 0
    half = CLUSTER_HALF_WIDTHS * f0 / (2.0 * q)
    if half < 0.5 * f0:
        return f0 + half * u
    return f0 * np.exp(u * np.log1p(half / f0))


def loop_grid(
    f_min_hz: float,
    f_max_hz: float | None,
    *,
    points_per_decade: int = 200,
    refine: int | None = None,
    nyquist_hz: float | None = None,
    features_hz: Sequence = (),
) -> NDArray[np.float64]:
    """Logarithmic analysis grid with dense clusters around feature frequencies.

    Parameters
    ----------
    f_min_hz : float
        First grid point (Hz, > 0); always included exactly.
    f_max_hz : float or None
        Last grid point (Hz); always included exactly.  May be None when ``nyquist_hz`` is given.
    points_per_decade : int
        Density of the base logarithmic grid.
    refine : int, optional
        Points per feature cluster (default 81 when features are given).
    nyquist_hz : float, optional
        For a sampled-data loop: the grid then ends **exactly** at ``nyquist_hz`` (the discrete
        Nyquist contour is closed there; a loop whose response is singular at Nyquist must be
        evaluated by the caller on ``grid[:-1]``).  ``f_max_hz`` must not exceed it; a smaller
        ``f_max_hz`` is ignored because a discrete loop must be analysed up to Nyquist.
    features_hz : sequence of float or (f_hz, q)
        Resonances, notches, crossovers.  Around each, ``refine`` points span +-10 half-power
        bandwidths ``f0/(2Q)``, densest at the centre (bare frequencies assume Q = 20).  See
        :func:`feature_frequencies` to take them from a zpk model.

    Returns
    -------
    ndarray
        Strictly increasing frequencies in Hz within ``[f_min_hz, top]``.

    Raises
    ------
    AnalysisError
        On non-positive or inverted bounds, ``f_max_hz > nyquist_hz`` or a bad feature.
    """
    if nyquist_hz is not None:
        nyq = float(nyquist_hz)
        if not (np.isfinite(nyq) and nyq > 0):
            raise AnalysisError(f"nyquist_hz = {nyquist_hz!r}: expected a finite frequency > 0 Hz")
        if f_max_hz is not None and float(f_max_hz) > nyq * (1 + 1e-12):
            raise AnalysisError(
                f"f_max_hz = {f_max_hz!r} exceeds nyquist_hz = {nyq!r}: a discrete loop's response "
                "repeats beyond Nyquist"
            )
        top = nyq
    elif f_max_hz is None:
        raise AnalysisError("f_max_hz = None: give f_max_hz or nyquist_hz")
    else:
        top = float(f_max_hz)
    lo = float(f_min_hz)
    if not (np.isfinite(lo) and lo > 0 and np.isfinite(top) and top > lo):
        raise AnalysisError(
            f"grid bounds f_min_hz = {f_min_hz!r}, top = {top!r}: expected 0 < f_min < top"
        )
    if int(points_per_decade) < 2:
        raise AnalysisError(f"points_per_decade = {points_per_decade!r}: expected an integer >= 2")
    n_clu = DEFAULT_CLUSTER_POINTS if refine is None else int(refine)
    if n_clu < 3:
        raise AnalysisError(f"refine = {refine!r}: expected at least 3 points per cluster")
    n = max(2, int(np.ceil(np.log10(top / lo) * int(points_per_decade))) + 1)
    parts = [np.geomspace(lo, top, n)]
    for f0, q in _parse_features(features_hz):
        parts.append(_cluster(f0, q, n_clu))
    f = np.concatenate(parts)
    f = np.sort(f[(f >= lo) & (f <= top)])
    keep = np.concatenate([[True], np.diff(f) > 1e-12 * f[1:]])
    f = f[keep]
    f[0], f[-1] = lo, top
    return f


def feature_frequencies(model: Zpk, *, q_min: float = 1.0) -> list[tuple[float, float]]:
    """Natural frequencies and Q of a zpk model's lightly damped roots, for ``loop_grid``.

    Returns ``(f_hz, q)`` for every pole and zero (upper half-plane member of a pair) whose
    ``Q >= q_min``; unstable or undamped roots get Q = 1e6.

    Parameters
    ----------
    model : Zpk
        The model (rad/s roots).
    q_min : float
        Smallest Q reported.

    Returns
    -------
    list of (float, float)
    """
    out = []
    for r in np.concatenate([model.poles, model.zeros]):
        if r.imag <= 0:
            continue
        w = abs(r)
        q = w / (-2.0 * r.real) if r.real < 0 else 1e6
        if q >= q_min:
            out.append((w / (2 * np.pi), min(q, 1e6)))
    return out


def _bracket_roots(f: NDArray[np.float64], v: NDArray[np.float64]) -> tuple[list[int], list[int]]:
    """Indices i with a sign change in (v[i], v[i+1]) and indices with v exactly 0."""
    s = np.sign(v)
    exact = list(np.flatnonzero(s == 0))
    change = list(np.flatnonzero(s[:-1] * s[1:] < 0))
    return change, exact


def refine_crossings(
    func: Callable[[float], float] | None,
    f_hz: ArrayLike,
    values: ArrayLike,
    *,
    accept: Callable[[float], bool] | None = None,
    xtol: float = 1e-13,
    vectorized: bool = False,
) -> NDArray[np.float64]:
    """Zero crossings of a real function of frequency, bracketed on a grid.

    Parameters
    ----------
    func : callable or None
        ``func(f_hz: float) -> float`` continuous between grid points (e.g. ``ln|L|`` for gain
        crossovers, ``Im L/|L|`` for phase crossovers).  When given, each bracketed crossing is
        located by Brent's method on ``ln f``; when None, by linear interpolation of ``values``
        in ``ln f``.
    f_hz : array_like
        Strictly increasing grid (Hz).
    values : array_like
        ``func`` sampled on ``f_hz`` (any real sampled data when ``func`` is None).
    accept : callable, optional
        ``accept(f_c) -> bool`` filter applied to each located crossing (e.g. "the real part is
        negative" for phase crossovers).
    xtol : float
        Absolute tolerance on ``ln f`` for Brent's method.
    vectorized : bool
        ``func`` takes an array of frequencies and returns an array: every bracket is then
        refined at once by the same Brent iteration, element-wise (the roots are the scalar
        path's), with one call of ``func`` per iteration for all brackets instead of ~6-8 scalar
        calls per bracket.

    Returns
    -------
    ndarray
        Crossing frequencies (Hz), increasing.
    """
    f = np.asarray(f_hz, dtype=float)
    v = np.asarray(values, dtype=float)
    u = np.log(f)
    change, exact = _bracket_roots(f, v)
    out = [float(f[i]) for i in exact]
    if vectorized and func is not None:
        out.extend(_roots_vectorized(func, u, v, np.asarray(change, dtype=int), xtol))
        out = sorted(out)
        return np.asarray([fc for fc in out if accept is None or accept(fc)], dtype=float)

    def g(x: float) -> float:
        return func(float(np.exp(x)))

    for i in change:
        uc = u[i] + (u[i + 1] - u[i]) * v[i] / (v[i] - v[i + 1])
        if func is not None:
            ga, gb = g(u[i]), g(u[i + 1])
            if ga * gb < 0:  # else a value ~0 at a bracket end: keep the interpolated root
                uc = _scipy_optimize().brentq(g, u[i], u[i + 1], xtol=xtol, rtol=4 * np.finfo(float).eps)
        out.append(float(np.exp(uc)))
    out = sorted(out)
    if accept is not None:
        out = [fc for fc in out if accept(fc)]
    return np.asarray(out, dtype=float)


#: iterations per bracket of the vectorized root search at most (as :func:`scipy.optimize.brentq`)
ROOT_ITERATIONS = 100


def _on_sorted(func: Callable[[NDArray], NDArray], x: NDArray) -> NDArray:
    """``func(exp(x))`` evaluated on increasing frequencies (callers' models may expect them)."""
    order = np.argsort(x, kind="stable")
    out = np.empty(x.size)
    out[order] = np.asarray(func(np.exp(x[order])), dtype=float)
    nan = np.flatnonzero(np.isnan(out))
    if nan.size:
        raise ValueError(f"The function value at x={x[nan[0]]:f} is NaN; solver cannot continue.")
    return out


def _pick(c: NDArray, a: NDArray, b: NDArray) -> NDArray:
    return np.where(c, a, b)


def _brentq_vectorized(func: Callable[[NDArray], NDArray], xa: NDArray, xb: NDArray, fa: NDArray, fb: NDArray,
                       xtol: float, rtol: float) -> NDArray:
    """Brent's method on every bracket ``[xa_i, xb_i]`` at once: the arithmetic of SciPy's
    ``brentq`` (``scipy/optimize/Zeros/brentq.c``) per bracket, element-wise, so every root is
    the one :func:`scipy.optimize.brentq` returns, with one call of ``func`` per iteration for
    all brackets still running.  ``fa``, ``fb``: ``func`` at the ends (signs differ)."""
    n = xa.size
    root = np.empty(n)
    xpre, xcur, fpre, fcur = xa.astype(float), xb.astype(float), fa.astype(float), fb.astype(float)
    xblk, fblk, spre, scur = (np.zeros(n) for _ in range(4))
    live = np.arange(n)
    z0, z1 = fpre == 0, (fpre != 0) & (fcur == 0)
    root[z0], root[z1] = xpre[z0], xcur[z1]
    keep = ~(z0 | z1)
    live, xpre, xcur, fpre, fcur, xblk, fblk, spre, scur = (
        a[keep] for a in (live, xpre, xcur, fpre, fcur, xblk, fblk, spre, scur))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for _ in range(ROOT_ITERATIONS):
            if live.size == 0:
                return root
            c = (fpre != 0) & (fcur != 0) & (np.signbit(fpre) != np.signbit(fcur))
            xblk, fblk = _pick(c, xpre, xblk), _pick(c, fpre, fblk)
            spre = scur = _pick(c, xcur - xpre, spre)
            sw = np.abs(fblk) < np.abs(fcur)
            xpre, xcur, xblk = _pick(sw, xcur, xpre), _pick(sw, xblk, xcur), _pick(sw, xcur, xblk)
            fpre, fcur, fblk = _pick(sw, fcur, fpre), _pick(sw, fblk, fcur), _pick(sw, fcur, fblk)
            delta = (xtol + rtol * np.abs(xcur)) / 2
            sbis = (xblk - xcur) / 2
            done = (fcur == 0) | (np.abs(sbis) < delta)
            root[live[done]] = xcur[done]
            k = ~done
            live, xpre, xcur, fpre, fcur, xblk, fblk, spre, scur, delta, sbis = (
                a[k] for a in (live, xpre, xcur, fpre, fcur, xblk, fblk, spre, scur, delta, sbis))
            if live.size == 0:
                return root
            try_step = (np.abs(spre) > delta) & (np.abs(fcur) < np.abs(fpre))
            interp = -fcur * (xcur - xpre) / (fcur - fpre)
            dpre = (fpre - fcur) / (xpre - xcur)
            dblk = (fblk - fcur) / (xblk - xcur)
            extrap = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            stry = _pick(xpre == xblk, interp, extrap)
            a_, b_ = np.abs(spre), 3 * np.abs(sbis) - delta
            good = try_step & (2 * np.abs(stry) < _pick(a_ < b_, a_, b_))
            spre, scur = _pick(good, scur, sbis), _pick(good, stry, sbis)
            xpre, fpre = xcur, fcur
            xcur = _pick(np.abs(scur) > delta, xcur + scur, xcur + _pick(sbis > 0, delta, -delta))
            fcur = _on_sorted(func, xcur)
    raise RuntimeError(f"Failed to converge after {ROOT_ITERATIONS} iterations, value is {xcur[0]}.")


def _roots_vectorized(func: Callable[[NDArray], NDArray], u: NDArray, v: NDArray, change: NDArray,
                      xtol: float) -> list[float]:
    """Roots in ``(u[i], u[i+1])`` for every ``i`` in ``change`` (``v`` changes sign there): as the
    scalar path of :func:`refine_crossings` (Brent where ``func`` changes sign over the bracket,
    else the root interpolated from ``v``), all brackets together."""
    if change.size == 0:
        return []
    a, b = u[change], u[change + 1]
    root = a + (b - a) * v[change] / (v[change] - v[change + 1])
    ends = _on_sorted(func, np.concatenate([a, b]))
    fa, fb = ends[: a.size], ends[a.size:]
    live = np.flatnonzero(fa * fb < 0)
    if live.size:
        root[live] = _brentq_vectorized(func, a[live], b[live], fa[live], fb[live], xtol, 4 * np.finfo(float).eps)
    return [float(np.exp(r)) for r in root]


def refine_extrema(
    func: Callable[[float], float] | None,
    f_hz: ArrayLike,
    values: ArrayLike,
    *,
    kind: str = "min",
    xatol: float = 1e-12,
    max_candidates: int = 24,
    vectorized: bool = False,
) -> tuple[float, float]:
    """Global minimum (or maximum) of a real function of frequency, refined around grid extrema.

    The ``max_candidates`` best strict interior local extrema of ``values`` on the grid and the
    global grid extremum (possibly at an end) are candidates; with ``func`` each candidate is
    polished on ``ln f`` between its grid neighbours; the best one is returned.  Densify the grid
    first (:func:`densify`) so that a sharp extremum between grid points shows as a grid extremum.

    ``vectorized=True`` declares that ``func`` takes an array of frequencies and returns an array:
    all candidates are then polished together by bracket shrinking (each round evaluates
    ``REFINE_POINTS`` points per bracket in one call and keeps the two intervals around the best
    one, a factor ``(REFINE_POINTS - 1) / 2`` per round), until every bracket is narrower than
    ``xatol`` -- about a dozen calls of ``func`` instead of ~30 scalar calls per candidate.
    Otherwise each candidate is polished by bounded scalar minimisation (``minimize_scalar``).
    :func:`refine_extrema_shared` runs several vectorized searches on one response at once.

    Returns
    -------
    (f_hz, value) : tuple of float
    """
    if vectorized and func is not None:
        return refine_extrema_shared(func, f_hz, [(np.real, values, kind)], xatol=xatol,
                                     max_candidates=max_candidates)[0]
    sgn = _extremum_sign(kind)
    f = np.asarray(f_hz, dtype=float)
    v = sgn * np.asarray(values, dtype=float)
    lo, hi, best_f, best_v = _extremum_brackets(f, v, max_candidates)
    if func is None:
        return best_f, sgn * best_v
    for a, b in zip(lo, hi, strict=True):
        res = _scipy_optimize().minimize_scalar(
            lambda x: sgn * func(float(np.exp(x))), bounds=(a, b), method="bounded",
            options={"xatol": xatol, "maxiter": 200},
        )
        if res.fun < best_v:
            best_f, best_v = float(np.exp(res.x)), float(res.fun)
    return best_f, sgn * best_v


def refine_extrema_shared(
    response: Callable[[NDArray], NDArray],
    f_hz: ArrayLike,
    targets: Sequence[tuple[Callable[[NDArray], NDArray], ArrayLike, str]],
    *,
    xatol: float = 1e-12,
    max_candidates: int = 24,
) -> list[tuple[float, float]]:
    """Several vectorized :func:`refine_extrema` searches over functions of one response.

    Each target ``(g, values, kind)`` seeks the global ``kind`` (``"min"``/``"max"``) of
    ``g(response(f))``, with ``values`` its samples on ``f_hz``.  The brackets of every target
    shrink together, so each round calls ``response`` once on all of their points (e.g. one
    model evaluation for ``|1 + L|``, ``|T|`` and ``|S - 1/2|`` instead of three).  The result of
    each target is the one :func:`refine_extrema` gives alone.

    Parameters
    ----------
    response : callable
        ``response(f_hz_array) -> array`` (e.g. a loop's complex open loop), called with
        increasing frequencies.
    f_hz : array_like
        The grid (Hz, increasing) the ``values`` of every target are sampled on.
    targets : sequence of (callable, array_like, str)
        ``(g, values, kind)``: ``g(response) -> real array``, its samples on ``f_hz`` and
        ``"min"`` or ``"max"``.
    xatol : float
        Bracket width (in ``ln f``) at which the search stops.
    max_candidates : int
        Interior grid extrema polished per target (besides the global grid extremum).

    Returns
    -------
    list of (f_hz, value)
        One per target, in order.
    """
    f = np.asarray(f_hz, dtype=float)
    signs, los, his, best = [], [], [], []
    for _, values, kind in targets:
        sgn = _extremum_sign(kind)
        lo, hi, bf, bv = _extremum_brackets(f, sgn * np.asarray(values, dtype=float), max_candidates)
        signs.append(sgn)
        los.append(lo)
        his.append(hi)
        best.append((bf, bv))
    ends = np.cumsum([0] + [lo.size for lo in los])
    rows_of = [np.arange(a, b) for a, b in zip(ends[:-1], ends[1:], strict=True)]  # each target's brackets

    def g2d(x: NDArray) -> NDArray:
        xr = x.ravel()
        order = np.argsort(xr, kind="stable")  # callers' models may expect increasing frequencies
        r = np.asarray(response(np.exp(xr[order])))
        resp = np.empty_like(r)
        resp[order] = r
        resp = resp.reshape(x.shape)
        val = np.empty(x.shape)
        for k, (g, _, _) in enumerate(targets):
            val[rows_of[k]] = signs[k] * np.asarray(g(resp[rows_of[k]]), dtype=float)
        return val

    found = _shrink_brackets(g2d, np.concatenate(los), np.concatenate(his), rows_of, xatol)
    out = []
    for k, (fx, vx) in enumerate(found):
        bf, bv = best[k]
        if vx < bv:
            bf, bv = float(np.exp(fx)), vx
        out.append((bf, signs[k] * bv))
    return out


def _extremum_sign(kind: str) -> float:
    if kind not in ("min", "max"):
        raise AnalysisError(f"kind = {kind!r}: expected 'min' or 'max'")
    return 1.0 if kind == "min" else -1.0


def _extremum_brackets(f: NDArray, v: NDArray, max_candidates: int) -> tuple[NDArray, NDArray, float, float]:
    """Brackets ``(lo, hi)`` in ``ln f`` around the candidate minima of ``v`` on the grid, and the
    grid minimum ``(f, v)``."""
    i_best = int(np.argmin(v))
    u = np.log(f)
    n = f.size
    interior = np.flatnonzero((v[1:-1] < v[:-2]) & (v[1:-1] <= v[2:])) + 1
    interior = interior[np.argsort(v[interior])][:max_candidates]
    cand = sorted(set(int(i) for i in interior) | {i_best})
    lo = np.array([u[max(i - 1, 0)] for i in cand])
    hi = np.array([u[min(i + 1, n - 1)] for i in cand])
    return lo, hi, float(f[i_best]), float(v[i_best])


#: points per bracket and round of the vectorized extremum search (:func:`refine_extrema`)
REFINE_POINTS = 17
#: rounds of the vectorized search at most (a factor 8 each: 8^-16 of the bracket)
REFINE_ROUNDS = 16


def _shrink_brackets(g2d: Callable[[NDArray], NDArray], lo: NDArray, hi: NDArray, groups: Sequence[NDArray],
                     xatol: float) -> list[tuple[float, float]]:
    """Minimum of ``g2d`` (values of a 2-D array of points, one row per bracket) over the brackets
    ``[lo_i, hi_i]`` of each group (row indices ``groups[k]``, all searched together):
    ``(x, value)`` per group."""
    t = np.linspace(0.0, 1.0, REFINE_POINTS)
    best = [(float(lo[sel[0]]), math.inf) for sel in groups]
    rows = np.arange(lo.size)
    for _ in range(REFINE_ROUNDS):
        x = lo[:, None] + (hi - lo)[:, None] * t[None, :]
        val = g2d(x)
        val = np.where(np.isfinite(val), val, np.inf)
        m = np.argmin(val, axis=1)
        row_best = val[rows, m]
        for k, sel in enumerate(groups):
            j = int(sel[np.argmin(row_best[sel])])
            if row_best[j] < best[k][1]:
                best[k] = (float(x[j, m[j]]), float(row_best[j]))
        lo, hi = x[rows, np.maximum(m - 1, 0)], x[rows, np.minimum(m + 1, REFINE_POINTS - 1)]
        if np.all(hi - lo <= xatol):
            break
    return best


def densify(
    L_func: ResponseFunc,
    f_hz: ArrayLike,
    L: ArrayLike,
    *,
    max_angle_rad: float = 0.2,
    max_log_ratio: float = 0.2,
    max_iter: int = 14,
    max_points: int = 200_000,
) -> tuple[NDArray[np.float64], NDArray[np.complex128]]:
    """Insert grid points where the Nyquist curve moves fast as seen from -1.

    An interval is bisected (geometric midpoint) while ``1 + L`` turns by more than
    ``max_angle_rad`` or changes magnitude by more than a factor ``exp(max_log_ratio)`` across it.
    This makes the encirclement count and the minimum of ``|1 + L|`` reliable near sharp
    resonances between grid points, as far as the initial grid sees some change there.

    Returns
    -------
    (f_hz, L) : refined grid and the response on it
    """
    f = np.asarray(f_hz, dtype=float)
    h = np.asarray(L, dtype=complex)
    for _ in range(max_iter):
        g = 1.0 + h
        with np.errstate(divide="ignore", invalid="ignore"):
            dang = np.abs(np.angle(g[1:] / g[:-1]))
            dmag = np.abs(np.log(np.abs(g[1:]) / np.abs(g[:-1])))
        bad = np.flatnonzero((dang > max_angle_rad) | (dmag > max_log_ratio))
        if bad.size == 0 or f.size + bad.size > max_points:
            break
        fm = np.sqrt(f[bad] * f[bad + 1])
        hm = np.asarray(L_func(fm), dtype=complex)
        f = np.insert(f, bad + 1, fm)
        h = np.insert(h, bad + 1, hm)
    return f, h
