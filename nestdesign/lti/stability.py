"""Closed-loop stability of a SISO negative-feedback loop: Nyquist count on a grid, model poles.

Nyquist criterion on a half grid
    The contour is ``s = j omega`` (continuous) or ``z = exp(j omega T)`` (discrete), ``omega``
    from 0+ to the grid end, mirrored for negative frequencies.  ``integrators`` open-loop poles
    at ``s = 0`` (``z = 1``) are indented on the right; the indentation maps to a clockwise arc of
    infinite radius turning by about ``integrators * 180`` degrees, chosen exactly so that it
    joins the mirrored curve to the first grid point (below the first grid point the loop is
    assumed to follow its low-frequency asymptote).  A continuous curve is closed through
    ``L = 0`` (``|L|`` assumed small beyond the grid); a discrete one straight across the real
    axis at Nyquist.  The winding of ``1 + L`` around 0 along this closed polyline is the net
    number of counter-clockwise encirclements ``N_ccw`` of -1, and the closed loop has
    ``Z = N_cw + P = P - N_ccw`` unstable poles, ``P`` the open-loop poles in the RHP (outside the
    unit circle).

Closed-loop poles of a rational model
    A proper zpk open loop is realised as a cascade of first-order complex sections (no
    polynomial is expanded) and the poles are the eigenvalues of ``A - B C / (1 + D)``.  A
    continuous delay enters as a [n/n] Padé approximant whose order is the smallest that keeps the
    phase error below 0.5 degree at ``omega_max * delay`` (``omega_max``: the highest frequency
    where ``|L|`` is still of order one); a discrete delay of ``d`` samples is exact (``d`` poles at
    ``z = 0``).
"""

from __future__ import annotations

import contextlib
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.errors import AnalysisError
from nestdesign.lti.discrete import DiscreteController
from nestdesign.lti.zpk import Zpk, pair_conjugates
from nestdesign.units import TWO_PI

__all__ = [
    "DiscreteZpk",
    "nyquist_encirclements",
    "nyquist_contour",
    "winding",
    "detect_integrators",
    "closed_loop_poles",
    "polish_feedback_roots",
    "pade_zpk",
    "pade_order_for",
    "PADE_MAX_ORDER",
]

#: Padé phase error allowed at omega_max * delay (degrees)
PADE_PHASE_TOL_DEG = 0.5
#: highest Padé order used (the polynomial roots stay accurate up to here)
PADE_MAX_ORDER = 20


#: former name of :class:`~nestdesign.lti.discrete.DiscreteController` (one discrete type now)
DiscreteZpk = DiscreteController


def winding(L_contour: ArrayLike) -> tuple[float, float]:
    """Winding number (ccw) of ``1 + L`` around 0 along a closed polyline; its largest step (rad).

    Raises
    ------
    AnalysisError
        If the polyline passes through -1.
    """
    g = 1.0 + np.asarray(L_contour, dtype=complex)
    if g.size < 2:
        raise AnalysisError("nyquist contour: need at least 2 points")
    if np.any(g == 0):
        i = int(np.flatnonzero(g == 0)[0])
        raise AnalysisError(
            f"nyquist contour passes through -1 at point {i}: the loop is marginally stable"
        )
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
        ``N_ccw``; for the standard (clockwise) Nyquist contour the closed loop has
        ``P - N_ccw`` unstable poles.
    """
    w, _ = winding(L_contour)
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
    m = min(max(3, int(np.sum(f <= span * f[0]))), f.size)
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
    parts = [np.conj(h[::-1])]
    mismatch = 0.0
    if integrators > 0:
        a0 = float(np.angle(h[0]))
        target = -integrators * math.pi
        turn = 2.0 * a0 + TWO_PI * round((target - 2.0 * a0) / TWO_PI)
        mismatch = abs(math.degrees(turn - target))
        radius = max(abs(h[0]), 1.0) * 1e6
        theta = -a0 + np.linspace(0.0, turn, int(np.ceil(abs(turn) / 0.05)) + 2)
        parts.append(radius * np.exp(1j * theta))
    parts.append(h)
    if not discrete:
        parts.append(np.zeros(1, complex))
    return np.concatenate(parts), mismatch


def pade_zpk(delay_s: float, order: int) -> Zpk:
    """[n/n] Padé approximant of ``exp(-s delay_s)`` as a Zpk (LHP poles, mirrored RHP zeros).

    The denominator is ``sum_k (2n-k)! n! / ((2n)! k! (n-k)!) (s tau)^k``; its roots are computed
    in the scale-free variable ``x = s tau`` (order <= 20 keeps them accurate) and scaled by
    ``1/tau``.
    """
    n = int(order)
    tau = float(delay_s)
    if n <= 0 or tau <= 0:
        return Zpk()
    fac = math.factorial
    c = [fac(2 * n - k) * fac(n) / (fac(2 * n) * fac(k) * fac(n - k)) for k in range(n + 1)]
    r = np.roots(c[::-1])
    return Zpk(zeros=-r / tau, poles=r / tau, k=(-1.0) ** n)


def pade_order_for(
    delay_s: float, omega_max_rad_s: float, *, tol_deg: float = PADE_PHASE_TOL_DEG
) -> int:
    """Smallest Padé order whose phase error at ``omega_max`` is below ``tol_deg`` (capped at 20).

    The [n/n] Padé approximant of ``exp(-s tau)`` is all-pass, so only its phase errs; the error
    grows with ``x = omega_max * tau`` and is evaluated directly (0.5 deg needs n ~ x/2 + 2).
    """
    x = float(omega_max_rad_s) * float(delay_s)
    if x <= 0:
        return 0
    for n in range(1, PADE_MAX_ORDER + 1):
        h = pade_zpk(1.0, n).response(np.array([x / TWO_PI]))[0]
        if abs(math.degrees(np.angle(h * np.exp(1j * x)))) < tol_deg:
            return n
    return PADE_MAX_ORDER


def _pair_sections(zeros: NDArray, poles: NDArray) -> list[tuple[complex | None, complex]]:
    """Pair each zero with the nearest unused pole (greedy); leftover poles stand alone."""
    left = list(poles)
    pairs: list[tuple[complex | None, complex]] = []
    for z in sorted(zeros, key=abs):
        j = int(np.argmin([abs(p - z) for p in left]))
        pairs.append((z, left.pop(j)))
    pairs.extend((None, p) for p in left)
    return pairs


def _cascade_ss(zeros: ArrayLike, poles: ArrayLike, k: float):
    """Complex state-space realisation of a proper zpk as a cascade of first-order sections.

    Section ``(x - z)/(x - p) = 1 + (p - z)/(x - p)`` or ``1/(x - p)``; valid in ``s`` or ``z``.
    """
    z = np.asarray(zeros, dtype=complex)
    p = np.asarray(poles, dtype=complex)
    if z.size > p.size:
        raise AnalysisError(
            f"open loop is improper ({z.size} zeros > {p.size} poles): no state-space realisation"
        )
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
        A, B, C, D = An, np.vstack([B, [[D]]]), np.hstack([d * C, [[c]]]), d * D
    return A, B, k * C, k * D


def _feedback_eigs(zeros: ArrayLike, poles: ArrayLike, k: float) -> NDArray[np.complex128]:
    """Eigenvalues of the unity negative-feedback loop around a proper zpk."""
    if np.size(poles) == 0:
        return np.zeros(0, complex)
    A, B, C, D = _cascade_ss(zeros, poles, k)
    if abs(1.0 + D) < 1e-14:
        raise AnalysisError(f"closed loop is ill-posed: 1 + L(inf) = {1 + D:.3g}")
    ev = np.linalg.eigvals(A - (B @ C) / (1.0 + D))
    with contextlib.suppress(ValueError):  # a pair split beyond 1e-6: report raw eigenvalues
        ev = pair_conjugates(ev, tol=1e-8)
    return ev


def polish_feedback_roots(roots: ArrayLike, zeros: ArrayLike, poles: ArrayLike, k: float,
                          iters: int = 4) -> NDArray[np.complex128]:
    """Newton-polish roots of ``prod(x - poles) + k prod(x - zeros)`` (the closed-loop poles of
    ``k prod(x - zeros) / prod(x - poles)`` under unity negative feedback).

    The characteristic function and its derivative are evaluated in factored form, so a root that
    eigenvalues locate to ~1e-7 only (e.g. next to an integrator at ``z = 1``, where ``|L|`` is
    large) is refined to rounding level.  A step is kept only when it makes ``|c(x)|`` smaller, so
    multiple and clustered roots are never made worse.

    Parameters
    ----------
    roots : array_like of complex
        Approximate roots (e.g. from :func:`closed_loop_poles`).
    zeros, poles : array_like of complex
        The open loop's zeros and poles (delay samples as poles at 0).
    k : float
        The open loop's gain.
    iters : int
        Newton steps at most.

    Returns
    -------
    ndarray of complex
        The polished roots, in the order given.
    """
    r = np.array(roots, dtype=complex)
    z = np.asarray(zeros, dtype=complex)
    p = np.asarray(poles, dtype=complex)

    def char(x: NDArray) -> tuple[NDArray, NDArray]:
        d = np.prod(x[:, None] - p[None, :], axis=1)
        n = k * np.prod(x[:, None] - z[None, :], axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            dc = d * np.sum(1.0 / (x[:, None] - p[None, :]), axis=1) + n * np.sum(1.0 / (x[:, None] - z[None, :]), axis=1)
        return d + n, dc

    c, dc = char(r)
    for _ in range(int(iters)):
        with np.errstate(divide="ignore", invalid="ignore"):
            trial = r - c / dc
        ct, dct = char(trial)
        better = np.isfinite(trial) & np.isfinite(ct) & (np.abs(ct) < np.abs(c))
        if not np.any(better):
            break
        r[better], c[better], dc[better] = trial[better], ct[better], dct[better]
    return r


def closed_loop_poles(
    model: Zpk | DiscreteZpk,
    *,
    omega_max_rad_s: float | None = None,
    pade_order: int | None = None,
) -> tuple[NDArray[np.complex128], int]:
    """Poles of ``1 / (1 + L)`` for a zpk open loop (continuous: delay as a Padé approximant).

    Parameters
    ----------
    model : Zpk or DiscreteZpk
        Proper open loop; a ``DiscreteZpk`` gives z-plane poles (its delay exact).
    omega_max_rad_s : float, optional
        Highest frequency at which a continuous delay's phase matters (where ``|L|`` is still of
        order one); sets the Padé order via :func:`pade_order_for`.  Default: 10x the largest
        root magnitude.
    pade_order : int, optional
        Overrides the automatic choice.

    Returns
    -------
    (poles, pade_order)
        Poles in rad/s (continuous) or in the z-plane (discrete), rightmost (largest modulus)
        first; ``pade_order`` is 0 without a continuous delay.
    """
    if isinstance(model, DiscreteZpk):
        poles = np.concatenate([model.poles_z, np.zeros(model.delay_samples, complex)])
        ev = _feedback_eigs(model.zeros_z, poles, model.k)
        return ev[np.lexsort((ev.imag, -np.abs(ev)))], 0
    order = 0
    zeros, poles, k = model.zeros, model.poles, model.k
    if model.delay_s > 0:
        if pade_order is not None:
            order = int(pade_order)
        else:
            if omega_max_rad_s is None:
                roots = np.abs(np.concatenate([zeros, poles]))
                omega_max_rad_s = 10.0 * float(roots.max()) if roots.size else 1.0 / model.delay_s
            order = pade_order_for(model.delay_s, omega_max_rad_s)
        pz = pade_zpk(model.delay_s, order)
        zeros = np.concatenate([zeros, pz.zeros])
        poles = np.concatenate([poles, pz.poles])
        k = k * pz.k
    ev = _feedback_eigs(zeros, poles, k)
    return ev[np.lexsort((ev.imag, -ev.real))], order
