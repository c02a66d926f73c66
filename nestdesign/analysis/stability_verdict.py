"""The closed-loop stability verdict of one SISO loop: Nyquist count with P, and model poles.

Two pieces of evidence:

Nyquist count on the grid
    ``Z = P - N_ccw`` closed-loop unstable poles (:mod:`nestdesign.lti.stability` describes the
    contour).  ``P``, the open-loop poles in the RHP (outside the unit circle), comes from the
    caller (counted block by block, :mod:`nestdesign.analysis.open_loop_poles`) or from the
    rational model; when neither can establish it (raw FRD only) the count assumes ``P = 0`` and
    the verdict says so (``open_loop_poles_known = False``).  When a model is known, the count is
    made on the grid extended down to 1/30 of the lowest non-zero root, so that a slow RHP pole
    below the analysis band is inside the contour.
Closed-loop poles of a rational model
    ``Zpk`` (continuous loop, delay as Padé), ``DiscreteZpk`` (discrete loop, delay exact) or
    :class:`~nestdesign.lti.sampled_poles.SampledLoopModel` (sampled loop: discrete controller,
    ZOH, fractional delay, continuous plant, exact).

When both exist for the loop's kind they must agree; otherwise the loop is reported **unstable**
with the disagreement named in ``detail``.  A continuous ``Zpk`` given for a discrete loop is only
an approximation: its poles are reported beside the grid verdict, which stands.  A grid-only
count that its own checks find unreliable (grid too coarse near -1, phase off the integrator
asymptote at the grid start) is not a stability proof: reported unstable, the reason in ``detail``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from nestdesign.errors import AnalysisError
from nestdesign.lti.grid import ResponseFunc
from nestdesign.lti.sampled_poles import UNIT_CIRCLE_TOL, SampledLoopModel
from nestdesign.lti.stability import (
    PADE_MAX_ORDER,
    DiscreteZpk,
    closed_loop_poles,
    detect_integrators,
    nyquist_contour,
    pade_zpk,
    winding,
)
from nestdesign.lti.zpk import Zpk
from nestdesign.units import TWO_PI

__all__ = ["StabilityVerdict", "stability_verdict", "check_rational", "count_start_hz"]

Rational = Zpk | DiscreteZpk | SampledLoopModel

#: |L| at the end of a continuous grid above which "L small beyond the grid" warns
END_GAIN_WARN = 0.1
#: a grid step over which 1 + L turns by more than this (rad) makes the count unreliable
MAX_STEP_RAD = 0.75 * math.pi
#: |L| above which the delay still matters for the Padé order
PADE_GAIN_LEVEL = 0.3
#: the count grid starts this factor below the lowest non-zero root of a known model
COUNT_START_FACTOR = 30.0
#: points per decade of the count grid's low-frequency extension
COUNT_EXT_PPD = 60


@dataclass(frozen=True)
class StabilityVerdict:
    """Outcome of :func:`stability_verdict`.

    Attributes
    ----------
    stable : bool
        The reported verdict (False on any disagreement or unreliable grid-only count).
    method : str
        ``"nyquist-grid"``, ``"both"`` (grid and poles agree) or ``"disagree"``.
    encirclements : int
        Net ccw encirclements of -1 on the count contour.
    open_loop_rhp_poles : int
        ``P`` used in the count.
    open_loop_poles_known : bool
        False when ``P`` could not be established and 0 was assumed.
    closed_loop_poles : tuple of complex or None
        Poles of the rational model (rad/s or z-plane).
    detail : str
        Why the verdict is what it is when it is not plain agreement ("" otherwise).
    notes : list of str
        Warnings for the caller to emit.
    """

    stable: bool
    method: str
    encirclements: int
    open_loop_rhp_poles: int
    open_loop_poles_known: bool
    closed_loop_poles: tuple[complex, ...] | None
    detail: str
    notes: tuple[str, ...]


def check_rational(rational: Any, discrete_fs_hz: float | None) -> Rational | None:
    """Validate the ``rational`` argument of :func:`~nestdesign.analysis.margins.compute_margins`."""
    if rational is None or isinstance(rational, (Zpk, DiscreteZpk, SampledLoopModel)):
        r = rational
    elif all(hasattr(rational, a) for a in ("zeros_z", "poles_z", "k", "fs_hz")):
        r = DiscreteZpk.from_controller(rational)
    else:
        raise AnalysisError(
            f"rational: expected a nestdesign Zpk, DiscreteZpk or SampledLoopModel, got "
            f"{type(rational).__name__}"
        )
    if isinstance(r, (DiscreteZpk, SampledLoopModel)):
        if discrete_fs_hz is None:
            raise AnalysisError(f"rational: a {type(r).__name__} needs discrete_fs_hz (a discrete loop)")
        if abs(r.fs_hz / float(discrete_fs_hz) - 1) > 1e-9:
            raise AnalysisError(
                f"rational.fs_hz = {r.fs_hz!r} differs from discrete_fs_hz = {discrete_fs_hz!r}"
            )
    return r


def _model_unstable_poles(r: Rational) -> int:
    if isinstance(r, SampledLoopModel):
        return r.open_loop_unstable_poles()
    if isinstance(r, DiscreteZpk):
        return int(np.sum(np.abs(r.poles_z) > 1.0 + UNIT_CIRCLE_TOL))
    return int(np.sum(np.real(r.poles) > 0))


def count_start_hz(r: Rational | None) -> float | None:
    """1/30 of the lowest non-zero root frequency of a model (Hz), or None."""
    if r is None:
        return None
    if isinstance(r, SampledLoopModel):
        s_roots = np.concatenate([r.plant.zeros, r.plant.poles])
        z_roots = np.concatenate([r.zeros_z, r.poles_z])
        fs = r.fs_hz
    elif isinstance(r, DiscreteZpk):
        s_roots, z_roots, fs = np.zeros(0), np.concatenate([r.zeros_z, r.poles_z]), r.fs_hz
    else:
        s_roots, z_roots, fs = np.concatenate([r.zeros, r.poles]), np.zeros(0), 1.0
    fr = list(np.abs(s_roots) / TWO_PI)
    z_roots = z_roots[np.abs(z_roots) > 0]
    fr += list(np.abs(np.log(z_roots.astype(complex))) * fs / TWO_PI)
    fr = [x for x in fr if x > 0 and math.isfinite(x)]
    return min(fr) / COUNT_START_FACTOR if fr else None


def _count_grid(f: NDArray, h: NDArray, L_func: ResponseFunc | None, f_start: float | None):
    """The grid extended below ``f[0]`` down to ``f_start`` (model values) for the count."""
    if L_func is None or f_start is None or not f_start < f[0] * 0.999:
        return f, h
    n = max(int(math.ceil(math.log10(f[0] / f_start) * COUNT_EXT_PPD)), 2)
    fe = np.geomspace(f_start, f[0], n + 1)[:-1]
    he = np.asarray(L_func(fe), dtype=complex)
    ok = np.isfinite(he) & (he != 0)
    return np.concatenate([fe[ok], f]), np.concatenate([he[ok], h])


def _grid_count(f: NDArray, h: NDArray, n_int: int, discrete: bool) -> tuple[int, list[str]]:
    """Net ccw encirclements of -1 and the reasons the count may be unreliable."""
    unreliable: list[str] = []
    if n_int == 0 and abs(h[0]) > 1 and detect_integrators(f, h) > 0:
        unreliable.append(
            f"|L| = {abs(h[0]):.3g} falling like {detect_integrators(f, h)} integrator(s) at the "
            f"grid start {f[0]:.6g} Hz: pass integrators=N or 'auto'"
        )
    contour, mismatch = nyquist_contour(f, h, integrators=n_int, discrete=discrete)
    if mismatch > 90.0:
        unreliable.append(
            f"the phase at the grid start {f[0]:.6g} Hz is {mismatch:.0f} deg off the "
            f"{n_int}-integrator asymptote: encirclement count unreliable"
        )
    wind, _ = winding(contour)
    g = 1.0 + h
    max_step = float(np.max(np.abs(np.angle(g[1:] / g[:-1]))))  # the joins are exact segments
    if max_step > MAX_STEP_RAD:
        unreliable.append(
            f"1 + L turns by {math.degrees(max_step):.0f} deg between two grid points: the grid is "
            "too coarse near -1 for a reliable encirclement count"
        )
    return int(round(wind)), unreliable


def _poles(r: Rational, f: NDArray, h: NDArray, notes: list[str]) -> tuple[NDArray, NDArray]:
    """Closed-loop poles of the model and a mask of the unstable ones."""
    if isinstance(r, SampledLoopModel):
        cl = r.closed_loop_poles()
        return cl, np.abs(cl) >= 1.0 - UNIT_CIRCLE_TOL
    if isinstance(r, DiscreteZpk):
        cl, _ = closed_loop_poles(r)
        return cl, np.abs(cl) >= 1.0 - UNIT_CIRCLE_TOL
    above = f[np.abs(h) >= PADE_GAIN_LEVEL]
    w_max = TWO_PI * float(above[-1] if above.size else f[0])
    cl, order = closed_loop_poles(r, omega_max_rad_s=w_max)
    if order >= PADE_MAX_ORDER and r.delay_s * w_max > 0:
        hp = pade_zpk(1.0, order).response(np.array([r.delay_s * w_max / TWO_PI]))[0]
        err = abs(math.degrees(np.angle(hp * np.exp(1j * r.delay_s * w_max))))
        if err > 1.0:
            notes.append(
                f"delay {r.delay_s:.3g} s at {w_max / TWO_PI:.3g} Hz: Padé order "
                f"{order} errs by {err:.1f} deg: closed-loop poles approximate"
            )
    scale = max(1.0, float(np.max(np.abs(cl)))) if cl.size else 1.0
    return cl, cl.real >= -1e-12 * scale


def stability_verdict(
    f: NDArray,
    h: NDArray,
    *,
    L_func: ResponseFunc | None,
    n_int: int,
    P: int | None,
    discrete: bool,
    rational: Rational | None,
    count_from_hz: float | None = None,
) -> StabilityVerdict:
    """Combine the Nyquist count and the model's closed-loop poles (see the module docstring).

    ``count_from_hz`` extends the count grid down to that frequency (with ``L_func``) even
    without a model; with a model the lower of it and :func:`count_start_hz` is used.
    """
    notes: list[str] = []
    if not discrete and abs(h[-1]) > END_GAIN_WARN:
        notes.append(
            f"|L| = {abs(h[-1]):.3g} at the grid end {f[-1]:.6g} Hz (> {END_GAIN_WARN}): the "
            "Nyquist count assumes |L| << 1 beyond the grid"
        )
    known = True
    if rational is not None:
        p_model = _model_unstable_poles(rational)
        if P is None:
            P = p_model
        elif p_model > P:
            notes.append(f"open_loop_rhp_poles = {P} but the model has {p_model} unstable poles: "
                         f"counting {p_model}")
            P = p_model
    if P is None:
        P, known = 0, False
    starts = [x for x in (count_from_hz, count_start_hz(rational)) if x is not None]
    fc, hc = _count_grid(f, h, L_func, min(starts) if starts else None)
    n_ccw, unreliable = _grid_count(fc, hc, n_int, discrete)
    Z = P - n_ccw
    grid_stable = Z == 0
    grid_text = (f"the Nyquist count says {'stable' if grid_stable else 'unstable'} "
                 f"(P = {P}, {n_ccw} ccw encirclements, Z = {Z})")
    if Z < 0:
        unreliable.append(f"Z = P - N = {Z} < 0 is impossible: the encirclement count is wrong")
    detail = ""
    poles = None
    method = "nyquist-grid"
    stable = grid_stable and not unreliable
    if rational is not None:
        cl, bad = _poles(rational, fc, hc, notes)
        poles = tuple(complex(x) for x in cl)
        poles_stable = not bool(np.any(bad))
        pole_text = ("the closed-loop poles say " +
                     ("stable" if poles_stable else f"unstable ({int(np.sum(bad))} poles)"))
        exact_kind = discrete == (not isinstance(rational, Zpk))
        if not exact_kind:
            # continuous approximation of a sampled loop: a second opinion only
            if poles_stable != grid_stable:
                notes.append(f"stability verdicts disagree: {grid_text}, the continuous approximation's "
                             f"{pole_text[4:]}; reporting the grid count")
        elif poles_stable == grid_stable:
            method, stable = "both", poles_stable
            if unreliable:
                notes.append("; ".join(unreliable) + " (the closed-loop poles confirm the verdict)")
                unreliable = []
        else:
            method, stable = "disagree", False
            detail = f"stability verdicts disagree: {grid_text}, {pole_text}; reporting unstable"
            notes.append(detail)
    if unreliable:
        notes.extend(unreliable)
        if stable or not detail:
            detail = "; ".join(unreliable) + (": not confirmed stable" if grid_stable else "")
        stable = False
    if not known:
        msg = ("open-loop unstable pole count unknown (raw frequency-response data only): "
               "the Nyquist count assumes P = 0")
        method += " (P assumed 0)"
        detail = (detail + "; " if detail else "") + msg
    return StabilityVerdict(bool(stable), method, n_ccw, int(P), known, poles, detail, tuple(notes))
