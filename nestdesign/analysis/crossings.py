"""The grid side of :func:`~nestdesign.analysis.margins.compute_margins`.

Input checks of an open loop sampled on a frequency grid, its evaluation between grid points (the
model, or ``ln|L|`` and unwrapped phase linear in ``ln f``), its gain and phase crossovers and the
extrema of ``|1 + L|``, ``|T|`` and ``|S - 1/2|`` -- each refined on the model when there is one
(:mod:`nestdesign.lti.grid`).  Definitions are in :mod:`nestdesign.analysis.margins`.
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.errors import AnalysisError
from nestdesign.lti.grid import ResponseFunc, check_grid, refine_crossings, refine_extrema, refine_extrema_shared
from nestdesign.units import mag_to_db, wrap_deg

__all__ = [
    "NYQUIST_RTOL",
    "NYQUIST_REAL_TOL",
    "sensitivity",
    "complementary",
    "check_count",
    "check_discrete_grid",
    "eval_at",
    "validate_open_loop",
    "GridLoop",
    "gain_crossovers",
    "phase_crossovers",
    "designate_ugf",
    "loop_peaks",
]

#: relative tolerance on "the discrete grid reaches Nyquist"
NYQUIST_RTOL = 1e-3
#: |Im L| / |L| at Nyquist below which L counts as real there
NYQUIST_REAL_TOL = 0.01
#: bracket width (in ln f) at which the |1+L|, |T| and |S - 1/2| extrema stop shrinking: the
#: frequency to 1e-7 relative, the value (quadratic there) to ~1e-14 x the curvature
PEAK_XATOL = 1e-7


def sensitivity(L: ArrayLike) -> NDArray[np.complex128]:
    """Sensitivity ``S = 1 / (1 + L)`` (negative feedback).

    Parameters
    ----------
    L : array_like of complex
        Open-loop response ``L = C P``.

    Returns
    -------
    ndarray of complex
    """
    return 1.0 / (1.0 + np.asarray(L, dtype=complex))


def complementary(L: ArrayLike) -> NDArray[np.complex128]:
    """Complementary sensitivity ``T = L / (1 + L)`` (negative feedback).

    Parameters
    ----------
    L : array_like of complex
        Open-loop response ``L = C P``.

    Returns
    -------
    ndarray of complex
    """
    h = np.asarray(L, dtype=complex)
    return h / (1.0 + h)


# --------------------------------------------------------------------------- input checks


def check_count(name: str, v: Any, allow_auto: bool = False) -> None:
    """Refuse ``v`` unless it is an integer >= 0 (or ``"auto"`` with ``allow_auto``), naming ``name``."""
    if allow_auto and v == "auto":
        return
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
        extra = " or 'auto'" if allow_auto else ""
        raise AnalysisError(f"{name} = {v!r}: expected an integer >= 0{extra}")


def check_discrete_grid(f: NDArray, fs_hz: float) -> float:
    """The Nyquist frequency of ``fs_hz``, after checking that the grid ``f`` ends there (within
    :data:`NYQUIST_RTOL`, and not past it)."""
    fs = float(fs_hz)
    if not (math.isfinite(fs) and fs > 0):
        raise AnalysisError(f"discrete_fs_hz = {fs_hz!r}: expected a sample rate > 0 Hz")
    nyq = fs / 2.0
    if f[-1] > nyq * (1 + 1e-9):
        raise AnalysisError(
            f"f_hz[-1] = {f[-1]:.9g} Hz exceeds the Nyquist frequency {nyq:.9g} Hz of "
            f"fs = {fs:.9g} Hz"
        )
    if f[-1] < nyq * (1 - NYQUIST_RTOL):
        raise AnalysisError(
            f"f_hz[-1] = {f[-1]:.9g} Hz: a discrete loop's grid must reach Nyquist ({nyq:.9g} Hz)"
            f" within {NYQUIST_RTOL:g} (use loop_grid(..., nyquist_hz=fs/2))"
        )
    return nyq


def eval_at(L_func: ResponseFunc, fq: float) -> complex:
    """``L_func`` at the one frequency ``fq`` (Hz)."""
    return complex(np.ravel(np.asarray(L_func(np.array([fq])), dtype=complex))[0])


def validate_open_loop(
    f_hz: ArrayLike, L: ArrayLike, L_func: ResponseFunc | None, discrete_fs_hz: float | None
) -> tuple[NDArray, NDArray]:
    """Checked grid and response; a zero at exactly Nyquist is moved to fs/2 (1 - 1e-6)."""
    f = check_grid(f_hz)
    h = np.asarray(L, dtype=complex)
    if h.shape != f.shape:
        raise AnalysisError(f"L: shape {h.shape} does not match f_hz shape {f.shape}")
    if discrete_fs_hz is not None:
        nyq = check_discrete_grid(f, discrete_fs_hz)
        if h[-1] == 0 and f[-1] >= nyq * (1 - 1e-9):
            f = f.copy()
            h = h.copy()
            f[-1] = nyq * (1 - 1e-6)
            h[-1] = eval_at(L_func, f[-1]) if L_func is not None else h[-2]
            check_grid(f)
    bad = np.flatnonzero(~np.isfinite(h) | (h == 0))
    if bad.size:
        i = int(bad[0])
        raise AnalysisError(
            f"L[{i}] = {complex(h[i])!r} at {f[i]:.6g} Hz: expected a finite, non-zero response"
        )
    return f, h


# --------------------------------------------------------------------------- grid evaluation


class GridLoop:
    """The analysed loop on its (densified) grid; point values from the model or interpolated."""

    def __init__(self, f: NDArray, h: NDArray, L_func: ResponseFunc | None):
        self.f, self.h, self.model = f, h, L_func
        self._u = np.log(f)
        self.logmag = np.log(np.abs(h))
        self.phase = np.unwrap(np.angle(h))

    def at_many(self, fq: ArrayLike) -> NDArray:
        """L at several frequencies (one model call): the model, or ln|L| and unwrapped phase linear in
        ln f."""
        fq = np.asarray(fq, dtype=float)
        if fq.size == 0:
            return np.zeros(0, dtype=complex)
        if self.model is not None:
            return np.asarray(self.model(fq), dtype=complex).ravel()
        uq = np.log(fq)
        return np.exp(np.interp(uq, self._u, self.logmag) + 1j * np.interp(uq, self._u, self.phase))

    def vector(self, g: Callable[[NDArray], NDArray]) -> Callable[[NDArray], NDArray] | None:
        """``f -> g(L(f))`` for an array of frequencies (one model call), or None without a model."""
        if self.model is None:
            return None
        model = self.model
        return lambda fq: g(np.asarray(model(np.asarray(fq, dtype=float)), dtype=complex))


def _direction(f: NDArray, v: NDArray, fc: float) -> int:
    """+1 if ``v`` rises through the crossing at ``fc``, -1 if it falls (grid neighbours)."""
    i0 = max(int(np.searchsorted(f, fc, side="left")) - 1, 0)
    i1 = min(int(np.searchsorted(f, fc, side="right")), f.size - 1)
    return 1 if v[i1] > v[i0] else -1


def gain_crossovers(lp: GridLoop) -> tuple[list[tuple[float, int]], list[float]]:
    """Gain crossovers (f, direction) and the phase margin (deg) at each."""
    fcs = refine_crossings(lp.vector(lambda x: np.log(np.abs(x))), lp.f, lp.logmag, vectorized=True)
    crossings = [(float(fc), _direction(lp.f, lp.logmag, fc)) for fc in fcs]
    pms = [float(wrap_deg(math.degrees(np.angle(x)) + 180.0)) for x in lp.at_many(fcs)]
    return crossings, pms


def phase_crossovers(lp: GridLoop, nyq: float | None) -> tuple[list[float], list[float]]:
    """Phase crossovers (Im L = 0, Re L < 0) and the gain margin (dB) at each.

    A discrete loop is real at Nyquist, where its contour crosses the real axis: a negative value
    there (the model's, else the last grid value, within 0.01 rad of the axis) is a phase
    crossover at ``fs/2``.
    """
    cand = refine_crossings(lp.vector(lambda x: x.imag / np.abs(x)), lp.f, lp.h.imag / np.abs(lp.h),
                            vectorized=True)
    at = lp.at_many(cand)
    neg = at.real < 0
    fpcs = [float(fp) for fp in cand[neg]]
    gms = [float(-mag_to_db(abs(x))) for x in at[neg]]
    if nyq is not None:
        Ln = complex(lp.h[-1])
        if lp.model is not None:
            with np.errstate(all="ignore"):
                v = eval_at(lp.model, nyq)
            if np.isfinite(v) and v != 0:
                Ln = v
        on_axis = abs(Ln.imag) <= NYQUIST_REAL_TOL * abs(Ln)  # not e.g. a Tustin zero at z = -1
        if on_axis and Ln.real < 0 and not any(abs(fp - nyq) <= 1e-9 * nyq for fp in fpcs):
            fpcs.append(nyq)
            gms.append(float(-mag_to_db(abs(Ln))))
    return fpcs, gms


def designate_ugf(crossings: list[tuple[float, int]], hint: float | None) -> float | None:
    """The UGF: nearest to the hint (log f), else the highest downward, else the highest."""
    if not crossings:
        return None
    if hint is not None:
        return min(crossings, key=lambda c: abs(math.log(c[0] / hint)))[0]
    down = [fc for fc, d in crossings if d < 0]
    return max(down) if down else max(fc for fc, _ in crossings)


def loop_peaks(lp: GridLoop) -> tuple[tuple[float, float], tuple[float, float], float]:
    """(f, min |1+L|), (f, max |T|), max |S - 1/2| -- refined on the model when there is one."""
    def one_plus(x: NDArray) -> NDArray:
        return np.abs(1.0 + x)

    def t_mag(x: NDArray) -> NDArray:
        return np.abs(x / (1.0 + x))

    def s_half(x: NDArray) -> NDArray:
        return np.abs(1.0 / (1.0 + x) - 0.5)

    targets = [(one_plus, np.abs(1.0 + lp.h), "min"), (t_mag, np.abs(complementary(lp.h)), "max"),
               (s_half, np.abs(sensitivity(lp.h) - 0.5), "max")]
    if lp.model is None:  # measured data: the grid extrema
        mm, tp, (_, dmax) = (refine_extrema(None, lp.f, v, kind=k) for _, v, k in targets)
        return mm, tp, dmax
    # every candidate of the three functions polished together: one model call per round
    mm, tp, (_, dmax) = refine_extrema_shared(lp.vector(lambda x: x), lp.f, targets, xatol=PEAK_XATOL)
    return mm, tp, dmax
