"""Compile a spec into a backend-neutral tuning problem.

Decision vector
    ``z`` in ``[0, 1]^n``, one entry per tunable parameter of the loops being tuned, log-scaled
    within its bounds: ``value = lower * (upper / lower) ** z``.  :meth:`TuningProblem.params`
    is the inverse map back to named (dotted) parameters.
Frequency sets
    Every loop is evaluated on its own grid (dense near resonances, ending at the loop's Nyquist
    frequency for sampled loops), in the same *sampled* view the verification uses: for Tustin
    controllers the discrete response equals the continuous one evaluated at the warped frequency
    ``c tan(w T / 2)``, so the tuner sees exactly the controller that will run.  Everything in a
    loop that does not depend on the parameters (hold, computation delay, plant blocks other than
    inner closed loops) is evaluated once per grid.  Outer loops close their inner loops
    symbolically, so the whole nest is tuned jointly.
Crossover
    Each loop with a UGF goal gets a crossover frequency ``w_c`` as an extra decision variable
    inside the UGF range; the parameter-independent part of its loop (and of its inner loops) is
    fitted there by Chebyshev series in ``log w`` so that ``L(j w_c)`` is a smooth expression.
Goals
    Goal values are normalised as in :mod:`nestdesign.requirements` (``<= 1`` met).  Hard goals
    become constraints, soft goals (``goals.soft``) penalised slacks in the objective.

The formulation itself (which constraint expresses which goal) lives in the backends; the data
model, maps and the numeric evaluation of the same model (used by the brute-force benchmark and
by start-point selection) live in :mod:`.model`; this module builds it from a spec.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from nestdesign.analysis.loops import NestedSystem, loops_of_axis
from nestdesign.analysis.params import TunableParam, loop_key, tunable_parameters
from nestdesign.analysis.requirements import mask_asd
from nestdesign.analysis.sources import LineSet, path_factor_value, source_spectrum
from nestdesign.errors import TuningError
from nestdesign.lti.grid import loop_grid
from nestdesign.lti.hold import hold_and_delay
from nestdesign.spec.requirements import SIMULATION_FACTORS
from nestdesign.spec.schema import Spec
from nestdesign.tuning.model import CrossoverFit, FreqSet, LoopPlan, PointingData, TuningProblem
from nestdesign.tuning.verify import cached_system
from nestdesign.units import TWO_PI

__all__ = ["TuningProblem", "FreqSet", "CrossoverFit", "LoopPlan", "PointingData", "compile_problem", "freq_set",
           "crossover_fit", "OBJECTIVES"]

OBJECTIVES = ("max_low_freq_gain", "min_pointing_rms", "min_ttl")

#: grid density of the tuning grids (the verification uses 200 per decade)
TUNE_POINTS_PER_DECADE = 40
#: density from the UGF range to a decade above it (where the phase crossovers are)
TUNE_DENSE_POINTS_PER_DECADE = 200
#: points per resonance / crossover-band cluster of the tuning grids
TUNE_CLUSTER_POINTS = 25
#: points within +-10 % of each resonance above the UGF of a loop with ``gain_stabilised_min_db``
PEAK_POINTS = 121


# ---------------------------------------------------------------------------------- compile
def _warp(system: NestedSystem, lname: str) -> tuple[float | None, float | None]:
    loop = system.spec.loop(lname)
    if loop.fs_hz is None:
        return None, None
    T = 1.0 / loop.fs_hz
    method, pw = system.discretization(lname)
    if pw is not None:
        w0 = TWO_PI * pw
        return w0 / np.tan(0.5 * w0 * T), T
    if method == "tustin":
        return 2.0 / T, T
    return None, None  # matched / zoh: continuous approximation, verification decides


def _ctrl_w(system: NestedSystem, lname: str, f: NDArray) -> NDArray:
    c, T = _warp(system, lname)
    w = TWO_PI * f
    return w if c is None else c * np.tan(w * T / 2.0)


def _fixed_part(system: NestedSystem, lname: str, f: NDArray, source: str) -> NDArray:
    """Everything of the loop except the compensator and closed inner loops.

    For a stage coupled by non-diagonal matrices the loop broken at its own channel (other axes
    closed at the current parameters, exact) is divided by its compensator and by the SISO closed
    inner loops at the current parameters: exact there, the cross-axis coupling frozen elsewhere
    (the verification analyses the coupled stage exactly).
    """
    loop = system.spec.loop(lname)
    out = hold_and_delay(f, loop.fs_hz, loop.computation_delay_samples, loop.hold)
    a, _, stage = lname.partition(".")
    if system._stage_is_coupled(stage):
        lr = system.loop_response(lname, f, view="sampled", source=source)
        out = out * lr.plant
        for b in loop.plant:
            if b.role == "inner_loop":
                inner = system.loop_response(f"{a}.{b.loop}", f, view="sampled", source=source)
                out = out / (inner.T if b.function == "T" else inner.S)
        return out
    return out * system.plant_response(lname, f, view="sampled", source=source, closed_loops=False)


def _closures(spec: Spec) -> dict[str, list[tuple[str, str]]]:
    out = {}
    for lname in spec.loop_names():
        a = lname.partition(".")[0]
        out[lname] = [(f"{a}.{b.loop}", b.function) for b in spec.loop(lname).plant if b.role == "inner_loop"]
    return out


def _chain_of(closures: Mapping[str, list], lname: str) -> list[str]:
    out = [lname]
    for inner, _ in closures[lname]:
        out.extend(k for k in _chain_of(closures, inner) if k not in out)
    return out


def freq_set(system: NestedSystem, loops: Sequence[str], f: NDArray, source: str = "model") -> FreqSet:
    """:class:`FreqSet` of ``loops`` on ``f``."""
    f = np.asarray(f, float)
    return FreqSet(f, {k: _ctrl_w(system, k, f) for k in loops}, {k: _fixed_part(system, k, f, source) for k in loops})


def crossover_fit(system: NestedSystem, chain: Sequence[str], band: tuple[float, float],
                  source: str = "model", tol: float = 1e-7) -> CrossoverFit:
    """Chebyshev fits of the fixed parts of ``chain`` over ``band`` (Hz)."""
    lo, hi = band[0] / 1.02, band[1] * 1.02
    u = np.linspace(np.log(TWO_PI * lo), np.log(TWO_PI * hi), 400)
    mid, half = 0.5 * (u[0] + u[-1]), 0.5 * (u[-1] - u[0])
    x = (u - mid) / half
    f = np.exp(u) / TWO_PI
    mags, phs, warps, worst = {}, {}, {}, 0.0
    for k in chain:
        g = _fixed_part(system, k, f, source)
        lm, ph = np.log(np.abs(g)), np.unwrap(np.angle(g))
        for deg in (4, 6, 8, 12, 16, 24, 32):
            cm = np.polynomial.chebyshev.chebfit(x, lm, deg)
            cp = np.polynomial.chebyshev.chebfit(x, ph, deg)
            err = max(np.max(np.abs(np.polynomial.chebyshev.chebval(x, cm) - lm)),
                      np.max(np.abs(np.polynomial.chebyshev.chebval(x, cp) - ph)))
            if err < tol:
                break
        mags[k], phs[k], warps[k] = cm, cp, _warp(system, k)
        worst = max(worst, float(err))
    return CrossoverFit((lo, hi), float(mid), float(half), mags, phs, warps, worst)


def _ugf_band(system: NestedSystem, lname: str) -> tuple[float, float] | None:
    loop = system.spec.loop(lname)
    if loop.goals.ugf_hz is None:
        return None
    lo, hi = loop.goals.ugf_hz.bounds()
    f_min, f_max = system.loop_band(lname)
    lo = max(lo, f_min * 1.01)
    hi = min(hi, f_max * 0.98 if loop.fs_hz is None else 0.45 * loop.fs_hz)
    if not lo < hi:
        raise TuningError(f"{loop_key(lname)}.goals.ugf_hz: UGF goal {loop.goals.ugf_hz.bounds()} Hz is outside "
                          f"the loop band {f_min:.4g}-{f_max:.4g} Hz")
    return lo, hi


def _tuning_grid(system: NestedSystem, lname: str, band: tuple[float, float] | None,
                 extra: Sequence[float]) -> NDArray:
    """Tuning grid: the verification grid's span (to Nyquist), coarser, sparse far below the UGF."""
    loop = system.spec.loop(lname)
    f_min, f_max = system.loop_band(lname)
    feats = [x for x in system.resonance_features(lname) if f_min < x < f_max]
    if band is not None:
        feats.extend(x for x in band if f_min < x < f_max)
    kw = {"nyquist_hz": loop.fs_hz / 2.0} if loop.fs_hz is not None else {}
    f = loop_grid(f_min, None if loop.fs_hz is not None else f_max, points_per_decade=TUNE_POINTS_PER_DECADE,
                  refine=TUNE_CLUSTER_POINTS, features_hz=feats, **kw)
    if band is not None:
        far = f < band[0] / 30.0
        keep = ~far | (np.arange(f.size) % 4 == 0)
        keep[0] = True
        f = f[keep]
        # phase crossovers (GM) usually sit within a decade above the UGF range: sample it densely
        top = min(band[1] * 10.0, f[-1])
        if top > band[0]:
            dense = np.geomspace(band[0], top, int(np.ceil(np.log10(top / band[0]) * TUNE_DENSE_POINTS_PER_DECADE)) + 1)
            f = np.unique(np.concatenate([f, dense]))
    if loop.goals.gain_stabilised_min_db is not None:
        # resonance peaks above the UGF are bounded in |L|: sample them finely (0.16 % spacing)
        above = band[1] if band is not None else f_min
        peaks = [np.geomspace(x / 1.1, x * 1.1, PEAK_POINTS) for x in feats if x > above]
        if peaks:
            f = np.unique(np.concatenate([f, *peaks]))
    pts = [b.f_hz for b in (*loop.goals.s_bounds, *loop.goals.l_bounds) if b.f_hz is not None] + list(extra)
    if pts:
        f = np.unique(np.concatenate([f, [p for p in pts if f[0] <= p <= f[-1]]]))
    if loop.fs_hz is not None:
        f = f.copy()
        f[-1] = f[-1] * (1 - 1e-7)  # the Tustin warp is singular exactly at Nyquist
    return f


#: relative half-width and points of the dense clusters around the compile-time design's gain and
#: phase crossovers (the GM wedge and the every-crossover-in-range rows hold between grid points)
CROSSING_CLUSTER = (0.04, 41)


def _refine_crossings(system: NestedSystem, lname: str, f: NDArray) -> NDArray:
    """``f`` plus dense clusters around the gain and phase crossovers of the loop at the design the
    problem is compiled at (the start design, then the last verified candidate in repair rounds)."""
    if not system.has_model_view(lname):
        return f
    L = system.loop_response(lname, f, view="sampled" if system.spec.loop(lname).fs_hz else "continuous").L
    with np.errstate(divide="ignore"):
        lm = np.log(np.abs(L))
    ph = np.angle(L)
    gain = np.flatnonzero(np.diff(np.sign(lm)) != 0)
    phase = np.flatnonzero((np.diff(np.sign(ph)) != 0) & (np.abs(ph[:-1]) > np.pi / 2))  # through -180 deg
    h, n = CROSSING_CLUSTER
    pts = [np.geomspace(f[i] / (1 + h), f[i + 1] * (1 + h), n) for i in np.concatenate([gain, phase])]
    if not pts:
        return f
    extra = np.concatenate(pts)
    out = np.unique(np.concatenate([f, extra[(extra > f[0]) & (extra < f[-1])]]))
    return out


def _raw_grid(system: NestedSystem, lname: str) -> NDArray:
    """The measured frequencies of a loop's raw view (up to Nyquist for sampled loops)."""
    f = system.raw_grid(lname)
    if f is None:
        raise TuningError(f"{loop_key(lname)}.plant: no measurement in the plant chain for the raw-data view")
    fs = system.spec.loop(lname).fs_hz
    if fs is not None:
        f = f[f < fs / 2.0]
    return np.asarray(f, float)


def _pointing_data(system: NestedSystem, objective: str, source: str) -> dict[str, PointingData]:
    spec = system.spec
    req = spec.requirements.pointing
    if req is None:
        return {}
    ob = spec.tuning.objective
    out = {}
    for axis in spec.axes:
        band = ob.band_hz or req.rms_band(axis) or req.mask.band_hz
        lo = min(band[0], req.mask.band_hz[0])
        hi = max(band[1], req.mask.band_hz[1])
        f = np.unique(np.concatenate([np.geomspace(lo, hi, 160), band, req.mask.band_hz]))
        loops = loops_of_axis(spec, axis)
        sources = []
        for src in req.sources.values():
            if src.axes is not None and axis not in src.axes:
                continue
            spectrum = source_spectrum(src.asd, spec.simulation, spec.base_dir())
            if isinstance(spectrum, LineSet):
                continue  # discrete lines have no ASD on the grid (the analysis budget adds their power)
            through = tuple(path_factor_value(x, axis, spec.simulation) if x in SIMULATION_FACTORS else x
                            for x in src.through)
            sources.append((through, spectrum(f)))
        sel = (f >= band[0]) & (f <= band[1])
        w = np.zeros_like(f)
        fb = f[sel]
        if fb.size >= 2:
            d = np.diff(fb)
            w_b = np.zeros_like(fb)
            w_b[:-1] += d / 2
            w_b[1:] += d / 2
            w[sel] = w_b
        ttl2 = 1.0
        if objective == "min_ttl":
            ttl = spec.requirements.ttl
            if ttl is None:
                raise TuningError("tuning.objective.type: objective min_ttl needs requirements.ttl")
            ttl2 = (ttl.a1_m_per_rad if axis == ttl.alpha_axis else ttl.b1_m_per_rad if axis == ttl.beta_axis
                    else 0.0) ** 2
        msk = mask_asd(req.mask, f)
        msel = (f >= req.mask.band_hz[0]) & (f <= req.mask.band_hz[1])
        out[axis] = PointingData(freq_set(system, loops, f, source), sources, w, ttl2, msk**2, msel, bool(req.goal))
    return out


def compile_problem(
    spec: Spec,
    *,
    loops: Sequence[str] | None = None,
    params: Mapping[str, float] | None = None,
    extra_freqs: Mapping[str, Sequence[float]] | None = None,
    tighten: Mapping[str, Mapping[str, float]] | None = None,
    source: str = "model",
    wide_crossover: bool = False,
    objective_only: bool = False,
) -> TuningProblem:
    """Compile ``spec`` into a :class:`TuningProblem`.

    Parameters
    ----------
    spec : Spec
    loops : sequence of str, optional
        Loops to tune (default all); tunables of other loops stay at ``params`` / start values.
    params : mapping, optional
        Current values of tunable parameters (start values otherwise).
    extra_freqs : mapping, optional
        Extra grid frequencies (Hz) per loop (critical frequencies found by verification).
    tighten : mapping, optional
        Per loop, per goal name, an extra margin the constraints add (deg, dB or relative).
    source : {"model", "raw"}
        Plant data for the fixed parts.
    wide_crossover : bool
        Fit the crossover data over three times the UGF range each way (best-effort and soft UGF
        goals let the crossover leave the range).
    objective_only : bool
        Only what :meth:`TuningProblem.objective_value` needs (no loop grids, no crossover fits).
    """
    params = dict(params or {})
    all_tun = tunable_parameters(spec)
    known = {t.key for t in all_tun}
    bad = set(params) - known
    if bad:
        raise TuningError(f"unknown parameter(s) {sorted(bad)}; tunable: {sorted(known)}")
    names = spec.loop_names()
    loops = list(names if loops is None else loops)
    for k in loops:
        if k not in names:
            raise TuningError(f"no loop {k!r} to tune (have {names})")

    system = cached_system(spec, params)
    variables = []
    for t in all_tun:
        if t.loop in loops:
            v = float(np.clip(params.get(t.key, t.value), t.lower, t.upper))
            variables.append(TunableParam(t.key, t.loop, t.block, t.param, t.kind, v, t.lower, t.upper))
    if not variables:
        raise TuningError(f"loops {loops}: no tunable parameters ({{value, min, max}} in a compensator block)")
    fixed = {t.key: float(params.get(t.key, t.value)) for t in all_tun if t.loop not in loops}
    closures = _closures(spec)
    objective = spec.tuning.objective.type
    ob_loops = list(spec.tuning.objective.loops or loops)
    ob_loops = [k for k in ob_loops if k in loops] or loops
    plans = {}
    for lname in loops:
        ch = _chain_of(closures, lname)
        band = _ugf_band(system, lname)
        if source == "raw":
            f = _raw_grid(system, lname)
        elif objective_only:
            f = np.array(system.loop_band(lname), float)
        else:
            f = _tuning_grid(system, lname, band, (extra_freqs or {}).get(lname, ()))
            f = _refine_crossings(system, lname, f)
        xfit = None
        if band is not None and not objective_only:
            wide = wide_crossover or "ugf_hz" in spec.loop(lname).goals.soft
            f_lo, f_hi = system.loop_band(lname)
            fit_band = (max(band[0] / 3, f_lo * 1.03), min(band[1] * 3, f_hi * 0.97 if spec.loop(lname).fs_hz is None
                                                           else 0.45 * spec.loop(lname).fs_hz)) if wide else band
            xfit = crossover_fit(system, ch, fit_band, source)
        low = None
        gain_at = spec.tuning.objective.max_gain_at
        if objective == "max_low_freq_gain" and lname in ob_loops and gain_at is not None:
            fa = gain_at.f_hz
            if not f[0] <= fa <= f[-1]:
                raise TuningError(f"tuning.objective.max_gain_at.f_hz: {fa} Hz is outside loop {lname}'s "
                                  f"{'measured data' if source == 'raw' else 'band'} {f[0]:.4g}-{f[-1]:.4g} Hz")
            low = freq_set(system, ch, np.array([fa]), source)
        elif objective == "max_low_freq_gain" and lname in ob_loops:
            if spec.tuning.objective.band_hz is not None:
                lb = spec.tuning.objective.band_hz
            elif band is not None:
                lb = (band[0] / 20.0, band[0] / 2.0)
            else:
                raise TuningError(f"tuning.objective.band_hz: objective max_low_freq_gain of {lname} needs it or a "
                                  "UGF goal (the default band is the decade below the UGF range)")
            if source == "raw":
                lb = (max(lb[0], f[0]), min(lb[1], f[-1]))
                if not lb[0] < lb[1]:
                    raise TuningError(f"tuning.objective.band_hz: the objective band of {lname} is outside the measured data "
                                      f"{f[0]:.4g}-{f[-1]:.4g} Hz")
            low = freq_set(system, ch, np.geomspace(lb[0], lb[1], 24), source)
        grid = freq_set(system, ch, f, source) if not objective_only else None
        plans[lname] = LoopPlan(lname, spec.loop(lname).fs_hz, grid, band, xfit, low,
                                spec.loop(lname).goals, dict((tighten or {}).get(lname, {})))
    pointing = _pointing_data(system, objective, source) if spec.requirements.pointing else {}
    if objective in ("min_pointing_rms", "min_ttl") and not pointing:
        raise TuningError(f"tuning.objective.type: objective {objective} needs requirements.pointing with sources")
    prob = TuningProblem(spec, system, loops, variables, fixed, plans, closures, pointing, objective, ob_loops, source)
    if not objective_only:
        for plan in plans.values():
            if plan.goals.gain_stabilised_min_db is not None:
                plan.peak_idx = _peak_points(prob, plan, params)
    return prob


#: relative half-width of the frequency clusters where ``gain_stabilised_min_db`` is enforced
PEAK_CLUSTER = 0.2


def _peak_points(prob: TuningProblem, plan: LoopPlan, params: Mapping[str, float]) -> NDArray:
    """Grid indices above the UGF range near the loop's resonances and near the local maxima of
    ``|L|`` at ``params`` (the design the problem is compiled at): where a resonance can rise back
    towards unity."""
    f = plan.grid.f_hz
    L = prob.loop_L(plan.name, plan.grid, prob.params(prob.z_of(params)))
    a = np.abs(L)
    if plan.ugf_band_hz is not None:
        f_above = plan.ugf_band_hz[1]
    else:
        f_above = float(f[np.flatnonzero(a >= 1.0)[-1]]) if np.any(a >= 1.0) else float(f[0])
    peaks = list(prob.system.resonance_features(plan.name))
    up = np.r_[False, a[1:] > a[:-1]]
    down = np.r_[a[:-1] >= a[1:], True]
    peaks.extend(f[up & down])
    near = np.zeros(f.size, bool)
    for fp in peaks:
        if fp > f_above:
            near |= (f >= fp / (1 + PEAK_CLUSTER)) & (f <= fp * (1 + PEAK_CLUSTER))
    return np.flatnonzero(near & (f > f_above))
