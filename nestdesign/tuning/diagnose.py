"""Why a spec cannot be met: binding goals and computable reasons.

Two bounds are computed where they apply; either one *proves* the goals incompatible:

phase limit (delay limit on the UGF at the asked phase margin)
    The gain of a loop does not change its phase, so at any crossover frequency ``f`` in the UGF
    range the phase margin is at most ``PM_now(f) + sum_b max dphi_b(f)``, where ``dphi_b`` is the
    phase a compensator block can add by moving its tunable corner frequencies / Q within their
    bounds (searched on a grid, blocks are independent factors).  If that bound is below
    ``pm_min_deg`` everywhere in the range, no parameter set meets both goals.  The loop delay
    (hold, computation, plant delays) and the phase it costs at the lowest allowed UGF are named.
Bode's sensitivity integral (discrete loops)
    For a stable, strictly proper sampled loop ``(1/pi) int_0^pi ln|S(e^{j theta})| d theta >= 0``.
    With ``|S|`` bounded by the ``s_bounds`` on their bands and by the peak goal
    (``s_peak_max_db`` or ``1/modulus_margin_min``) elsewhere, the integral is at most
    ``sum_i (band_i / f_N) ln b_i + (rest / f_N) ln S_max``; a negative bound is infeasible.
"""

from __future__ import annotations

import itertools
from typing import Mapping

import numpy as np

from nestdesign.analysis.loops import NestedSystem
from nestdesign.analysis.params import tunable_parameters
from nestdesign.spec.compensators import REGISTRY, block_zpk
from nestdesign.spec.schema import Spec
from nestdesign.tuning.problem import _ctrl_w
from nestdesign.tuning.result import Diagnosis
from nestdesign.tuning.verify import Verification
from nestdesign.units import wrap_deg

__all__ = ["diagnose", "phase_limit", "bode_integral_bound", "loop_delay_s"]

_GRID = 13


def loop_delay_s(spec: Spec, lname: str) -> float:
    """Pure delay of a loop: computation delay, half a sample of ZOH, and each plant block's mean delay.

    The plant part is :meth:`LoopSpec.plant_delay_s <nestdesign.spec.schema.LoopSpec.plant_delay_s>` (each
    block's mean delay from the plant-block registry).

    Parameters
    ----------
    spec : Spec
        The spec.
    lname : str
        Dotted loop name (``h.dws``).

    Returns
    -------
    float
        Seconds.
    """
    loop = spec.loop(lname)
    tau = 0.0
    if loop.fs_hz is not None:
        tau += loop.computation_delay_samples / loop.fs_hz + (0.5 / loop.fs_hz if loop.hold == "zoh" else 0.0)
    return tau + loop.plant_delay_s()


def _block_phase(btype: str, values: Mapping, w: np.ndarray) -> np.ndarray:
    z = block_zpk(btype, values)
    s = 1j * w
    ph = np.zeros_like(w)
    for r in z.zeros:
        ph += np.angle(s - r)
    for r in z.poles:
        ph -= np.angle(s - r)
    return ph + (np.pi if z.k < 0 else 0.0)


def phase_limit(system: NestedSystem, lname: str, f_hz: np.ndarray) -> np.ndarray:
    """Upper bound (deg) of the phase margin at each ``f_hz`` if the loop crossed over there."""
    spec = system.spec
    L = system.loop_response(lname, f_hz, view="sampled").L
    pm_now = np.asarray(wrap_deg(np.degrees(np.angle(L)) + 180.0), float)
    w = _ctrl_w(system, lname, np.asarray(f_hz, float))
    tun = {t.key: t for t in tunable_parameters(spec) if t.loop == lname}
    gain = np.zeros_like(w)
    for label, btype, vals in system.compensator_values(lname):
        keys = [p for p in vals if f"{lname}.{label}.{p}" in tun and REGISTRY[btype].param(p).kind != "gain"]
        if not keys:
            continue
        base = _block_phase(btype, vals, w)
        axes = [np.geomspace(tun[f"{lname}.{label}.{p}"].lower, tun[f"{lname}.{label}.{p}"].upper, _GRID)
                for p in keys]
        best = np.full_like(w, -np.inf)
        for combo in itertools.product(*axes):
            v = dict(vals)
            v.update(zip(keys, combo, strict=True))
            try:
                best = np.maximum(best, _block_phase(btype, v, w))
            except (ValueError, ZeroDivisionError):
                continue
        gain += np.maximum(best - base, 0.0)
    return pm_now + np.degrees(gain)


def bode_integral_bound(spec: Spec, lname: str) -> float | None:
    """Upper bound of ``(1/pi) int_0^pi ln|S| d theta`` the goals allow (None when unbounded)."""
    loop = spec.loop(lname)
    g = loop.goals
    if loop.fs_hz is None:
        return None
    s_max = None
    if g.s_peak_max_db is not None:
        s_max = 10 ** (g.s_peak_max_db / 20.0)
    if g.modulus_margin_min is not None:
        s_max = min(s_max or np.inf, 1.0 / g.modulus_margin_min)
    if s_max is None:
        return None
    fn = loop.fs_hz / 2.0
    covered, total = 0.0, 0.0
    for b in g.s_bounds:
        if b.band_hz is None or b.function != "S" or b.sense != "max":
            continue
        lo, hi = max(b.band_hz[0], 0.0), min(b.band_hz[1], fn)
        if hi > lo:
            covered += (hi - lo) / fn
            total += (hi - lo) / fn * np.log(10 ** (b.max_db / 20.0))
    if covered == 0.0:
        return None
    return float(total + (1.0 - covered) * np.log(s_max))


def diagnose(spec: Spec, params: Mapping[str, float], ver: Verification) -> Diagnosis:
    """Binding goals of an unmet design and the reasons that can be computed (see module docstring)."""
    binding = [f"{k}:{g.goal} (normalised {g.normalized:.4g})" for k, g in ver.failing()]
    binding += [f"{k}: not analysable ({msg})" for k, msg in ver.errors.items()]
    reasons: list[str] = []
    proven = False
    system = NestedSystem(spec, dict(params))
    for lname in spec.loop_names():
        loop = spec.loop(lname)
        g = loop.goals
        if g.ugf_hz is not None and g.pm_min_deg is not None:
            lo, hi = g.ugf_hz.bounds()
            f_max = loop.fs_hz / 2 * 0.95 if loop.fs_hz else (loop.f_max_hz or 1e5)
            hi = min(hi, f_max)
            if lo < hi:
                f = np.geomspace(lo, hi, 40)
                try:
                    pm_max = phase_limit(system, lname, f)
                except (ValueError, ArithmeticError):
                    pm_max = None
                if pm_max is not None and float(np.max(pm_max)) < g.pm_min_deg:
                    tau = loop_delay_s(spec, lname)
                    proven = True
                    reasons.append(
                        f"{lname}: delay limit: at any UGF in [{lo:.4g}, {hi:.4g}] Hz the phase margin is at most "
                        f"{float(np.max(pm_max)):.1f} deg < pm_min_deg {g.pm_min_deg} (loop delay {tau:.4g} s costs "
                        f"{360 * lo * tau:.1f} deg at {lo:.4g} Hz; the compensator's tunable blocks cannot add the "
                        "missing phase within their bounds): lower the UGF range, accept a smaller PM, reduce the "
                        "delay or add a lead block")
        bound = bode_integral_bound(spec, lname)
        if bound is not None and bound < 0:
            proven = True
            reasons.append(
                f"{lname}: Bode's sensitivity integral: the |S| goals allow (1/pi) int ln|S| dtheta <= {bound:.3g} "
                "< 0, but a stable sampled loop needs it >= 0: relax the s_bounds or allow a higher |S| peak")
    if not reasons:
        reasons.append("no proof of infeasibility found: the returned design minimises the worst hard-goal "
                       "violation found by the local searches (try more --starts or wider bounds)")
    return Diagnosis(tuple(binding), tuple(reasons), proven)
