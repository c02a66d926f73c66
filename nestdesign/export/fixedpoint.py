"""Coefficient quantisation: number formats (fixed-point Q formats, float32), realisation forms.

The checks of a quantised controller are in :mod:`nestdesign.export.quantisation`.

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
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.errors import ExportError
from nestdesign.lti.sos import quad_at, z_minus_one
from nestdesign.units import TWO_PI

__all__ = [
    "FORMS",
    "NumberFormat",
    "parse_format",
    "to_form",
    "from_form",
    "QuantisedSos",
    "quantise",
    "form_response",
    "section_poles",
    "filter_form",
    "validate_sos",
    "unit_poles",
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
    sos = validate_sos(sos)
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


def validate_sos(sos: ArrayLike) -> NDArray[np.float64]:
    """SOS rows as an ``(n, 6)`` float array with ``a0 = 1`` (:class:`ExportError` otherwise)."""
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


def unit_poles(a1: float, a2: float, *, exact: bool = False) -> int:
    """Poles of ``1 + a1/z + a2/z^2`` at ``z = 1``: 0, 1 (integrator) or 2 (double integrator).

    With ``d = 1 - z`` the denominator is ``d^2 - (2 + a1) d + (1 + a1 + a2)``: one root at 1
    when ``1 + a1 + a2 = 0``, two when also ``2 + a1 = 0``.  ``exact=False`` (for reference,
    double-precision rows, e.g. ``a1 = -(1 + p)``, ``a2 = p`` from a pole at 1 times one at p)
    accepts a few ulps of rounding; ``exact=True`` (quantised rows) only exact zeros.

    Parameters
    ----------
    a1, a2 : float
        Denominator coefficients of one section.
    exact : bool
        Require exact zeros (quantised tables) instead of a few ulps (double-precision SOS).

    Returns
    -------
    int
        0, 1 or 2.
    """
    tol = 0.0 if exact else 8.0 * np.finfo(float).eps * max(1.0, abs(a1), abs(a2))
    s0, s1 = (1.0 + a1) + a2, 2.0 + a1
    if abs(s0) > tol:
        return 0
    return 2 if abs(s1) <= tol else 1


def _exact_integrators(table: NDArray, ref: NDArray, form: str, one: float) -> NDArray:
    """Denominators of a quantised ``table`` with the reference's poles at ``z = 1`` put back exactly.

    ``one`` is 1 in the table's units (``2**frac_bits`` for integer tables, 1.0 for values).  An
    integrator is exactly representable: df2t ``a1 = -(1 + a2)`` (``a1 = -2, a2 = 1`` for two),
    biquad ``a12 = 0`` (and ``a11 = 1`` for two); the other pole keeps its quantised value.
    """
    t = table.copy()
    for i, r in enumerate(ref):
        n1 = unit_poles(r[4], r[5])
        if n1 == 0:
            continue
        if form == "df2t":
            if n1 == 2:
                t[i, 3], t[i, 4] = -2 * one, one
            else:
                t[i, 3] = -(one + t[i, 4])
        else:
            t[i, 2] = 0 * one
            if n1 == 2:
                t[i, 1] = one
    return t


@dataclass(frozen=True)
class QuantisedSos:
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


def quantise(sos: ArrayLike, fmt: str | NumberFormat = "Q2.30", *, form: str = "df2t") -> QuantisedSos:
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
    ref = validate_sos(sos)
    fmt = parse_format(fmt)
    table = to_form(ref, form)
    n = len(table)
    shifts = np.zeros((n, 5), dtype=np.int64)
    if fmt.kind == "float32":
        q = table.astype(np.float32).astype(float)
        if form == "df2t":  # keep integrators exact: 1 + a2 representable, a1 = -(1 + a2)
            for i, r in enumerate(ref):
                n1 = unit_poles(r[4], r[5])
                if n1 == 2:
                    q[i, 3], q[i, 4] = -2.0, 1.0
                elif n1 == 1:
                    t = float(np.float32(1.0 + r[5]))
                    q[i, 3], q[i, 4] = -t, t - 1.0
        else:
            q = _exact_integrators(q, ref, form, 1.0)
        return QuantisedSos(fmt, form, q, None, shifts, ref)
    if fmt.kind == "float64":
        return QuantisedSos(fmt, form, table.copy(), None, shifts, ref)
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
    # poles at z = 1 stay exactly at 1 (denominators are unscaled: 1 is 2**frac_bits); when -2 or
    # the adjusted a1 does not fit the word, the quantisation check reports the integrator moved
    fixed = _exact_integrators(ints, ref, form, 1 << fmt.frac_bits)
    lo_i, hi_i = round(lo * 2.0**fmt.frac_bits), round(hi * 2.0**fmt.frac_bits)
    ok = np.all((fixed >= lo_i) & (fixed <= hi_i), axis=1)
    ints[ok] = fixed[ok]
    q = ints * 2.0 ** (exps - fmt.frac_bits)
    shifts = exps
    return QuantisedSos(fmt, form, q, ints, shifts, ref)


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


def __getattr__(name: str) -> Any:
    if name == "QuantizedSos":  # the one spelling is "quantise"
        warnings.warn("QuantizedSos is deprecated; use QuantisedSos", DeprecationWarning, stacklevel=2)
        return QuantisedSos
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
