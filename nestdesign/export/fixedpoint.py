"""Coefficient quantisation (fixed-point Q formats, float32) and its checks.

Two realisations of each second-order section are offered:

``"df2t"``
    the coefficients ``[b0, b1, b2, a1, a2]`` of ``(b0 + b1/z + b2/z^2) / (1 + a1/z + a2/z^2)``
    (what ``scipy.signal.sosfilt`` and the exported C routine run).
``"biquad"``
    LIGO RCG's low-noise "biquad" form (advLigoRTS ``fm10Gen_biquad.c``): gain ``g = b0`` and
    ``a11 = -a1 - 1``, ``a12 = -a2 - a1 - 1``, ``c1 = b1' - a1``, ``c2 = b2' - a2 + b1' - a1``
    (``b' = b / b0``), run as ``w' = g x + a11 w + a12 u``, ``u' = w + u``,
    ``y = g x + c1 w + c2 u``.  For poles near ``z = 1`` (corners far below ``fs``) the small
    numbers ``1 + a1 + a2 = -a12`` and ``2 + a1 = 1 - a11`` are stored directly instead of being
    the difference of two numbers close to 1, so quantising them perturbs the poles far less,
    and the states carry less round-off.

Fixed-point tables hold ``round(c * 2^(frac_bits - shift))`` per coefficient.  Denominator
coefficients are stored unscaled (``shift = 0``; they must fit the format).  The numerator
coefficients of a section (for ``"biquad"``: the gain ``g``, and ``c1, c2`` separately) share a
power-of-two ``shift`` chosen so that the largest uses the full word: positive when they would
overflow (as CMSIS-DSP's ``postShift``), negative when they are small, which keeps the relative
precision of a small distributed gain.  The implementation applies ``2^shift`` to the product.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.analysis.margins import compute_margins
from nestdesign.analysis.sampled import nyquist_grid, sampled_loop_response
from nestdesign.errors import ExportError
from nestdesign.lti.sos import quad_at, sos_response, z_minus_one
from nestdesign.units import TWO_PI, mag_to_db

__all__ = [
    "FORMS",
    "NumberFormat",
    "parse_format",
    "to_form",
    "from_form",
    "QuantizedSos",
    "quantise",
    "form_response",
    "section_poles",
    "QuantizationReport",
    "check_quantised",
    "filter_form",
]

FORMS = ("df2t", "biquad")
#: coefficient groups that share a power-of-two scale (numerator; for biquad the gain and c1, c2)
_GROUPS = {"df2t": ((0, 1, 2),), "biquad": ((0,), (3, 4))}


@dataclass(frozen=True)
class NumberFormat:
    """A coefficient number format: ``kind`` is ``"fixed"``, ``"float32"`` or ``"float64"``.

    For ``"fixed"``, ``word_bits`` (sign included) and ``frac_bits``; the label is ``Qm.n`` with
    ``m = word_bits - frac_bits`` integer bits (sign included), range ``[-2^(m-1), 2^(m-1))``.
    """

    kind: str
    word_bits: int | None = None
    frac_bits: int | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("fixed", "float32", "float64"):
            raise ExportError(f"number format kind={self.kind!r}: expected fixed, float32, float64")
        if self.kind == "fixed":
            w, f = self.word_bits, self.frac_bits
            if not (isinstance(w, int) and isinstance(f, int) and 2 <= w <= 53 and 0 <= f < w):
                raise ExportError(
                    f"fixed-point format word_bits={w!r}, frac_bits={f!r}: expected integers with "
                    "2 <= word_bits <= 53 (integers exact in a double) and 0 <= frac_bits < word_bits"
                )

    @property
    def label(self) -> str:
        """``Q2.30``-style name, or the float kind."""
        if self.kind != "fixed":
            return self.kind
        return f"Q{self.word_bits - self.frac_bits}.{self.frac_bits}"

    @property
    def max_value(self) -> float:
        """Largest representable value (inf for floats)."""
        if self.kind != "fixed":
            return float("inf")
        return (2.0 ** (self.word_bits - 1) - 1) / 2.0**self.frac_bits

    @property
    def min_value(self) -> float:
        """Most negative representable value (-inf for floats)."""
        if self.kind != "fixed":
            return float("-inf")
        return -(2.0 ** (self.word_bits - 1)) / 2.0**self.frac_bits


def parse_format(spec: str | NumberFormat | None = None, *, word_bits: int | None = None,
                 frac_bits: int | None = None) -> NumberFormat:
    """Number format from ``"Q2.30"``, ``"float32"``, a :class:`NumberFormat` or word/frac bits."""
    if isinstance(spec, NumberFormat):
        return spec
    if spec is None:
        if word_bits is None or frac_bits is None:
            raise ExportError("number format: give a spec like 'Q2.30' or both word_bits and frac_bits")
        return NumberFormat("fixed", int(word_bits), int(frac_bits))
    text = str(spec).strip()
    if text.lower() in ("float32", "float64"):
        return NumberFormat(text.lower())
    m = re.fullmatch(r"[Qq](\d+)\.(\d+)", text)
    if not m:
        raise ExportError(f"number format {spec!r}: expected 'Qm.n' (e.g. Q2.30), 'float32' or 'float64'")
    ib, fb = int(m.group(1)), int(m.group(2))
    return NumberFormat("fixed", ib + fb, fb)


def to_form(sos: ArrayLike, form: str = "df2t") -> NDArray[np.float64]:
    """Coefficient table (n, 5) of the realisation ``form`` (see the module docstring)."""
    sos = _check_sos(sos)
    if form not in FORMS:
        raise ExportError(f"form={form!r}: expected one of {FORMS}")
    b0, b1, b2, a1, a2 = sos[:, 0], sos[:, 1], sos[:, 2], sos[:, 4], sos[:, 5]
    if form == "df2t":
        return np.column_stack([b0, b1, b2, a1, a2])
    if np.any(b0 == 0):
        raise ExportError("biquad form needs b0 != 0 in every section (gain first); use form='df2t'")
    b1n, b2n = b1 / b0, b2 / b0
    return np.column_stack([b0, -a1 - 1.0, -a2 - a1 - 1.0, b1n - a1, b2n - a2 + b1n - a1])


def from_form(table: ArrayLike, form: str = "df2t") -> NDArray[np.float64]:
    """SOS rows ``[b0, b1, b2, 1, a1, a2]`` of a coefficient table (inverse of :func:`to_form`).

    For ``"biquad"`` the conversion back to direct-form numbers rounds; use :func:`form_response`
    for the exact response of the table.
    """
    t = np.atleast_2d(np.asarray(table, dtype=float))
    if form == "df2t":
        return np.column_stack([t[:, 0], t[:, 1], t[:, 2], np.ones(len(t)), t[:, 3], t[:, 4]])
    if form != "biquad":
        raise ExportError(f"form={form!r}: expected one of {FORMS}")
    g, a11, a12, c1, c2 = t.T
    a1 = -a11 - 1.0
    a2 = a11 - a12
    b1 = c1 + a1
    b2 = c2 + a2 - b1 + a1
    return np.column_stack([g, g * b1, g * b2, np.ones(len(t)), a1, a2])


def _check_sos(sos: ArrayLike) -> NDArray[np.float64]:
    s = np.atleast_2d(np.asarray(sos, dtype=float))
    if s.ndim != 2 or s.shape[1] != 6 or not np.all(np.isfinite(s)):
        raise ExportError(f"sos: expected finite rows [b0 b1 b2 1 a1 a2], got shape {s.shape}")
    if np.any(s[:, 3] != 1.0):
        raise ExportError("sos: expected a0 == 1 in every row (normalised sections)")
    return s


def form_response(table: ArrayLike, form: str, f_hz: ArrayLike, fs_hz: float) -> NDArray[np.complex128]:
    """Exact response of a coefficient table in its own realisation at ``z = exp(2j pi f/fs)``."""
    t = np.atleast_2d(np.asarray(table, dtype=float))
    e = z_minus_one(TWO_PI * np.asarray(f_hz, dtype=float) / float(fs_hz))
    h = np.ones(e.shape, complex)
    for row in t:
        if form == "df2t":
            b0, b1, b2, a1, a2 = row
            h = h * quad_at(b0, b1, b2, e) / quad_at(1.0, a1, a2, e)
        elif form == "biquad":
            g, a11, a12, c1, c2 = row
            # with e = z - 1:  den = e (e + 1 - a11) - a12,  y/x = g (1 + (c1 e + c2) / den)
            den = e * (e + (1.0 - a11)) - a12
            h = h * g * (1.0 + (c1 * e + c2) / den)
        else:
            raise ExportError(f"form={form!r}: expected one of {FORMS}")
    return h


def section_poles(table: ArrayLike, form: str) -> NDArray[np.complex128]:
    """Poles of every section, computed as ``z = 1 - d`` from ``d^2 - (2 + a1) d + (1 + a1 + a2)``.

    Solving for the distance ``d`` to ``z = 1`` keeps poles at low corner frequencies accurate
    (``np.roots`` of ``[1, a1, a2]`` loses half the digits for a nearly double root at 1).
    """
    t = np.atleast_2d(np.asarray(table, dtype=float))
    out = []
    for row in t:
        if form == "df2t":
            s1, s0 = 2.0 + row[3], (1.0 + row[3]) + row[4]
        else:
            s1, s0 = 1.0 - row[1], -row[2]
        # d^2 - s1 d + s0 = 0, stable formula
        disc = complex(s1 * s1 - 4.0 * s0)
        sq = np.sqrt(disc)
        q = 0.5 * (s1 + (sq if (np.conj(sq) * s1).real >= 0 else -sq))
        d1 = q
        d2 = s0 / q if q != 0 else 0.0
        out.extend([1.0 - d1, 1.0 - d2])
    return np.array(out, complex)


@dataclass(frozen=True)
class QuantizedSos:
    """Quantised coefficients of a cascade.

    Attributes
    ----------
    fmt : NumberFormat
    form : str
        ``"df2t"`` or ``"biquad"``.
    table : ndarray (n, 5)
        The quantised coefficient values (floats) in ``form`` order, shifts applied back.
    integers : ndarray (n, 5) of int64 or None
        Stored integers (fixed point only): ``round(table * 2^(frac_bits - shifts))``.
    shifts : ndarray (n, 5) of int
        Power-of-two scale of each stored coefficient (0 for denominators; shared within a
        numerator group; all 0 for float formats).
    reference : ndarray (n, 6)
        The unquantised SOS rows.
    """

    fmt: NumberFormat
    form: str
    table: NDArray[np.float64]
    integers: NDArray[np.int64] | None
    shifts: NDArray[np.int64]
    reference: NDArray[np.float64]

    @property
    def sos(self) -> NDArray[np.float64]:
        """Direct-form SOS rows of the quantised table (rounded for ``"biquad"``)."""
        return from_form(self.table, self.form)

    def response(self, f_hz: ArrayLike, fs_hz: float) -> NDArray[np.complex128]:
        """Exact response of the quantised realisation."""
        return form_response(self.table, self.form, f_hz, fs_hz)


def _round_fixed(x: NDArray[np.float64], fmt: NumberFormat) -> NDArray[np.int64]:
    return np.round(x * 2.0**fmt.frac_bits).astype(np.int64)


def quantise(sos: ArrayLike, fmt: str | NumberFormat = "Q2.30", *, form: str = "df2t") -> QuantizedSos:
    """Quantise SOS coefficients to a number format in a realisation form.

    Parameters
    ----------
    sos : array_like (n, 6)
        Rows ``[b0, b1, b2, 1, a1, a2]``.
    fmt : str or NumberFormat
        ``"Q2.30"`` (32-bit word, 30 fractional bits), ``"Q2.16"`` (18-bit FPGA multiplier),
        ``"Q2.23"`` (25-bit), ``"float32"``, ...
    form : {"df2t", "biquad"}

    Raises
    ------
    ExportError
        If a denominator coefficient does not fit the format (names section, coefficient, value
        and range); numerator groups are scaled by powers of two instead.
    """
    ref = _check_sos(sos)
    fmt = parse_format(fmt)
    table = to_form(ref, form)
    n = len(table)
    shifts = np.zeros((n, 5), dtype=np.int64)
    if fmt.kind == "float32":
        q = table.astype(np.float32).astype(float)
        if form == "df2t":  # keep integrators exact: 1 + a2 representable, a1 = -(1 + a2)
            for i, r in enumerate(ref):
                if (1.0 + r[4]) + r[5] == 0.0:
                    t = float(np.float32(1.0 + r[5]))
                    q[i, 3], q[i, 4] = -t, t - 1.0
        return QuantizedSos(fmt, form, q, None, shifts, ref)
    if fmt.kind == "float64":
        return QuantizedSos(fmt, form, table.copy(), None, shifts, ref)
    lo, hi = fmt.min_value, fmt.max_value
    names = {"df2t": ("b0", "b1", "b2", "a1", "a2"), "biquad": ("g", "a11", "a12", "c1", "c2")}[form]
    groups = _GROUPS[form]
    scaled = {j for g in groups for j in g}
    for i in range(n):
        for j in range(5):
            v = table[i, j]
            if j not in scaled and not lo <= v <= hi:
                raise ExportError(
                    f"section {i}: {form} coefficient {names[j]} = {float(v)!r} does not fit {fmt.label} "
                    f"(range [{lo}, {hi}]); use more integer bits"
                    + (" or form='biquad'" if form == "df2t" else " (e.g. Q3.29) or form='df2t'")
                )
    exps = np.zeros((n, 5), dtype=np.int64)
    for i in range(n):
        for g in groups:
            peak = max(abs(table[i, j]) for j in g)
            if peak > 0:
                sh = int(np.ceil(np.log2(peak / hi)))
                while peak * 2.0**-sh > hi:  # guard the log2 rounding
                    sh += 1
                exps[i, list(g)] = sh
    ints = np.round(table * 2.0 ** (fmt.frac_bits - exps)).astype(np.int64)
    q = ints * 2.0 ** (exps - fmt.frac_bits)
    shifts = exps
    return QuantizedSos(fmt, form, q, ints, shifts, ref)


@dataclass(frozen=True)
class QuantizationReport:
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
    quantized : QuantizedSos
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
    quantized: QuantizedSos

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

    def __init__(self, q: QuantizedSos | None, sos: NDArray | None, fs_hz: float):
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
) -> QuantizationReport:
    """Quantise ``sos`` and check it against the unquantised cascade.

    Checks: response deviation (dB, deg) on ``f_hz`` (default 2000 log points from ``fs * 1e-6``
    to Nyquist; points where the reference is below 1e-9 of its peak, i.e. at deep zeros such as
    z = -1 at Nyquist, are skipped), pole radius margin of the non-integrator poles, exactness of
    the integrators,
    and (when ``plant_h`` is given: callable, ``.response`` object or samples on ``f_hz``) the
    sampled-loop margins with the quantised controller.

    Raises
    ------
    ExportError
        When ``raise_on_violation`` and a limit is exceeded, an integrator moved off ``z = 1`` or a
        pole left the unit circle; the message lists every violation with its value.
    """

    ref = _check_sos(sos)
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
    # poles: integrators of the reference must stay exactly at 1
    ref_int = np.array([(1.0 + r[4]) + r[5] == 0.0 for r in ref])
    if form == "df2t":
        q_int = np.array([(1.0 + t[3]) + t[4] == 0.0 for t in q.table])
    else:
        q_int = np.array([t[2] == 0.0 for t in q.table])
    poles = section_poles(q.table, form).reshape(-1, 2)
    others = []
    for i, pp in enumerate(poles):
        if ref_int[i] and q_int[i]:
            # one pole is z = 1 exactly; the other is free
            pp = pp[np.argsort(np.abs(pp - 1.0))][1:]
        others.extend(pp)
    radius = np.max(np.abs(others)) if others else 0.0
    margin = float(1.0 - radius) if others else float("inf")
    integ_ok = bool(np.all(q_int[ref_int])) and margin > 0
    violations = []
    if not np.all(q_int[ref_int]):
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
    rep = QuantizationReport(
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


def filter_form(table: ArrayLike, form: str, x: ArrayLike, dtype: Any = np.float64) -> NDArray:
    """Run a coefficient table on a signal in arithmetic of ``dtype`` (bit-true for float32/64).

    ``df2t`` is scipy's ``sosfilt`` recursion; ``biquad`` the RCG recursion of the module
    docstring.  A plain loop (slow: for verification of short records, not for production).
    """
    t = np.atleast_2d(np.asarray(table)).astype(dtype)
    y = np.asarray(x).astype(dtype).copy()
    for row in t:
        s1 = dtype(0)
        s2 = dtype(0)
        out = np.empty_like(y)
        if form == "df2t":
            b0, b1, b2, a1, a2 = row
            for n, xn in enumerate(y):
                yn = b0 * xn + s1
                s1 = b1 * xn - a1 * yn + s2
                s2 = b2 * xn - a2 * yn
                out[n] = yn
        elif form == "biquad":
            g, a11, a12, c1, c2 = row
            w, u = s1, s2
            for n, xn in enumerate(y):
                xg = g * xn
                out[n] = xg + c1 * w + c2 * u
                w, u = xg + a11 * w + a12 * u, w + u
        else:
            raise ExportError(f"form={form!r}: expected one of {FORMS}")
        y = out
    return y
