"""Checks of a quantised controller: response deviation, pole radius margin, exact integrators
and (with a plant) the sampled-loop margins with the quantised coefficients."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.analysis.margins import compute_margins
from nestdesign.analysis.sampled import nyquist_grid, sampled_loop_response
from nestdesign.errors import ExportError
from nestdesign.export.fixedpoint import (
    NumberFormat,
    QuantisedSos,
    form_response,
    quantise,
    section_poles,
    to_form,
    unit_poles,
    validate_sos,
)
from nestdesign.lti.sos import sos_response
from nestdesign.units import mag_to_db

__all__ = ["QuantisationReport", "check_quantised"]


@dataclass(frozen=True)
class QuantisationReport:
    """Result of :func:`check_quantised`.

    Attributes
    ----------
    fmt, form : str
        Format label (``"Q2.30"``) and realisation.
    max_dev_db, max_dev_deg : float
        Largest ``|20 log10 |H_q/H||`` and ``|angle(H_q/H)|`` on the grid up to Nyquist.
    f_max_dev_db_hz, f_max_dev_deg_hz : float
        Where they occur.
    pole_margin : float
        ``1 - max |p|`` over the quantised poles that are not integrators (inf if none).
    integrators_exact : bool
        Every reference pole at ``z = 1`` is still exactly at 1 (``1 + a1 + a2 == 0`` or
        ``a12 == 0``) and no new pole sits on or outside the unit circle.
    margins, reference_margins : Margins or None
        Sampled-loop margins with the quantised / unquantised controller (when a plant is given).
    delta_pm_deg, delta_gm_db : float
        Quantised minus reference (NaN without a plant).
    violations : tuple of str
        User limits that were exceeded (empty when all are met).
    quantised : QuantisedSos
    """

    fmt: str
    form: str
    max_dev_db: float
    max_dev_deg: float
    f_max_dev_db_hz: float
    f_max_dev_deg_hz: float
    pole_margin: float
    integrators_exact: bool
    margins: Any
    reference_margins: Any
    delta_pm_deg: float
    delta_gm_db: float
    violations: tuple[str, ...]
    quantised: QuantisedSos

    @property
    def quantized(self) -> QuantisedSos:
        """Deprecated spelling of :attr:`quantised`."""
        warnings.warn("QuantisationReport.quantized is deprecated; use .quantised", DeprecationWarning,
                      stacklevel=2)
        return self.quantised

    def to_dict(self) -> dict:
        """JSON-friendly summary (no coefficient tables)."""
        def fin(x: float) -> float | None:
            return float(x) if np.isfinite(x) else None

        return {
            "format": self.fmt, "form": self.form,
            "max_dev_db": fin(self.max_dev_db), "max_dev_deg": fin(self.max_dev_deg),
            "f_max_dev_db_hz": fin(self.f_max_dev_db_hz), "f_max_dev_deg_hz": fin(self.f_max_dev_deg_hz),
            "pole_margin": fin(self.pole_margin), "integrators_exact": self.integrators_exact,
            "delta_pm_deg": fin(self.delta_pm_deg), "delta_gm_db": fin(self.delta_gm_db),
            "violations": list(self.violations),
        }


class _TableController:
    """Duck-typed controller (``fs_hz``, ``response``) for :func:`sampled_loop_response`."""

    def __init__(self, q: QuantisedSos | None, sos: NDArray | None, fs_hz: float):
        self.q, self.sos, self.fs_hz = q, sos, fs_hz

    def response(self, f_hz: ArrayLike) -> NDArray[np.complex128]:
        if self.q is not None:
            return self.q.response(f_hz, self.fs_hz)

        return sos_response(self.sos, f_hz, self.fs_hz)


def check_quantised(
    sos: ArrayLike,
    fs_hz: float,
    fmt: str | NumberFormat = "Q2.30",
    *,
    form: str = "df2t",
    f_hz: ArrayLike | None = None,
    plant_h: Any = None,
    computation_delay_samples: float = 0.0,
    hold: str = "zoh",
    ugf_hint_hz: float | None = None,
    max_dev_db: float | None = None,
    max_dev_deg: float | None = None,
    min_pole_margin: float | None = None,
    max_pm_change_deg: float | None = None,
    raise_on_violation: bool = True,
) -> QuantisationReport:
    """Quantise ``sos`` and check it against the unquantised cascade.

    Checks: response deviation (dB, deg) on ``f_hz`` (default 2000 log points from ``fs * 1e-6``
    to Nyquist; points where the reference is below 1e-9 of its peak, i.e. at deep zeros such as
    z = -1 at Nyquist, are skipped), pole radius margin of the non-integrator poles, exactness of
    the integrators,
    and (when ``plant_h`` is given: callable, ``.response`` object or samples on ``f_hz``) the
    sampled-loop margins with the quantised controller.

    Parameters
    ----------
    sos : array_like, shape (n, 6)
        The unquantised cascade.
    fs_hz : float
        Controller rate in Hz.
    fmt : str or NumberFormat
        Number format (``"Q2.30"``, ``"float32"``, ...).
    form : str
        Filter structure (``"df2t"``, ...).
    f_hz : array_like, optional
        Frequency grid of the response check in Hz.
    plant_h : callable, object with ``.response`` or array_like, optional
        Plant, to compare the sampled-loop margins with the quantised controller.
    computation_delay_samples : float
        Computation delay of the sampled loop in controller samples.
    hold : str
        Hold at the controller output.
    ugf_hint_hz : float, optional
        Designated crossover for the loop margins.
    max_dev_db, max_dev_deg : float, optional
        Limits on the response deviation.
    min_pole_margin : float, optional
        Smallest allowed ``1 - |p|`` of the non-integrator poles.
    max_pm_change_deg : float, optional
        Limit on the phase-margin change of the loop.
    raise_on_violation : bool
        Raise instead of only reporting.

    Returns
    -------
    QuantisationReport

    Raises
    ------
    ExportError
        When ``raise_on_violation`` and a limit is exceeded, an integrator moved off ``z = 1`` or a
        pole left the unit circle; the message lists every violation with its value.
    """

    ref = validate_sos(sos)
    fs = float(fs_hz)
    q = quantise(ref, fmt, form=form)
    f = np.geomspace(fs * 1e-6, 0.5 * fs, 2000) if f_hz is None else np.asarray(f_hz, float)
    h_ref = form_response(to_form(ref, "df2t"), "df2t", f, fs)
    # deep zeros (|H| below 1e-9 of its peak, e.g. z = -1 at Nyquist) carry no dB information
    keep = np.abs(h_ref) > 1e-9 * np.max(np.abs(h_ref[np.isfinite(h_ref)]))
    f_dev = f[keep]
    ratio = q.response(f_dev, fs) / h_ref[keep]
    dev_db = np.abs(mag_to_db(ratio))
    dev_deg = np.abs(np.degrees(np.angle(ratio)))
    i_db, i_deg = int(np.argmax(dev_db)), int(np.argmax(dev_deg))
    # poles: integrators (single or double) of the reference must stay exactly at 1
    ref_int = np.array([unit_poles(r[4], r[5]) for r in ref])
    if form == "df2t":
        q_int = np.array([unit_poles(t[3], t[4], exact=True) for t in q.table])
    else:  # biquad: 1 + a1 + a2 = -a12, 2 + a1 = 1 - a11
        q_int = np.array([int(t[2] == 0.0) + int(t[2] == 0.0 and t[1] == 1.0) for t in q.table])
    poles = section_poles(q.table, form).reshape(-1, 2)
    others = []
    for i, pair in enumerate(poles):
        # the reference's poles at z = 1, where still exactly there, are integrators, not margins
        others.extend(pair[np.argsort(np.abs(pair - 1.0))][min(ref_int[i], q_int[i]):])
    radius = np.max(np.abs(others)) if others else 0.0
    margin = float(1.0 - radius) if others else float("inf")
    integ_ok = bool(np.all(q_int >= ref_int)) and margin > 0
    violations = []
    if not np.all(q_int >= ref_int):
        violations.append(f"an integrator moved off z = 1 in {q.fmt.label} {form}")
    if margin <= 0:
        violations.append(f"a pole is on or outside the unit circle (|p| = {radius:.12g})")
    if min_pole_margin is not None and margin < min_pole_margin:
        violations.append(f"pole radius margin {margin:.3g} < min_pole_margin {min_pole_margin}")
    if max_dev_db is not None and dev_db[i_db] > max_dev_db:
        violations.append(f"response deviation {dev_db[i_db]:.4g} dB at {f_dev[i_db]:.4g} Hz > "
                          f"max_dev_db {max_dev_db}")
    if max_dev_deg is not None and dev_deg[i_deg] > max_dev_deg:
        violations.append(f"phase deviation {dev_deg[i_deg]:.4g} deg at {f_dev[i_deg]:.4g} Hz > "
                          f"max_dev_deg {max_dev_deg}")
    mq = mr = None
    d_pm = d_gm = float("nan")
    if plant_h is not None:
        fl, keep_p = nyquist_grid(f, fs)
        if callable(plant_h) or hasattr(plant_h, "response"):
            P = plant_h
        else:
            P = np.asarray(plant_h, dtype=complex)
            if P.shape != f.shape:
                raise ExportError(f"plant_h: expected {f.shape} samples on f_hz, got {P.shape}")
            P = P[keep_p]
        Lq = sampled_loop_response(_TableController(q, None, fs), P, fl,
                                   computation_delay_samples=computation_delay_samples, hold=hold)
        Lr = sampled_loop_response(_TableController(None, ref, fs), P, fl,
                                   computation_delay_samples=computation_delay_samples, hold=hold)
        kw = dict(ugf_hint_hz=ugf_hint_hz, integrators="auto", discrete_fs_hz=fs)
        mq, mr = compute_margins(fl, Lq, **kw), compute_margins(fl, Lr, **kw)
        d_pm = _delta(mr.phase_margin_deg, mq.phase_margin_deg)
        d_gm = _delta(mr.gain_margin_db, mq.gain_margin_db)
        if max_pm_change_deg is not None and abs(d_pm) > max_pm_change_deg:
            violations.append(f"phase margin changed by {d_pm:+.3g} deg > max_pm_change_deg "
                              f"{max_pm_change_deg}")
    rep = QuantisationReport(
        q.fmt.label, form, float(dev_db[i_db]), float(dev_deg[i_deg]), float(f_dev[i_db]),
        float(f_dev[i_deg]),
        margin, integ_ok, mq, mr, d_pm, d_gm, tuple(violations), q,
    )
    if violations and raise_on_violation:
        raise ExportError(f"quantised controller ({q.fmt.label}, {form}, fs = {fs} Hz): "
                          + "; ".join(violations))
    return rep


def _delta(a: float | None, b: float | None) -> float:
    if a is None or b is None or not (np.isfinite(a) and np.isfinite(b)):
        return float("nan")
    return float(b - a)


def __getattr__(name: str) -> Any:
    if name == "QuantizationReport":  # the one spelling is "quantise"
        warnings.warn("QuantizationReport is deprecated; use QuantisationReport", DeprecationWarning,
                      stacklevel=2)
        return QuantisationReport
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
