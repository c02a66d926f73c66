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

Stability (Nyquist criterion on the grid).  The contour is ``s = j omega``, ``omega`` from 0+ to
the grid end (continuous) or ``z = exp(j omega T)``, ``omega`` in ``[0, pi/T]`` (discrete), mirrored
for negative frequencies.  ``integrators`` open-loop poles at ``s = 0`` (``z = 1``) are indented
on the right; the indentation maps to a clockwise arc of infinite radius that turns by about
``integrators * 180`` degrees, chosen exactly so that it joins the mirrored curve to the first grid
point.  Below the first grid point the loop is assumed to follow its low-frequency asymptote; for a
continuous loop ``|L|`` is assumed small beyond the grid end (MarginWarning when ``|L| > 0.1``
there).  The winding of ``1 + L`` around 0 along this closed polyline gives the net
counter-clockwise encirclements ``N_ccw`` of -1; the number of unstable closed-loop poles is
``Z = N_cw + P = P - N_ccw`` with ``P = open_loop_rhp_poles``; stable iff ``Z == 0``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import AnalysisError, MarginWarning
from .grid import ResponseFunc, check_grid, densify, refine_crossings, refine_extrema
from .units import TWO_PI, mag_to_db, rad_to_deg, wrap_deg
from .zpk import Zpk, pair_conjugates

__all__ = [
    "Margins",
    "compute_margins",
    "sensitivity",
    "complementary",
    "nyquist_encirclements",
    "nyquist_contour",
    "detect_integrators",
    "closed_loop_poles",
    "pade_zpk",
    "pade_order_for",
    "disk_margin_ranges",
]

#: JSON keys of :meth:`Margins.to_dict`, in order
MARGIN_KEYS = (
    "ugf_hz", "crossovers_hz", "phase_margin_deg", "phase_margins_deg", "gain_margin_db",
    "gain_margins_db", "phase_crossovers_hz", "delay_margin_s", "modulus_margin",
    "modulus_margin_hz", "s_peak_db", "s_peak_hz", "t_peak_db", "t_peak_hz", "disk_margin",
    "disk_gain_margin_db", "disk_phase_margin_deg", "stable", "stability_method",
    "encirclements", "f_min_hz", "f_max_hz",
)

#: |L| at the end of a continuous grid above which the "L small beyond the grid" assumption warns
END_GAIN_WARN = 0.1
#: relative tolerance on "the discrete grid reaches Nyquist"
NYQUIST_RTOL = 1e-3
#: Padé phase error allowed at omega_max * delay (degrees)
PADE_PHASE_TOL_DEG = 0.5
PADE_MAX_ORDER = 20


def _json_float(x: float | None) -> float | None:
    """None for None, inf and NaN; a plain float otherwise."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


@dataclass(frozen=True)
class Margins:
    """Margins and stability verdict of one SISO loop (see the module docstring for definitions).

    All frequencies in Hz.  ``None`` means "not applicable / not computable" (no crossover, no
    verdict); ``inf`` means "unbounded" (no phase crossover, no gain crossover).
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

    def to_dict(self) -> dict:
        """JSON-safe dict with exactly the keys of ``MARGIN_KEYS``.

        Infinite or undefined numbers (no phase crossover -> ``gain_margin_db``; no crossover ->
        ``delay_margin_s``; ``disk_gain_margin_db`` ends once ``disk_margin >= 2``) become
        ``null``: JSON has neither ``inf`` nor ``NaN``.  ``closed_loop_poles`` is not included.
        """
        out: dict = {}
        for key in MARGIN_KEYS:
            v = getattr(self, key)
            if isinstance(v, tuple):
                out[key] = [_json_float(x) for x in v]
            elif isinstance(v, bool) or v is None or isinstance(v, str):
                out[key] = v
            elif isinstance(v, (int, np.integer)) and not isinstance(v, float):
                out[key] = int(v)
            else:
                out[key] = _json_float(v)
        return out


def sensitivity(L: ArrayLike) -> NDArray[np.complex128]:
    """Sensitivity ``S = 1 / (1 + L)`` (negative feedback)."""
    return 1.0 / (1.0 + np.asarray(L, dtype=complex))


def complementary(L: ArrayLike) -> NDArray[np.complex128]:
    """Complementary sensitivity ``T = L / (1 + L)`` (negative feedback)."""
    h = np.asarray(L, dtype=complex)
    return h / (1.0 + h)


def disk_margin_ranges(alpha: float) -> tuple[tuple[float, float], float]:
    """Disk gain margin (dB, low/high) and disk phase margin (deg) of a balanced disk margin.

    ``alpha`` is the balanced disk margin; the gain range is ``(2 -+ alpha)/(2 +- alpha)``, and
    ``(-inf, inf)`` once ``alpha >= 2``; the phase margin is ``2 atan(alpha/2)``.
    """
    a = float(alpha)
    if a >= 2.0:
        gm = (-math.inf, math.inf)
    else:
        hi = 20.0 * math.log10((2.0 + a) / (2.0 - a))
        gm = (-hi, hi)
    return gm, math.degrees(2.0 * math.atan(a / 2.0))


def _winding(L_contour: ArrayLike) -> tuple[float, float]:
    """Winding number (ccw) of ``1 + L`` around 0 along a closed polyline and its largest step."""
    g = 1.0 + np.asarray(L_contour, dtype=complex)
    if g.size < 2:
        raise AnalysisError("nyquist contour: need at least 2 points")
    if np.any(g == 0):
        i = int(np.flatnonzero(g == 0)[0])
        raise AnalysisError(f"nyquist contour passes through -1 at point {i}: the loop is marginally stable")
    g = np.append(g, g[0])
    steps = np.angle(g[1:] / g[:-1])
    return float(np.sum(steps) / TWO_PI), float(np.max(np.abs(steps)))


def nyquist_encirclements(L_contour: ArrayLike) -> int:
    """Net counter-clockwise encirclements of -1 by a closed Nyquist polyline.

    Parameters
    ----------
    L_contour : array_like of complex
        Open-loop values along the closed contour, in order (the last point joins the first).
        Consecutive points must be close enough that ``1 + L`` turns by less than 180 degrees
        between them (see :func:`nyquist_contour`).

    Returns
    -------
    int
        ``N_ccw``; for a clockwise (standard) Nyquist contour the closed loop has
        ``P - N_ccw`` unstable poles.
    """
    w, _ = _winding(L_contour)
    return int(round(w))


def detect_integrators(f_hz: ArrayLike, L: ArrayLike, *, span: float = 1.5) -> int:
    """Count pure integrators from the low-frequency slope of ``|L|``.

    The slope of ``ln|L|`` against ``ln f`` is fitted over the grid points below
    ``span * f_hz[0]`` (at least three points); the count is ``max(0, round(-slope))``.  A lag
    pole below the grid start looks like an integrator on the grid; for the Nyquist count that is
    the same thing (both turn the curve clockwise at large radius).
    """
    f = np.asarray(f_hz, dtype=float)
    h = np.abs(np.asarray(L, dtype=complex))
    m = max(3, int(np.sum(f <= span * f[0])))
    m = min(m, f.size)
    slope = np.polyfit(np.log(f[:m]), np.log(h[:m]), 1)[0]
    return max(0, int(round(-slope)))


def nyquist_contour(
    f_hz: ArrayLike, L: ArrayLike, *, integrators: int = 0, discrete: bool = False
) -> tuple[NDArray[np.complex128], float]:
    """Closed polyline of ``L`` along the full (clockwise) Nyquist contour built from a half grid.

    Order: mirrored curve (``-omega_max`` up to ``-omega_min``), the indentation arc (or the
    straight join ``conj(L0) -> L0`` without integrators), the grid curve, and the closure at high
    frequency (through 0 for a continuous loop, straight across the real axis at Nyquist for a
    discrete one).

    Returns
    -------
    (contour, arc_mismatch_deg)
        ``arc_mismatch_deg`` is how far the arc's turn departs from ``integrators * 180`` deg;
        more than 90 means the grid does not start in the integrator-dominated region.
    """
    h = np.asarray(L, dtype=complex)
    L0 = h[0]
    parts = [np.conj(h[::-1])]
    mismatch = 0.0
    if integrators > 0:
        a0 = float(np.angle(L0))
        target = -integrators * math.pi
        m = round((target - 2.0 * a0) / TWO_PI)
        turn = 2.0 * a0 + TWO_PI * m
        mismatch = abs(math.degrees(turn - target))
        R = max(abs(L0), 1.0) * 1e6
        n = int(np.ceil(abs(turn) / 0.05)) + 2
        theta = -a0 + np.linspace(0.0, turn, n)
        parts.append(R * np.exp(1j * theta))
    parts.append(h)
    if not discrete:
        parts.append(np.array([0.0 + 0.0j]))
    return np.concatenate(parts), mismatch


def pade_order_for(delay_s: float, omega_max_rad_s: float, *, tol_deg: float = PADE_PHASE_TOL_DEG) -> int:
    """Smallest Padé order whose phase error at ``omega_max`` is below ``tol_deg`` (capped at 20).

    The [n/n] Padé approximant of ``exp(-s tau)`` is all-pass, so only its phase errs; the error
    grows with ``x = omega_max * tau`` and is evaluated directly (about 0.5 deg needs n ~ x/2 + 2).
    """
    x = float(omega_max_rad_s) * float(delay_s)
    if x <= 0:
        return 0
    for n in range(1, PADE_MAX_ORDER + 1):
        z = pade_zpk(1.0, n)
        ph = np.angle(z.response(np.array([x / TWO_PI]))[0] * np.exp(1j * x))
        if abs(math.degrees(ph)) < tol_deg:
            return n
    return PADE_MAX_ORDER


def pade_zpk(delay_s: float, order: int) -> Zpk:
    """[n/n] Padé approximant of ``exp(-s delay_s)`` as a Zpk (poles in the LHP, mirrored zeros).

    The denominator is ``sum_k (2n-k)! n! / ((2n)! k! (n-k)!) (s tau)^k``; its roots are computed
    in the scale-free variable ``x = s tau`` (order <= 20 keeps them accurate) and scaled by
    ``1/tau``.
    """
    n = int(order)
    tau = float(delay_s)
    if n <= 0 or tau <= 0:
        return Zpk()
    c = [
        math.factorial(2 * n - k) * math.factorial(n) / (math.factorial(2 * n) * math.factorial(k) * math.factorial(n - k))
        for k in range(n + 1)
    ]
    r = np.roots(c[::-1])
    return Zpk(zeros=-r / tau, poles=r / tau, k=(-1.0) ** n)


def _pair_sections(zeros: NDArray[np.complex128], poles: NDArray[np.complex128]) -> list[tuple[complex | None, complex]]:
    """Pair each zero with the nearest unused pole (greedy); leftover poles stand alone."""
    left = list(poles)
    pairs: list[tuple[complex | None, complex]] = []
    for z in sorted(zeros, key=abs):
        j = int(np.argmin([abs(p - z) for p in left]))
        pairs.append((z, left.pop(j)))
    pairs.extend((None, p) for p in left)
    return pairs


def _cascade_ss(zeros, poles, k: float):
    """Complex state-space realisation of a proper zpk as a cascade of first-order sections.

    Section ``(s - z)/(s - p) = 1 + (p - z)/(s - p)`` or ``1/(s - p)``; no polynomial is expanded.
    """
    z = np.asarray(zeros, dtype=complex)
    p = np.asarray(poles, dtype=complex)
    if z.size > p.size:
        raise AnalysisError(f"open loop is improper ({z.size} zeros > {p.size} poles): no state-space realisation")
    A = np.zeros((0, 0), complex)
    B = np.zeros((0, 1), complex)
    C = np.zeros((1, 0), complex)
    D = 1.0 + 0j
    for zi, pi in _pair_sections(z, p):
        c, d = (pi - zi, 1.0) if zi is not None else (1.0, 0.0)
        m = A.shape[0]
        An = np.zeros((m + 1, m + 1), complex)
        An[:m, :m] = A
        An[m, :m] = C[0]
        An[m, m] = pi
        A = An
        B = np.vstack([B, [[D]]])
        C = np.hstack([d * C, [[c]]])
        D = d * D
    return A, B, k * C, k * D


def closed_loop_poles(
    model: Zpk, *, omega_max_rad_s: float | None = None, pade_order: int | None = None
) -> tuple[NDArray[np.complex128], int]:
    """Poles of ``1 / (1 + L)`` for a continuous zpk open loop, its delay as a Padé approximant.

    Parameters
    ----------
    model : Zpk
        Open loop (proper).
    omega_max_rad_s : float, optional
        Highest frequency at which the delay's phase matters (where ``|L|`` is still of order 1);
        sets the Padé order via :func:`pade_order_for`.  Default: 10x the largest root magnitude.
    pade_order : int, optional
        Overrides the automatic choice.

    Returns
    -------
    (poles_rad_s, pade_order)
    """
    order = 0
    zeros, poles, k = model.zeros, model.poles, model.k
    if model.delay_s > 0:
        if pade_order is None:
            if omega_max_rad_s is None:
                roots = np.concatenate([zeros, poles])
                omega_max_rad_s = 10.0 * float(np.max(np.abs(roots))) if roots.size else 1.0 / model.delay_s
            order = pade_order_for(model.delay_s, omega_max_rad_s)
        else:
            order = int(pade_order)
        pz = pade_zpk(model.delay_s, order)
        zeros, poles, k = np.concatenate([zeros, pz.zeros]), np.concatenate([poles, pz.poles]), k * pz.k
    if poles.size == 0:
        return np.zeros(0, complex), order
    A, B, C, D = _cascade_ss(zeros, poles, k)
    if abs(1.0 + D) < 1e-14:
        raise AnalysisError(f"closed loop is ill-posed: 1 + L(inf) = {1 + D:.3g}")
    Acl = A - (B @ C) / (1.0 + D)
    ev = np.linalg.eigvals(Acl)
    try:
        ev = pair_conjugates(ev, tol=1e-8)
    except ValueError:  # pragma: no cover - a pair split beyond 1e-6: report raw eigenvalues
        pass
    return ev[np.lexsort((ev.imag, -ev.real))], order


def _interp_L(f: NDArray[np.float64], h: NDArray[np.complex128], fq: float) -> complex:
    """Interpolate L at fq: ln|L| and unwrapped phase, linear in ln f."""
    u = np.log(f)
    mag = np.interp(np.log(fq), u, np.log(np.abs(h)))
    ph = np.interp(np.log(fq), u, np.unwrap(np.angle(h)))
    return complex(np.exp(mag + 1j * ph))


def _validate(f_hz, L, discrete_fs_hz, integrators, open_loop_rhp_poles):
    f = check_grid(f_hz)
    h = np.asarray(L, dtype=complex)
    if h.shape != f.shape:
        raise AnalysisError(f"L: shape {h.shape} does not match f_hz shape {f.shape}")
    bad = np.flatnonzero(~np.isfinite(h) | (h == 0))
    if bad.size:
        i = int(bad[0])
        raise AnalysisError(f"L[{i}] = {complex(h[i])!r} at {f[i]:.6g} Hz: expected a finite, non-zero response")
    if discrete_fs_hz is not None:
        fs = float(discrete_fs_hz)
        if not (math.isfinite(fs) and fs > 0):
            raise AnalysisError(f"discrete_fs_hz = {discrete_fs_hz!r}: expected a sample rate > 0 Hz")
        nyq = fs / 2.0
        if f[-1] > nyq * (1 + 1e-9):
            raise AnalysisError(f"f_hz[-1] = {f[-1]:.9g} Hz exceeds the Nyquist frequency {nyq:.9g} Hz of fs = {fs:.9g} Hz")
        if f[-1] < nyq * (1 - NYQUIST_RTOL):
            raise AnalysisError(
                f"f_hz[-1] = {f[-1]:.9g} Hz: a discrete loop's grid must reach Nyquist ({nyq:.9g} Hz) "
                f"within {NYQUIST_RTOL:g} (use loop_grid(..., nyquist_hz=fs/2))"
            )
    if not (isinstance(open_loop_rhp_poles, (int, np.integer)) and open_loop_rhp_poles >= 0):
        raise AnalysisError(f"open_loop_rhp_poles = {open_loop_rhp_poles!r}: expected an integer >= 0")
    if integrators != "auto" and not (isinstance(integrators, (int, np.integer)) and integrators >= 0):
        raise AnalysisError(f"integrators = {integrators!r}: expected an integer >= 0 or 'auto'")
    return f, h


def _at_nyquist(L_func: ResponseFunc | None, nyq: float, L_end: complex) -> complex:
    """L at exactly Nyquist from the model when it is finite there, else the last grid value."""
    if L_func is not None:
        with np.errstate(all="ignore"):
            v = complex(np.ravel(np.asarray(L_func(np.array([nyq])), dtype=complex))[0])
        if np.isfinite(v) and v != 0:
            return v
    return complex(L_end)


def _direction(f: NDArray[np.float64], v: NDArray[np.float64], fc: float) -> int:
    """+1 if ``v`` rises through the crossing at ``fc``, -1 if it falls (from the grid neighbours)."""
    i0 = max(int(np.searchsorted(f, fc, side="left")) - 1, 0)
    i1 = min(int(np.searchsorted(f, fc, side="right")), f.size - 1)
    return 1 if v[i1] > v[i0] else -1


def _designate(crossings: list[tuple[float, int]], hint: float | None) -> float | None:
    if not crossings:
        return None
    if hint is not None:
        return min(crossings, key=lambda c: abs(math.log(c[0] / hint)))[0]
    down = [fc for fc, d in crossings if d < 0]
    return max(down) if down else max(fc for fc, _ in crossings)


def compute_margins(
    f_hz: ArrayLike,
    L: ArrayLike,
    *,
    L_func: ResponseFunc | None = None,
    ugf_hint_hz: float | None = None,
    open_loop_rhp_poles: int = 0,
    integrators: int | str = 0,
    discrete_fs_hz: float | None = None,
    rational: Zpk | None = None,
) -> Margins:
    """Margins and closed-loop stability of a loop sampled on a frequency grid.

    Parameters
    ----------
    f_hz : array_like
        Strictly increasing frequencies (Hz, > 0).  A discrete loop's grid must reach its Nyquist
        frequency (within 0.1 %).
    L : array_like of complex
        Open loop on ``f_hz`` (measured or computed).
    L_func : callable, optional
        ``L_func(f_hz_array) -> complex array``: the same open loop as a model.  The grid is then
        densified where the Nyquist curve moves fast, crossings are located by Brent's method and
        extrema of ``|1+L|``, ``|T|``, ``|S - 1/2|`` by bounded minimisation.  Defaults to
        ``rational.response`` when ``rational`` is given.
    ugf_hint_hz : float, optional
        Designate the gain crossover nearest to this frequency (in log f) as the UGF; otherwise the
        highest-frequency downward crossing.
    open_loop_rhp_poles : int
        ``P``: open-loop poles in the RHP (outside the unit circle for a discrete loop); 0 for a
        measured stable plant.
    integrators : int or "auto"
        Open-loop poles at ``s = 0`` (``z = 1``).  ``"auto"`` counts them from the low-frequency
        slope of ``|L|`` (:func:`detect_integrators`).
    discrete_fs_hz : float, optional
        Sample rate of a discrete loop: the Nyquist contour runs over ``[0, fs/2]``.
    rational : Zpk, optional
        Continuous open-loop model (with delay).  Its closed-loop poles (delay as Padé, order from
        the highest frequency where ``|L| >= 0.3``) give a second stability verdict; the pole
        verdict is reported and a MarginWarning is issued when it disagrees with the grid.

    Returns
    -------
    Margins

    Raises
    ------
    AnalysisError
        Bad grid or response, a discrete grid that does not reach Nyquist, a rational model for a
        discrete loop, or an open loop whose Nyquist curve passes through -1.

    Warns
    -----
    MarginWarning
        ``|L| > 0.1`` at the end of a continuous grid; a grid too coarse for a reliable
        encirclement count; a grid that does not start in the integrator region; model/grid
        stability disagreement.
    """
    f, h = _validate(f_hz, L, discrete_fs_hz, integrators, open_loop_rhp_poles)
    discrete = discrete_fs_hz is not None
    if rational is not None:
        if not isinstance(rational, Zpk):
            raise AnalysisError(f"rational: expected a nestdesign.zpk.Zpk, got {type(rational).__name__}")
        if discrete:
            raise AnalysisError("rational: a continuous Zpk cannot certify a discrete loop (discrete_fs_hz given)")
        if L_func is None:
            L_func = rational.response
    n_int = detect_integrators(f, h) if integrators == "auto" else int(integrators)
    P = int(open_loop_rhp_poles)
    f_span = (float(f[0]), float(f[-1]))

    def L1(fq: float) -> complex:
        return complex(np.ravel(np.asarray(L_func(np.array([fq])), dtype=complex))[0])

    if L_func is not None:
        fw, hw = densify(L_func, f, h)
    else:
        fw, hw = f, h
    eval_L = L1 if L_func is not None else (lambda fq: _interp_L(fw, hw, fq))

    # gain crossovers
    logmag = np.log(np.abs(hw))
    gfun = (lambda fq: math.log(abs(L1(fq)))) if L_func is not None else None
    fcs = refine_crossings(gfun, fw, logmag)
    crossings = [(float(fc), _direction(fw, logmag, fc)) for fc in fcs]
    Lc = [eval_L(fc) for fc, _ in crossings]
    pms = [float(wrap_deg(math.degrees(np.angle(x)) + 180.0)) for x in Lc]
    ugf = _designate(crossings, ugf_hint_hz)
    pm = pms[[c[0] for c in crossings].index(ugf)] if ugf is not None else None

    # phase crossovers
    sfun = (lambda fq: (lambda x: x.imag / abs(x))(L1(fq))) if L_func is not None else None
    fpcs = list(refine_crossings(sfun, fw, hw.imag / np.abs(hw), accept=lambda fq: eval_L(fq).real < 0))
    if discrete:
        # the discrete contour crosses the real axis at Nyquist (L real there)
        nyq = float(discrete_fs_hz) / 2.0
        Ln = _at_nyquist(L_func, nyq, hw[-1])
        if Ln.real < 0 and not any(abs(fp - nyq) <= 1e-9 * nyq for fp in fpcs):
            fpcs.append(nyq)
    gms = [float(-mag_to_db(abs(eval_L(fp) if fp < fw[-1] else _at_nyquist(L_func, fp, hw[-1])))) for fp in fpcs]
    gm = min(gms, key=abs) if gms else math.inf

    # extrema of |1+L|, |T| and |S - 1/2|
    def on_model(g: Callable[[complex], float]):
        return (lambda fq: g(L1(fq))) if L_func is not None else None

    mfun = lambda x: abs(1.0 + x)  # noqa: E731
    f_mm, mm = refine_extrema(on_model(mfun), fw, np.abs(1.0 + hw), kind="min")
    tfun = lambda x: abs(x / (1.0 + x))  # noqa: E731
    f_t, tpk = refine_extrema(on_model(tfun), fw, np.abs(complementary(hw)), kind="max")
    dfun = lambda x: abs(1.0 / (1.0 + x) - 0.5)  # noqa: E731
    _, dmax = refine_extrema(on_model(dfun), fw, np.abs(sensitivity(hw) - 0.5), kind="max")

    # Nyquist count on the grid
    if not discrete and abs(hw[-1]) > END_GAIN_WARN:
        warnings.warn(
            f"|L| = {abs(hw[-1]):.3g} at the grid end {fw[-1]:.6g} Hz (> {END_GAIN_WARN}): the Nyquist count "
            "assumes |L| << 1 beyond the grid", MarginWarning, stacklevel=2,
        )
    if n_int == 0 and abs(hw[0]) > 1 and detect_integrators(fw, hw) > 0:
        warnings.warn(
            f"L = {abs(hw[0]):.3g} at {math.degrees(np.angle(hw[0])):.1f} deg at the grid start {fw[0]:.6g} Hz "
            "looks like integrators or low-frequency poles: pass integrators=N or 'auto'",
            MarginWarning, stacklevel=2,
        )
    contour, mismatch = nyquist_contour(fw, hw, integrators=n_int, discrete=discrete)
    if mismatch > 90.0:
        warnings.warn(
            f"the grid start {fw[0]:.6g} Hz is not integrator-dominated (phase off the {n_int}-integrator "
            f"asymptote by {mismatch - 0:.0f} deg): encirclement count unreliable", MarginWarning, stacklevel=2,
        )
    if mm <= 1e-12:
        raise AnalysisError(f"min |1 + L| = {mm:.3g} at {f_mm:.6g} Hz: the Nyquist curve passes through -1")
    wind, max_step = _winding(contour)
    if max_step > 0.75 * math.pi:
        warnings.warn(
            f"1 + L turns by {math.degrees(max_step):.0f} deg between two grid points: the grid is too coarse "
            "near -1 for a reliable encirclement count", MarginWarning, stacklevel=2,
        )
    n_ccw = int(round(wind))
    stable_grid = (P - n_ccw) == 0
    stable, method, poles = stable_grid, "nyquist-grid", None

    if rational is not None:
        above = fw[np.abs(hw) >= 0.3]
        w_max = TWO_PI * float(above[-1] if above.size else fw[0])
        cl, order = closed_loop_poles(rational, omega_max_rad_s=w_max)
        if order >= PADE_MAX_ORDER:
            warnings.warn(
                f"delay {rational.delay_s:.3g} s at {w_max / TWO_PI:.3g} Hz needs a Padé order above "
                f"{PADE_MAX_ORDER}: closed-loop poles approximate", MarginWarning, stacklevel=2,
            )
        poles = tuple(complex(x) for x in cl)
        scale = max(1.0, float(np.max(np.abs(cl)))) if cl.size else 1.0
        stable_poles = bool(np.all(cl.real < -1e-12 * scale))
        if stable_poles != stable_grid:
            n_rhp = int(np.sum(cl.real >= -1e-12 * scale))
            warnings.warn(
                f"stability verdicts disagree: Nyquist grid says {'stable' if stable_grid else 'unstable'} "
                f"({n_ccw} ccw encirclements, P = {P}), the model's closed-loop poles say "
                f"{'stable' if stable_poles else f'unstable ({n_rhp} poles with Re >= 0)'}; reporting the poles",
                MarginWarning, stacklevel=2,
            )
        stable, method = stable_poles, "both"

    alpha = 0.0 if not stable else 1.0 / dmax
    dgm, dpm = disk_margin_ranges(alpha)
    if not crossings:
        dm: float | None = math.inf
    elif not stable:
        dm = None
    else:
        dm = min((math.radians(p) % TWO_PI) / (TWO_PI * fc) for (fc, _), p in zip(crossings, pms))

    return Margins(
        ugf_hz=ugf,
        crossovers_hz=tuple(c[0] for c in crossings),
        phase_margin_deg=pm,
        phase_margins_deg=tuple(pms),
        gain_margin_db=float(gm),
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
        stability_method=method,
        encirclements=n_ccw,
        closed_loop_poles=poles,
        f_min_hz=f_span[0],
        f_max_hz=f_span[1],
        integrators=n_int,
        open_loop_rhp_poles=P,
    )
