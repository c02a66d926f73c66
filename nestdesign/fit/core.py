"""``fit_plant``: rational + delay model of a measured frequency response, and its verdict.

Pipeline (all numerics on frequency-normalised data, ``s = j w / w0`` with ``w0`` the geometric
centre of the band):

1. per-point sigma from the file's quality figures or an estimated noise floor, combined with a
   systematic floor, isolated spikes de-weighted and listed (:mod:`.weights`); data with no
   usable signal raise :class:`~nestdesign.errors.FitError`;
2. known roots (``fixed_poles`` / ``fixed_zeros``) divided out;
3. competing starts, every one refined by the same weighted output-error NLS (:mod:`.nls`):
   weighted AAA models that stop at the noise floor, over trial delays (:mod:`.starts`), and
   the vector-fitting order search over a delay grid with grown warm starts (:mod:`.search`);
4. the smallest model that passes the chi-square and whiteness tests wins (:mod:`.order`),
   pruned backwards; otherwise the lowest BIC; duplicate roots and poles at the Q cap
   removed (or the pole restarted damped) where that refit is as good (:mod:`.repair`);
5. the verdict (:mod:`.verdict`): ``good`` / ``usable`` (systematic level and band named) /
   ``failed`` (warned, then raised unless accepted); degenerate roots are named
   (:mod:`.result`).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.errors import FitError
from nestdesign.fit.delay import parse_delay
from nestdesign.fit.order import Candidate, choose
from nestdesign.fit.problem import Problem, q_max_for
from nestdesign.fit.repair import repair
from nestdesign.fit.result import Built, announce, build_model
from nestdesign.fit.search import forward_search, prune, simplify
from nestdesign.fit.starts import aaa_candidates
from nestdesign.fit.weights import SYSTEMATIC_FLOOR, Weights, data_weights
from nestdesign.lti.zpk import pair_conjugates
from nestdesign.plant import PlantModel
from nestdesign.response import FrequencyResponse

__all__ = ["fit_plant", "NOISE_SIGMA"]

#: Median per-point sigma above which the data are treated as noise (no model can be claimed).
NOISE_SIGMA = 0.5
#: Largest parameter count the vector-fitting order search tries when AAA starts exist.
FORWARD_WITH_AAA = 8
#: Parameter counts tried before any AAA start (gain, delay and one or two roots).
SMALL_PARAMS = 4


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


def fit_plant(
    response: FrequencyResponse,
    *,
    band_hz: tuple[float, float] | None = None,
    order: str | tuple[int, int] = "auto",
    delay: str | float | tuple[float, float] | None = "auto",
    weights: str | ArrayLike = "auto",
    stable: bool | str = "auto",
    relative_degree: int | None = None,
    fixed_poles: Sequence[complex] = (),
    fixed_zeros: Sequence[complex] = (),
    floor: float = SYSTEMATIC_FLOOR,
    accept_failed: bool = False,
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
    stable : True, False or "auto"
        ``True`` forbids right-half-plane poles (zeros may lie in either half-plane), ``False``
        allows them; ``"auto"`` (default) fits with stable poles and, only when that fit is
        ``failed``, refits allowing right-half-plane poles and returns that model if it is not
        ``failed`` itself and has right-half-plane poles -- saying so in ``stats.verdict_detail`` and a
        :class:`FitQualityWarning` (an open-loop gain of a loop around an unstable plant needs
        them).  ``settings["stable"]`` in the provenance records which was used.
    relative_degree : int, optional
        Force (number of poles - number of zeros), fixed roots included.
    fixed_poles, fixed_zeros : sequence of complex
        Known roots in rad/s (complex pairs given in full), e.g. ``fixed_poles=(0,)`` for an
        integrator; they are kept exactly.
    floor : float
        Systematic-error floor, a fraction of |H| combined with every sigma (default 0.3 %,
        see :mod:`nestdesign.fit.weights`); 0 disables it.
    accept_failed : bool
        Return a model whose verdict is ``failed`` (after the warning) instead of raising.
    seed : int
        Recorded in the provenance; the algorithm itself is deterministic.

    Returns
    -------
    PlantModel
        ``stats.verdict`` is ``good`` (residual consistent with the noise), ``usable``
        (systematic residual below 20 %, the level and band named in ``stats.verdict_detail``)
        or ``failed``; ``stats.flags`` names degenerate roots, ``stats.deweighted`` the outliers.

    Raises
    ------
    FitError
        Contradictory settings, data no model fits (pure noise, a wrong file), or a ``failed``
        verdict without ``accept_failed``.

    Warns
    -----
    FitQualityWarning
        A ``usable`` or ``failed`` verdict (named with its numbers), or weights too large
        (chi2/dof far below 1).
    """
    if not isinstance(response, FrequencyResponse):
        raise FitError(f"fit_plant: expected a FrequencyResponse, got {type(response).__name__}")
    resp = response if band_hz is None else response.band(*band_hz)
    if resp.n_points < 4:
        raise FitError(f"{resp._label()}: only {resp.n_points} points in band; need at least 4")
    if np.any(resp.h == 0):
        raise FitError(f"{resp._label()}: response is exactly zero at some point; mask it first")
    wts: Weights = data_weights(resp, weights, floor=floor)
    med = float(np.median(wts.sigma))
    if med > NOISE_SIGMA:
        raise FitError(
            f"{resp._label()}: data are indistinguishable from noise (median relative error "
            f"{med:.3g} per point from {wts.kind} weights); check the file and the band"
        )
    fz = _complete_roots(fixed_zeros, "fixed_zeros")
    fp = _complete_roots(fixed_poles, "fixed_poles")
    if isinstance(stable, str) and stable != "auto":
        raise FitError(f"fit_plant: stable must be True, False or 'auto', got {stable!r}")
    stable = stable if isinstance(stable, str) else bool(stable)
    if stable is True and np.any(fp.real > 0):
        raise FitError(f"fixed_poles {fp[fp.real > 0]} lie in the right half-plane but stable=True")
    settings = {
        "band_hz": None if band_hz is None else list(band_hz),
        "order": order if isinstance(order, str) else list(order),
        "delay": delay if delay is None or isinstance(delay, (str, float, int)) else list(delay),
        "weights": weights if isinstance(weights, str) else "user array",
        "floor": floor,
        "relative_degree": relative_degree,
    }
    args = (resp, wts, fz, fp, order, delay, relative_degree, settings, seed)
    if stable is False or np.any(fp.real > 0):  # RHP fixed poles: the free ones may be too
        return announce(_fit_once(*args, stable=False)[0], accept_failed)
    if stable is True:
        built, hint = _fit_once(*args, stable=True, hint=True)
        return announce(built, accept_failed, hint)
    built, _ = _fit_once(*args, stable=True)
    if built.model.stats.verdict != "failed":
        return announce(built, accept_failed)
    alt, _ = _fit_once(*args, stable=False)
    n_rhp = int(np.sum(alt.model.poles.real > 0))
    failed = built.model.stats.verdict_detail.split(" (chi2/dof")[0]
    if alt.model.stats.verdict == "failed" or n_rhp == 0:
        return announce(built, accept_failed,
                        f"with right-half-plane poles allowed it {alt.model.stats.verdict_detail}")
    return announce(_allowed_rhp(alt, n_rhp, failed), accept_failed)


def _fit_once(resp: FrequencyResponse, wts: Weights, fz, fp, order, delay, relative_degree,
              settings: dict, seed: int, *, stable: bool, hint: bool = False) -> tuple[Built, str]:
    """One fit with poles confined to the left half-plane or not; with ``hint``, a failed fit
    also says how far right-half-plane poles would get (:func:`_unstable_hint`)."""
    w = resp.w_rad_s
    w0 = float(np.sqrt(w[0] * w[-1]))
    s = 1j * w / w0
    h = resp.h / _factor(s, fz / w0, fp / w0)
    dspec = parse_delay(delay, resp.f_hz, resp.phase_rad[-1] - resp.phase_rad[0])
    prob = Problem(s, h, wts.sigma, w0, stable, dspec, 2 * resp.n_points,
                   robust=False, q_max=q_max_for(resp.f_hz))
    cands: list[Candidate] = []
    if order == "auto":
        # tiny models first (a flat gain needs nothing else); then the AAA starts; then the
        # vector-fitting search for a model smaller than the AAA ones: up to the smallest
        # passing one, at most FORWARD_WITH_AAA parameters
        forward_search(prob, order, fz.size, fp.size, relative_degree, cands,
                       max_params=SMALL_PARAMS)
        if not any(c.passes for c in cands):
            aaa = aaa_candidates(prob, fz.size, fp.size, relative_degree)
            passing = [c.n_params for c in aaa if c.passes]
            cap = min(passing) if passing else (FORWARD_WITH_AAA if aaa else None)
            cands += aaa
            forward_search(prob, order, fz.size, fp.size, relative_degree, cands,
                           max_params=cap, min_params=SMALL_PARAMS + 1)
    else:
        forward_search(prob, order, fz.size, fp.size, relative_degree, cands)
    if not cands:
        raise FitError(f"{resp._label()}: no candidate order could be fitted")
    chosen, reached = choose(cands)
    if reached and order == "auto":
        chosen = prune(prob, chosen, cands, relative_degree, fz.size, fp.size)
    if order == "auto":
        chosen = repair(prob, chosen, cands, relative_degree, fz.size, fp.size)
    n_fixed = (fz.size, fp.size)
    n_free = (chosen.result.zeros.size, chosen.result.poles.size)
    prob, chosen, fz, fp = simplify(prob, chosen, fz, fp, keep_degree=relative_degree is not None)
    reached = reached and chosen.passes and (wts.absolute or wts.kind == "estimated")
    n_snap = (fz.size - n_fixed[0], fp.size - n_fixed[1])
    n_fold = (n_free[0] - chosen.result.zeros.size - n_snap[0],
              n_free[1] - chosen.result.poles.size - n_snap[1])
    snapped = [f"{n} {what} snapped to s = 0 (far below the band)"
               for n, what in ((n_snap[0], "zero(s)"), (n_snap[1], "pole(s)")) if n]
    snapped += [f"{n} {what} far above the band folded into the gain"
                for n, what in ((n_fold[0], "zero(s)"), (n_fold[1], "pole(s)")) if n]
    built = build_model(resp, chosen, reached, cands, prob, wts, fz, fp, {
        **settings, "stable": stable,
        "fixed_poles_rad_s": [[float(p.real), float(p.imag)] for p in fp],
        "fixed_zeros_rad_s": [[float(z.real), float(z.imag)] for z in fz],
    }, seed, snapped)
    text = ""
    if hint and order == "auto" and built.model.stats.verdict == "failed":
        text = _unstable_hint(prob, chosen, fz.size, fp.size, relative_degree)
    return built, text


def _allowed_rhp(alt: Built, n_rhp: int, stable_failed: str) -> Built:
    """``alt`` (a fit with right-half-plane poles, chosen by ``stable='auto'``) with that said
    in its verdict detail and a note."""
    rhp = alt.model.poles[(alt.model.poles.real > 0) & (alt.model.poles.imag >= 0)]
    where = ", ".join(("pair at " if p.imag > 0 else "") + f"{abs(p) / (2 * np.pi):.4g} Hz"
                      for p in rhp)
    why = (f"{n_rhp} right-half-plane pole(s) ({where}) allowed because the stable fit "
           f"{stable_failed}; stable=True (--stable) forbids them")
    st = alt.model.stats
    stats = replace(st, verdict_detail=f"{st.verdict_detail}; {why}")
    notes = alt.notes + ((why,) if st.verdict == "good" else ())  # a usable one warns its detail
    return replace(alt, model=replace(alt.model, stats=stats), notes=notes)


def _unstable_hint(prob: Problem, chosen: Candidate, nfz: int, nfp: int, relative_degree) -> str:
    """When the stable fit is poor, how far an AAA start with right-half-plane poles gets."""
    if chosen.passes or chosen.chi2_dof < 10.0:
        return ""
    alt = aaa_candidates(replace(prob, stable=False), nfz, nfp, relative_degree)
    if not alt:
        return ""
    best = min(alt, key=lambda c: c.chi2)
    if best.chi2_dof > 0.5 * chosen.chi2_dof:
        return ""
    n_rhp = int(np.sum(best.result.poles.real > 0))
    return (f"a model with {n_rhp} right-half-plane pole(s) reaches chi2/dof "
            f"{best.chi2_dof:.3g} (vs {chosen.chi2_dof:.3g}): if the plant may be unstable, "
            "fit with stable=False (--unstable)")
