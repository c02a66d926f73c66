"""Sampled-data loop analysis: the discrete controller with hold and computation delay around a
continuous plant, and the sampled-vs-continuous margin comparison."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.analysis.margins import compute_margins
from nestdesign.errors import DiscretizationWarning, ExportError
from nestdesign.lti.c2d import DiscreteController
from nestdesign.lti.hold import hold_response
from nestdesign.lti.zpk import Zpk
from nestdesign.units import TWO_PI

__all__ = ["sampled_loop_response", "nyquist_grid", "LoopDiscretizationReport", "compare_loops", "margin_deltas"]


def nyquist_grid(f_hz: ArrayLike, fs_hz: float) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """The part of ``f_hz`` in ``(0, fs/2]`` for sampled-loop margins, and the mask that selects it.

    A point at Nyquist is moved to ``fs/2 (1 - 1e-6)``: a Tustin controller has zeros at
    ``z = -1``, where the loop is exactly 0 (no phase), while margins need the curve's end.
    Raises if the grid does not reach Nyquist within 0.1 % (needed for the discrete Nyquist test).
    """
    f = np.asarray(f_hz, dtype=float)
    nyq = 0.5 * float(fs_hz)
    keep = (f > 0) & (f <= nyq * (1 + 1e-9))
    g = np.minimum(f[keep], nyq * (1 - 1e-6))
    if g.size < 10 or g[-1] < nyq * (1 - 1e-3):
        raise ExportError(
            f"f_hz needs >= 10 points up to Nyquist fs/2 = {nyq} Hz (within 0.1 %) for the sampled loop"
        )
    if np.any(np.diff(g) <= 0):
        raise ExportError("f_hz must be strictly increasing")
    return g, keep


def _plant_at(plant_h: Any, f: NDArray[np.float64]) -> NDArray[np.complex128]:
    if callable(plant_h):
        h = plant_h(f)
    elif hasattr(plant_h, "response"):
        h = plant_h.response(f)
    else:
        h = plant_h
    h = np.asarray(h, dtype=complex)
    if h.shape != f.shape:
        raise ExportError(f"plant_h: expected {f.shape} complex samples on f_hz, got shape {h.shape}")
    return h


def sampled_loop_response(
    controller: DiscreteController,
    plant_h: ArrayLike | Callable[[NDArray], NDArray] | Any,
    f_hz: ArrayLike,
    *,
    computation_delay_samples: float = 0.0,
    hold: str = "zoh",
) -> NDArray[np.complex128]:
    """Open-loop response of the sampled loop ``L(jw) = C_d(e^{jwT}) H(jw) e^{-jw n T} P(jw)``.

    Parameters
    ----------
    controller : DiscreteController
    plant_h : array, callable or object with ``.response(f_hz)``
        Continuous plant response on ``f_hz`` (or a way to compute it).
    f_hz : array_like
        Frequencies in Hz, up to Nyquist ``fs/2``.
    computation_delay_samples : float
        Delay ``n`` between sampling and the output update, in samples (may be fractional).
    hold : {"zoh", "none"}
        Output hold ``H``; use ``"none"`` when the plant model already contains it.

    Notes
    -----
    This is the usual "first-alias" approximation: the exact sampled loop gain is the sum over
    aliases ``sum_m H P(j(w + m ws))``.  Dropping ``m != 0`` is accurate when ``|H P|`` is small above
    Nyquist (anti-alias filtering, plant roll-off), which the loops designed here satisfy; the
    stability verdict near Nyquist should be confirmed in the time domain (``simulate``).
    """
    f = np.asarray(f_hz, dtype=float)
    fs = controller.fs_hz
    if np.any(f > 0.5 * fs * (1 + 1e-12)) or np.any(f < 0):
        raise ExportError(f"sampled_loop_response: f_hz must lie in [0, fs/2 = {0.5 * fs}] Hz")
    n = float(computation_delay_samples)
    if not np.isfinite(n) or n < 0:
        raise ExportError(f"computation_delay_samples={computation_delay_samples!r}: expected >= 0")
    delay = np.exp(-1j * TWO_PI * f * n / fs)
    return controller.response(f) * hold_response(f, fs, hold) * delay * _plant_at(plant_h, f)


@dataclass(frozen=True)
class LoopDiscretizationReport:
    """Continuous vs sampled loop margins.

    Attributes
    ----------
    continuous, discrete : Margins
        From :func:`nestdesign.margins.compute_margins`.
    delta_ugf_rel : float
        ``(ugf_d - ugf_c) / ugf_c``.
    delta_pm_deg, delta_gm_db : float
        Discrete minus continuous.
    max_dev_db, max_dev_deg : float
        Largest controller response deviation ``C_d / C`` up to ``fs/20``.
    warnings : tuple of str
        Thresholds that were exceeded (each also issued as a :class:`DiscretizationWarning`).
    """

    continuous: Any
    discrete: Any
    delta_ugf_rel: float
    delta_pm_deg: float
    delta_gm_db: float
    max_dev_db: float
    max_dev_deg: float
    warnings: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        """JSON-safe summary (non-finite numbers become ``None``)."""
        def fin(x: float) -> float | None:
            return float(x) if x is not None and np.isfinite(x) else None

        return {
            "continuous": self.continuous.to_dict(), "discrete": self.discrete.to_dict(),
            "delta_ugf_rel": fin(self.delta_ugf_rel), "delta_pm_deg": fin(self.delta_pm_deg),
            "delta_gm_db": fin(self.delta_gm_db), "max_dev_db": fin(self.max_dev_db),
            "max_dev_deg": fin(self.max_dev_deg), "warnings": list(self.warnings),
        }


def _finite_delta(a: float | None, b: float | None) -> float:
    """``b - a``; NaN when neither is finite (nothing to compare), inf when only one is."""
    fa = a is not None and np.isfinite(a)
    fb = b is not None and np.isfinite(b)
    if fa and fb:
        return float(b - a)
    return float("inf") if fa != fb else float("nan")


def margin_deltas(
    continuous: Any, discrete: Any, *, max_ugf_rel: float = 0.05, max_pm_deg: float = 5.0, max_gm_db: float = 2.0
) -> tuple[float, float, float, list[str]]:
    """UGF (relative), PM (deg) and GM (dB) changes from continuous to discrete margins.

    Returns ``(d_ugf_rel, d_pm_deg, d_gm_db, messages)``; a message per delta beyond its limit
    (NaN deltas — nothing to compare — never count).
    """
    ugf_c, ugf_d = getattr(continuous, "ugf_hz", None), getattr(discrete, "ugf_hz", None)
    d_ugf = (_finite_delta(ugf_c, ugf_d) / ugf_c) if ugf_c else float("nan")
    d_pm = _finite_delta(getattr(continuous, "phase_margin_deg", None), getattr(discrete, "phase_margin_deg", None))
    d_gm = _finite_delta(getattr(continuous, "gain_margin_db", None), getattr(discrete, "gain_margin_db", None))
    msgs = []
    if abs(d_ugf) > max_ugf_rel:
        msgs.append(f"UGF moved by {100 * d_ugf:+.2f} % (limit {100 * max_ugf_rel:.2f} %)")
    if abs(d_pm) > max_pm_deg:
        msgs.append(f"phase margin changed by {d_pm:+.2f} deg (limit {max_pm_deg} deg)")
    if abs(d_gm) > max_gm_db:
        msgs.append(f"gain margin changed by {d_gm:+.2f} dB (limit {max_gm_db} dB)")
    return float(d_ugf), d_pm, d_gm, msgs


def compare_loops(
    continuous: Zpk,
    controller: DiscreteController,
    plant_h: ArrayLike | Callable[[NDArray], NDArray] | Any,
    f_hz: ArrayLike,
    *,
    computation_delay_samples: float = 0.0,
    hold: str = "zoh",
    reference_delay_s: float | None = None,
    ugf_hint_hz: float | None = None,
    max_ugf_rel: float = 0.05,
    max_pm_deg: float = 5.0,
    max_gm_db: float = 2.0,
) -> LoopDiscretizationReport:
    """Compare the continuous design loop with the sampled loop and warn on large changes.

    The continuous reference is ``C(jw) P(jw) exp(-jw tau)`` with ``tau = reference_delay_s``
    (default: the same computation delay, ``n T``), so the deltas isolate what sampling adds:
    the controller mapping and the hold.  Both loops are analysed with
    :func:`nestdesign.margins.compute_margins`: the continuous one on all of ``f_hz``, the sampled
    one on ``f_hz`` up to Nyquist (``f_hz`` must reach it).  A callable plant (or an object with
    ``.response``) lets the margins be refined between grid points; an array is used as is.

    Raises a :class:`DiscretizationWarning` naming the value for each delta beyond
    ``max_ugf_rel`` (relative), ``max_pm_deg`` or ``max_gm_db`` (absolute).

    Parameters
    ----------
    continuous : Zpk
        The continuous design controller.
    controller : DiscreteController
        Its discrete realisation.
    plant_h : array_like, callable or object with ``.response``
        Plant response on ``f_hz``, or a function of frequency in Hz (refines between grid points).
    f_hz : array_like
        Frequency grid in Hz; must reach the controller's Nyquist frequency.
    computation_delay_samples : float
        Computation delay of the sampled loop in controller samples.
    hold : str
        Hold at the controller output (``"zoh"``, ...).
    reference_delay_s : float, optional
        Delay of the continuous reference (default: the computation delay ``n T``).
    ugf_hint_hz : float, optional
        Designated crossover, passed to the margin analysis.
    max_ugf_rel, max_pm_deg, max_gm_db : float
        Warning limits on the UGF change (relative), the PM and the GM change (absolute).

    Returns
    -------
    LoopDiscretizationReport
    """

    fs = controller.fs_hz
    f_all = np.asarray(f_hz, dtype=float)
    if isinstance(plant_h, np.ndarray) or not (callable(plant_h) or hasattr(plant_h, "response")):
        samples = np.asarray(plant_h, dtype=complex)
        if samples.shape != f_all.shape:
            raise ExportError(f"plant_h: expected {f_all.shape} samples on f_hz, got {samples.shape}")
        plant = None
    else:
        plant = plant_h
    f, nyq = nyquist_grid(f_all, fs)
    tau = computation_delay_samples / fs if reference_delay_s is None else float(reference_delay_s)

    def lc(x: NDArray) -> NDArray:
        return continuous.response(x) * np.exp(-1j * TWO_PI * x * tau) * _plant_at(plant, x)

    def ld(x: NDArray) -> NDArray:
        x = np.minimum(x, 0.5 * fs * (1 - 1e-6))
        return sampled_loop_response(controller, _plant_at(plant, x), x,
                                     computation_delay_samples=computation_delay_samples, hold=hold)

    if plant is not None:
        mc = compute_margins(f_all, lc(f_all), L_func=lc, ugf_hint_hz=ugf_hint_hz, integrators="auto")
        md = compute_margins(f, ld(f), L_func=ld, ugf_hint_hz=ugf_hint_hz, integrators="auto",
                             discrete_fs_hz=fs)
    else:  # samples on f_hz only: grid analysis, no refinement
        Lc = continuous.response(f_all) * np.exp(-1j * TWO_PI * f_all * tau) * samples
        Ld = sampled_loop_response(controller, samples[nyq], f,
                                   computation_delay_samples=computation_delay_samples, hold=hold)
        mc = compute_margins(f_all, Lc, ugf_hint_hz=ugf_hint_hz, integrators="auto")
        md = compute_margins(f, Ld, ugf_hint_hz=ugf_hint_hz, integrators="auto", discrete_fs_hz=fs)
    d_ugf, d_pm, d_gm, msgs = margin_deltas(mc, md, max_ugf_rel=max_ugf_rel, max_pm_deg=max_pm_deg,
                                            max_gm_db=max_gm_db)
    band = f[f <= fs / 20.0]
    ratio = controller.response(band) / continuous.response(band) if band.size else np.ones(1)
    dev_db = float(np.max(np.abs(20 * np.log10(np.abs(ratio)))))
    dev_deg = float(np.max(np.abs(np.degrees(np.angle(ratio)))))
    for m in msgs:
        warnings.warn(f"discretisation at fs = {fs} Hz ({controller.method}): {m}",
                      DiscretizationWarning, stacklevel=2)
    return LoopDiscretizationReport(mc, md, float(d_ugf), d_pm, d_gm, dev_db, dev_deg, tuple(msgs))
