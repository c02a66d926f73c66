"""Loop margins and closed-loop stability of a SISO loop sampled on a frequency grid.

Conventions: negative feedback, open loop ``L``, ``S = 1/(1+L)``, ``T = L/(1+L)``; frequencies in
Hz at the interface; phase margins in degrees; gains in dB where a name ends in ``_db``.

Definitions used (all evaluated on the grid, refined with ``L_func`` when a model is given):

gain crossover
    ``|L| = 1``; *downward* when ``|L|`` falls through 1 with increasing frequency.
phase margin
    ``PM = 180 + angle L`` wrapped to ``(-180, 180]`` degrees, at a gain crossover.
phase crossover
    ``angle L = -180 (mod 360)``: ``Im L = 0`` with ``Re L < 0``.
gain margin
    ``GM = -20 log10 |L|`` dB at a phase crossover (negative when ``|L| > 1`` there, as at the
    lower phase crossover of a conditionally stable loop).  The reported ``gain_margin_db`` is the
    one of smallest magnitude, sign kept; ``inf`` when there is no phase crossover.
delay margin
    the smallest extra pure delay that puts ``L`` through -1:
    ``min_c ((PM_c in rad) mod 2 pi) / omega_c`` over all gain crossovers (for a positive PM this
    is ``PM_rad / omega_c``); ``inf`` without gain crossover, ``None`` when the loop is unstable.
modulus margin
    ``min |1 + L| = 1 / max |S|``, the distance of the Nyquist curve to -1.
disk margin
    balanced (skew sigma = 0) disk margin of Seiler, Packard & Gahinet (2020), "An Introduction
    to Disk Margins", IEEE Control Systems Magazine 40(5): ``alpha_max = 1 / max |S - 1/2|``
    (= ``2 / max |S - T|``).  The loop tolerates any simultaneous gain/phase perturbation
    ``f = (2 + alpha delta) / (2 - alpha delta)``, ``|delta| <= 1``, ``alpha < alpha_max``:
    disk gain margin ``[(2 - a)/(2 + a), (2 + a)/(2 - a)]`` (``-inf, +inf`` dB once ``a >= 2``) and
    disk phase margin ``2 atan(a / 2)``.  Zero for an unstable loop.

Stability: the Nyquist count on the grid with the open-loop unstable poles ``P`` counted, and
the closed-loop poles of a rational model when one is given; both must agree, else the loop is
reported unstable (:mod:`nestdesign.analysis.stability_verdict`).

=========================  ==========  ==================================================
``rational``               loop        second verdict
=========================  ==========  ==================================================
None                       any         none (``stability_method = "nyquist-grid"``)
``Zpk``                    continuous  closed-loop poles, delay as Padé (``"both"``)
``DiscreteZpk``            discrete    closed-loop z-poles, delays exact (``"both"``)
``SampledLoopModel``       discrete    exact z-poles of controller x ZOH x delay x plant
``Zpk``                    discrete    poles of the continuous approximation beside the
                                       grid verdict (a note when they differ)
=========================  ==========  ==================================================

A discrete loop whose response
is exactly 0 at Nyquist (Tustin zeros at ``z = -1``) is evaluated at ``fs/2 (1 - 1e-6)`` there.

Limitations: open-loop poles on the imaginary axis (unit circle) other than ``s = 0`` (``z = 1``),
e.g. an undamped resonant controller, are not indented -- pass ``rational`` for a verdict; a
crossing that only touches ``|L| = 1`` or the -180 degree line between grid points is not seen;
on raw data (no ``L_func``) extrema are grid values and crossings are interpolated linearly in
``ln f`` (``ln|L|``, unwrapped phase).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from nestdesign.analysis.crossings import (
    GridLoop,
    check_count,
    complementary,
    designate_ugf,
    gain_crossovers,
    loop_peaks,
    phase_crossovers,
    sensitivity,
    validate_open_loop,
)
from nestdesign.analysis.lti_input import open_loop_input
from nestdesign.analysis.stability_verdict import check_rational, stability_verdict
from nestdesign.errors import AnalysisError, MarginWarning
from nestdesign.lti.grid import ResponseFunc, densify
from nestdesign.lti.sampled_poles import SampledLoopModel
from nestdesign.lti.stability import (
    DiscreteZpk,
    closed_loop_poles,
    detect_integrators,
    nyquist_contour,
    nyquist_encirclements,
    pade_order_for,
    pade_zpk,
)
from nestdesign.lti.zpk import Zpk
from nestdesign.units import TWO_PI, mag_to_db

__all__ = [
    "Margins",
    "compute_margins",
    "sensitivity",
    "complementary",
    "disk_margin_ranges",
    "MARGIN_KEYS",
    # re-exported from nestdesign.lti.stability
    "DiscreteZpk",
    "nyquist_encirclements",
    "nyquist_contour",
    "detect_integrators",
    "closed_loop_poles",
    "pade_zpk",
    "pade_order_for",
]

#: JSON keys of :meth:`Margins.to_dict`, in order
MARGIN_KEYS = (
    "ugf_hz", "crossovers_hz", "phase_margin_deg", "phase_margins_deg", "gain_margin_db",
    "gain_margins_db", "phase_crossovers_hz", "delay_margin_s", "modulus_margin",
    "modulus_margin_hz", "s_peak_db", "s_peak_hz", "t_peak_db", "t_peak_hz", "disk_margin",
    "disk_gain_margin_db", "disk_phase_margin_deg", "stable", "stability_method",
    "encirclements", "open_loop_rhp_poles", "open_loop_poles_known", "stability_detail",
    "f_min_hz", "f_max_hz",
)


def _json_float(x: float | None) -> float | None:
    """None for None, inf and NaN; a plain float otherwise."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


@dataclass(frozen=True)
class Margins:
    """Margins and stability verdict of one SISO loop (see the module docstring for definitions).

    All frequencies in Hz.  ``None`` means "not applicable" (no crossover, no verdict), ``inf``
    "unbounded" (``gain_margin_db`` without phase crossover, ``delay_margin_s`` without gain
    crossover).  ``closed_loop_poles`` are in rad/s (continuous model) or in the z-plane
    (``DiscreteZpk``).  ``integrators`` and ``open_loop_rhp_poles`` record what the Nyquist count
    assumed.
    """

    ugf_hz: float | None
    crossovers_hz: tuple[float, ...]
    phase_margin_deg: float | None
    phase_margins_deg: tuple[float, ...]
    gain_margin_db: float
    gain_margins_db: tuple[float, ...]
    phase_crossovers_hz: tuple[float, ...]
    delay_margin_s: float | None
    modulus_margin: float
    modulus_margin_hz: float
    s_peak_db: float
    s_peak_hz: float
    t_peak_db: float
    t_peak_hz: float
    disk_margin: float
    disk_gain_margin_db: tuple[float, float]
    disk_phase_margin_deg: float
    stable: bool | None
    stability_method: str
    encirclements: int | None
    closed_loop_poles: tuple[complex, ...] | None
    f_min_hz: float
    f_max_hz: float
    integrators: int = 0
    open_loop_rhp_poles: int = 0
    open_loop_poles_known: bool = True
    stability_detail: str = ""

    def to_dict(self) -> dict:
        """JSON-safe dict with exactly the keys of :data:`MARGIN_KEYS`.

        Infinite or undefined numbers become ``null`` (JSON has neither ``inf`` nor ``NaN``):
        ``gain_margin_db`` without phase crossover, ``delay_margin_s`` without gain crossover or
        for an unstable loop, the ends of ``disk_gain_margin_db`` once ``disk_margin >= 2``.
        ``closed_loop_poles``, ``integrators`` and ``open_loop_rhp_poles`` are not included.
        """
        out: dict = {}
        for key in MARGIN_KEYS:
            v = getattr(self, key)
            if isinstance(v, tuple):
                out[key] = [_json_float(x) for x in v]
            elif v is None or isinstance(v, (bool, str)):
                out[key] = v
            elif isinstance(v, (int, np.integer)):
                out[key] = int(v)
            else:
                out[key] = _json_float(v)
        return out


def disk_margin_ranges(alpha: float) -> tuple[tuple[float, float], float]:
    """Disk gain margin (dB, low/high) and disk phase margin (deg) of a balanced disk margin.

    The gain range is ``(2 -+ alpha)/(2 +- alpha)``, ``(-inf, inf)`` dB once ``alpha >= 2`` (to
    1e-9); the phase margin is ``2 atan(alpha/2)`` (Seiler, Packard & Gahinet 2020, skew 0).
    """
    a = float(alpha)
    if a >= 2.0 * (1.0 - 1e-9):  # rounding of alpha = 2 (e.g. L = k/s) must not read as 300 dB
        gm = (-math.inf, math.inf)
    else:
        hi = 20.0 * math.log10((2.0 + a) / (2.0 - a))
        gm = (-hi, hi)
    return gm, math.degrees(2.0 * math.atan(a / 2.0))


# --------------------------------------------------------------------------- main entry


def compute_margins(
    f_hz: ArrayLike | Any,
    L: ArrayLike | None = None,
    *,
    L_func: ResponseFunc | None = None,
    ugf_hint_hz: float | None = None,
    open_loop_rhp_poles: int | None = None,
    integrators: int | str = 0,
    discrete_fs_hz: float | None = None,
    rational: Zpk | DiscreteZpk | SampledLoopModel | None = None,
    count_from_hz: float | None = None,
) -> Margins:
    """Margins and closed-loop stability of a loop sampled on a frequency grid.

    Parameters
    ----------
    f_hz : array_like, or a python-control FRD / TransferFunction / StateSpace
        Strictly increasing frequencies (Hz, > 0).  A discrete loop's grid must reach its Nyquist
        frequency within 0.1 % (and not pass it).  A python-control object stands for both
        arguments (see :mod:`nestdesign.analysis.lti_input`: an LTI system is sampled on its own
        grid and also gives ``L_func``, ``rational``, ``discrete_fs_hz``, ``integrators`` and
        ``open_loop_rhp_poles`` unless they are given).
    L : array_like of complex
        Open loop on ``f_hz`` (measured or computed), finite and non-zero; ``None`` with a
        python-control object.
    L_func : callable, optional
        ``L_func(f_hz_array) -> complex array``: the same open loop as a model.  The grid is then
        densified where the Nyquist curve moves fast (:func:`nestdesign.grid.densify`),
        crossings are located by Brent's method and the extrema of ``|1+L|``, ``|T|`` and
        ``|S - 1/2|`` by bounded minimisation.  Defaults to ``rational.response`` when
        ``rational`` is of the loop's kind (continuous / discrete).
    ugf_hint_hz : float, optional
        Designate the gain crossover nearest to this frequency (in log f) as the UGF; otherwise
        the highest-frequency downward crossing.
    open_loop_rhp_poles : int, optional
        ``P``: open-loop poles in the RHP (outside the unit circle for a discrete loop).  Default:
        counted from ``rational``; without a model the count assumes 0 and the verdict says so
        (``open_loop_poles_known = False``).
    integrators : int or "auto"
        Open-loop poles at ``s = 0`` (``z = 1``).  ``"auto"`` counts them from the low-frequency
        slope of ``|L|`` (:func:`nestdesign.stability.detect_integrators`).
    discrete_fs_hz : float, optional
        Sample rate of a discrete loop: the Nyquist contour runs over ``[0, fs/2]``.
    rational : Zpk, DiscreteZpk or SampledLoopModel, optional
        Rational open-loop model (anything with ``zeros_z, poles_z, k, fs_hz`` is taken as a
        ``DiscreteZpk``).  Its closed-loop poles give a second stability verdict that must agree
        with the Nyquist count (:mod:`nestdesign.analysis.stability_verdict`); a continuous delay
        becomes a Padé approximant whose order keeps the phase error below 0.5 deg up to the
        highest grid frequency where ``|L| >= 0.3``.
    count_from_hz : float, optional
        Start the Nyquist count's grid this low (values from ``L_func``), so that open-loop
        roots below ``f_hz[0]`` are inside the contour; a model's own roots set it by default
        (1/30 of the lowest non-zero root).

    Returns
    -------
    Margins

    Raises
    ------
    AnalysisError
        Bad grid or response, a discrete grid that does not reach Nyquist, a ``DiscreteZpk`` for
        a continuous loop, or an open loop whose Nyquist curve passes through -1.

    Warns
    -----
    MarginWarning
        ``|L| > 0.1`` at the end of a continuous grid; a grid too coarse for a reliable
        encirclement count; a grid that does not start in the integrator region; integrators
        seen but not declared; model/grid stability disagreement.
    """
    given = open_loop_input(f_hz, L)
    f_hz, L = given.f_hz, given.L
    L_func = L_func if L_func is not None else given.L_func
    rational = rational if rational is not None else given.rational
    discrete_fs_hz = discrete_fs_hz if discrete_fs_hz is not None else given.discrete_fs_hz
    if given.integrators is not None and integrators == 0:
        integrators = given.integrators
    if given.open_loop_rhp_poles is not None and open_loop_rhp_poles is None:
        open_loop_rhp_poles = given.open_loop_rhp_poles
    rational = check_rational(rational, discrete_fs_hz)
    discrete = discrete_fs_hz is not None
    if L_func is None and isinstance(rational, DiscreteZpk if discrete else Zpk):
        L_func = rational.response
    f, h = validate_open_loop(f_hz, L, L_func, discrete_fs_hz)
    if open_loop_rhp_poles is not None:
        check_count("open_loop_rhp_poles", open_loop_rhp_poles)
    check_count("integrators", integrators, allow_auto=True)
    n_int = detect_integrators(f, h) if integrators == "auto" else int(integrators)
    P = None if open_loop_rhp_poles is None else int(open_loop_rhp_poles)
    lp = GridLoop(*(densify(L_func, f, h) if L_func is not None else (f, h)), L_func)

    crossings, pms = gain_crossovers(lp)
    ugf = designate_ugf(crossings, ugf_hint_hz)
    pm = pms[[c[0] for c in crossings].index(ugf)] if ugf is not None else None
    fpcs, gms = phase_crossovers(lp, float(discrete_fs_hz) / 2.0 if discrete else None)
    (f_mm, mm), (f_t, tpk), dmax = loop_peaks(lp)
    if mm <= 1e-12:
        raise AnalysisError(
            f"min |1 + L| = {mm:.3g} at {f_mm:.6g} Hz: the Nyquist curve passes through -1"
        )

    v = stability_verdict(lp.f, lp.h, L_func=L_func, n_int=n_int, P=P, discrete=discrete,
                          rational=rational, count_from_hz=count_from_hz)
    stable = v.stable
    for msg in v.notes:
        warnings.warn(msg, MarginWarning, stacklevel=2)

    alpha = 1.0 / dmax if stable else 0.0
    dgm, dpm = disk_margin_ranges(alpha)
    dm: float | None
    if not crossings:
        dm = math.inf
    elif not stable:
        dm = None
    else:
        dm = min((math.radians(p) % TWO_PI) / (TWO_PI * fc) for (fc, _), p in zip(crossings, pms, strict=True))

    return Margins(
        ugf_hz=ugf,
        crossovers_hz=tuple(c[0] for c in crossings),
        phase_margin_deg=pm,
        phase_margins_deg=tuple(pms),
        gain_margin_db=float(min(gms, key=abs)) if gms else math.inf,
        gain_margins_db=tuple(gms),
        phase_crossovers_hz=tuple(float(x) for x in fpcs),
        delay_margin_s=dm,
        modulus_margin=float(mm),
        modulus_margin_hz=float(f_mm),
        s_peak_db=float(-mag_to_db(mm)),
        s_peak_hz=float(f_mm),
        t_peak_db=float(mag_to_db(tpk)),
        t_peak_hz=float(f_t),
        disk_margin=float(alpha),
        disk_gain_margin_db=dgm,
        disk_phase_margin_deg=float(dpm),
        stable=bool(stable),
        stability_method=v.method,
        encirclements=v.encirclements,
        closed_loop_poles=v.closed_loop_poles,
        f_min_hz=float(f[0]),
        f_max_hz=float(f[-1]),
        integrators=n_int,
        open_loop_rhp_poles=v.open_loop_rhp_poles,
        open_loop_poles_known=v.open_loop_poles_known,
        stability_detail=v.detail,
    )
