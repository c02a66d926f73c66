"""Block parameters: their declaration (:class:`ParamSpec`), their validation, and root lists in Hz.

Plant and compensator blocks declare their parameters the same way and are validated by the same
code, so a value means the same thing in both places and a bad value gets the same message:
``<param>: found <value>, expected <what>``.  Numeric kinds carry ranges (positive frequencies,
positive Q, finite non-zero gains, sane magnitudes) so that nothing absurd reaches the numerics.

Roots are written in Hz (:func:`roots_from_hz`): a plain number ``f`` is a real root at
``s = -2 pi f`` (``0`` is ``s = 0``; a negative ``f`` is a right-half-plane root), a mapping
``{f_hz, q}`` or ``{f_hz, zeta}`` is a complex pair with natural frequency ``f_hz``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from nestdesign.errors import SpecError
from nestdesign.units import TWO_PI

__all__ = [
    "ParamSpec",
    "ParamError",
    "check_number",
    "q_from",
    "quadratic_roots",
    "roots_from_hz",
    "check_roots",
    "LIMITS",
]

# Sane magnitudes: wide enough for every physical loop nestdesign designs, narrow enough that the
# numerics (products of gains, exp(-s tau) on a grid, 2nd-order sections) stay finite and fast.
LIMITS: dict[str, tuple[float, float]] = {
    "gain": (1e-30, 1e30),  # |k|
    "frequency": (1e-9, 1e12),  # Hz
    "q": (1e-4, 1e6),
    "ratio": (1e-12, 1e12),
    "delay": (0.0, 1e4),  # s; a plant delay beyond ~3 h is not a control loop
    "int": (0, 64),
    "roots": (0, 64),  # number of roots in one list
}


class ParamError(ValueError):
    """A parameter value is invalid; ``path`` is the key path below the block (e.g. ``k.value``)."""

    def __init__(self, path: str, message: str) -> None:
        super().__init__(f"{path}: {message}" if path else message)
        self.path = path
        self.message = message


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def _as_number(v: Any, path: str, expected: str) -> float:
    if isinstance(v, str):
        try:
            v = float(v)  # '1e2': PyYAML 1.1 reads it as a string
        except ValueError:
            raise ParamError(path, f"found {v!r}, expected {expected}") from None
    if not _is_number(v):
        raise ParamError(path, f"found {v!r}, expected {expected}")
    try:
        x = float(v)
    except OverflowError:
        raise ParamError(path, f"found an integer of {len(str(v))} digits, expected {expected}") from None
    if not math.isfinite(x):
        raise ParamError(path, f"found {v!r}, expected a finite number ({expected})")
    return x


def check_number(kind: str, v: Any, path: str, *, lo: float | None = None, hi: float | None = None) -> float:
    """Validate one number of a parameter kind; returns it as ``float`` (``int`` for ``int``).

    Parameters
    ----------
    kind : str
        ``gain`` (finite, non-zero, ``1e-30 <= |k| <= 1e30``), ``frequency`` (Hz, ``> 0``),
        ``q`` (``> 0``), ``ratio`` (``> 0``), ``delay`` (s, ``>= 0``), ``int`` (``>= 0``),
        ``real`` (any finite number).
    v : Any
        The value as written.
    path : str
        Key path for the message.
    lo, hi : float, optional
        Override the kind's range.

    Raises
    ------
    ParamError
        ``path: found <v>, expected <range>``.
    """
    if kind == "int":
        lo_ = LIMITS["int"][0] if lo is None else lo
        hi_ = LIMITS["int"][1] if hi is None else hi
        ok = _is_number(v) and (isinstance(v, (int, np.integer)) or (math.isfinite(v) and float(v).is_integer()))
        ok = ok and lo_ <= v <= hi_
        if not ok:
            raise ParamError(path, f"found {v!r}, expected an integer in [{lo_:g}, {hi_:g}]")
        return int(v)
    if kind == "real":
        if lo is None and hi is None:
            return _as_number(v, path, "a finite number")
        lo_, hi_ = -math.inf if lo is None else lo, math.inf if hi is None else hi
        x = _as_number(v, path, f"a number in [{lo_:g}, {hi_:g}]")
        if not lo_ <= x <= hi_:
            raise ParamError(path, f"found {v!r}, expected a number in [{lo_:g}, {hi_:g}]")
        return x
    if kind == "gain":
        g_lo, g_hi = LIMITS["gain"]
        x = _as_number(v, path, f"a non-zero gain with {g_lo:g} <= |k| <= {g_hi:g}")
        if not g_lo <= abs(x) <= g_hi:
            raise ParamError(path, f"found {v!r}, expected a non-zero gain with {g_lo:g} <= |k| <= {g_hi:g}")
        return x
    base_lo, base_hi = LIMITS[kind]
    lo = base_lo if lo is None else lo
    hi = base_hi if hi is None else hi
    what = {"frequency": "a frequency in Hz", "q": "a quality factor Q", "ratio": "a ratio",
            "delay": "a delay in s"}[kind]
    rng = f"in [{lo:g}, {hi:g}]"
    x = _as_number(v, path, f"{what} {rng}")
    if not lo <= x <= hi:
        raise ParamError(path, f"found {v!r}, expected {what} {rng}")
    return x


def q_from(m: Mapping[str, Any], path: str, *, default: float | None = None) -> float | None:
    """Q from a mapping holding ``q`` or ``zeta`` (``q = 1 / (2 zeta)``); both is an error."""
    if "q" in m and "zeta" in m:
        raise ParamError(path, f"found both q ({m['q']!r}) and zeta ({m['zeta']!r}), expected one of them")
    if "zeta" in m:
        zeta = check_number("q", m["zeta"], f"{path}.zeta" if path else "zeta")
        return 1.0 / (2.0 * zeta)
    if "q" in m:
        return check_number("q", m["q"], f"{path}.q" if path else "q")
    return default


def quadratic_roots(w: float, q: float) -> list[complex]:
    """Roots of ``s^2 + w s / q + w^2`` (rad/s)."""
    disc = 1.0 - 4.0 * q * q
    if disc >= 0:
        r = np.sqrt(disc)
        return [complex(-w / (2 * q) * (1 - r)), complex(-w / (2 * q) * (1 + r))]
    im = w * np.sqrt(-disc) / (2 * q)
    return [complex(-w / (2 * q), im), complex(-w / (2 * q), -im)]


def check_roots(items: Any, path: str) -> list[Any]:
    """Validate a root list in Hz (numbers or ``{f_hz, q|zeta}``); returns it with numbers as floats.

    Raises
    ------
    ParamError
        Naming the element, e.g. ``poles_hz.0: found None, expected ...``.
    """
    expected = "a number (Hz) or {f_hz, q} / {f_hz, zeta}"
    if items is None:
        return []
    if not isinstance(items, (list, tuple)):
        raise ParamError(path, f"found {items!r}, expected a list of roots, each {expected}")
    n_max = LIMITS["roots"][1]
    if len(items) > n_max:
        raise ParamError(path, f"found {len(items)} roots, expected at most {n_max:g}")
    f_lo, f_hi = LIMITS["frequency"]
    out: list[Any] = []
    for i, it in enumerate(items):
        where = f"{path}.{i}"
        if isinstance(it, Mapping):
            bad = [k for k in it if k not in ("f_hz", "q", "zeta")]
            if bad or "f_hz" not in it or ("q" not in it and "zeta" not in it):
                raise ParamError(where, f"found {dict(it)!r}, expected {expected}")
            f = check_number("frequency", it["f_hz"], f"{where}.f_hz")
            q = q_from(it, where)
            out.append({"f_hz": f, "q": q})
        else:
            x = _as_number(it, where, expected)
            if x != 0 and not f_lo <= abs(x) <= f_hi:
                raise ParamError(where, f"found {it!r}, expected 0 or {f_lo:g} <= |f| <= {f_hi:g} Hz")
            out.append(x)
    return out


def roots_from_hz(items: Any, where: str = "roots") -> list[complex]:
    """Roots in rad/s from a root list in Hz (see the module docstring).

    Parameters
    ----------
    items : list
        Numbers ``f`` (real root at ``s = -2 pi f``) or mappings ``{f_hz, q}`` / ``{f_hz, zeta}``.
    where : str
        Key path used in error messages.

    Returns
    -------
    list of complex
        One root per number, two (a conjugate pair) per mapping.

    Raises
    ------
    SpecError
        An element that is neither form, or out of range.
    """
    try:
        checked = check_roots(items, where)
    except ParamError as exc:
        raise SpecError(str(exc)) from None
    out: list[complex] = []
    for it in checked:
        if isinstance(it, dict):
            out.extend(quadratic_roots(TWO_PI * it["f_hz"], it["q"]))
        else:
            out.append(complex(-TWO_PI * it) if it != 0 else 0j)
    return out


@dataclass(frozen=True)
class ParamSpec:
    """One parameter of a block type (compensator or plant).

    ``kind`` is one of ``gain`` (finite, non-zero, tuned in log), ``frequency`` (Hz, positive, log),
    ``q`` (positive, log; ``zeta`` is accepted in its place), ``ratio`` (positive, log; ``lo`` may
    allow 0), ``int`` (fixed integer in ``[lo, hi]``, never tuned), ``roots`` (list of roots in
    Hz, never tuned), ``delay`` (s, ``>= 0``), and the non-numeric ``path``, ``matrix`` (name of a
    top-level matrix), ``loop`` (name of an inner loop), ``bool``, ``choice`` (one of ``choices``).
    """

    name: str
    kind: str
    default: Any = None
    required: bool = True
    lower_factor: float = 0.1
    upper_factor: float = 10.0
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] = ()
    doc: str = ""

    def default_bounds(self, value: float) -> tuple[float, float]:
        """Default (min, max) tuning bounds around a start value."""
        return value * self.lower_factor, value * self.upper_factor

    @property
    def tunable(self) -> bool:
        """Whether the kind can be tuned (numbers on a log scale)."""
        return self.kind in ("gain", "frequency", "q", "ratio")

    def json_schema(self, *, tunable: bool = False) -> dict[str, Any]:
        """JSON Schema of the parameter's value (``tunable``: also ``{value, min, max, tune}``)."""
        k = self.kind
        if k in ("gain", "frequency", "q", "ratio", "delay", "real"):
            out: dict[str, Any] = {"type": "number"}
            lo, hi = (self.lo, self.hi) if k == "gain" else (
                LIMITS.get(k, (None, None))[0] if self.lo is None else self.lo,
                LIMITS.get(k, (None, None))[1] if self.hi is None else self.hi)
            if k != "gain" and lo is not None:
                out["minimum"], out["maximum"] = lo, hi
        elif k == "int":
            out = {"type": "integer", "minimum": LIMITS["int"][0] if self.lo is None else self.lo,
                   "maximum": LIMITS["int"][1] if self.hi is None else self.hi}
        elif k == "roots":
            out = {"type": "array", "maxItems": int(LIMITS["roots"][1]), "items": {"anyOf": [
                {"type": "number"},
                {"type": "object", "properties": {"f_hz": {"type": "number"}, "q": {"type": "number"},
                                                  "zeta": {"type": "number"}},
                 "required": ["f_hz"], "additionalProperties": False}]}}
        elif k == "bool":
            out = {"type": "boolean"}
        elif k == "choice":
            out = {"enum": list(self.choices)}
        else:
            out = {"type": "string", "minLength": 1}
        if tunable and self.tunable:
            out = {"anyOf": [out, {"type": "object", "properties": {
                "value": out, "min": out, "max": out, "tune": {"type": "boolean"}},
                "required": ["value"], "additionalProperties": False}]}
        if self.default is not None and self.default != ():
            out["default"] = self.default
        if self.doc:
            out["description"] = self.doc
        return out

    def check(self, v: Any, path: str | None = None) -> Any:
        """Validate a fixed value of this parameter; returns the normalised value.

        Raises
        ------
        ParamError
            ``name: found <v>, expected <what>``.
        """
        path = self.name if path is None else path
        k = self.kind
        if k in ("gain", "frequency", "q", "ratio", "delay", "int", "real"):
            return check_number(k, v, path, lo=self.lo, hi=self.hi)
        if k == "roots":
            return check_roots(v, path)
        if k == "bool":
            if not isinstance(v, bool):
                raise ParamError(path, f"found {v!r}, expected true or false")
            return v
        if k == "choice":
            if v not in self.choices:
                raise ParamError(path, f"found {v!r}, expected one of {list(self.choices)}")
            return v
        if k in ("path", "matrix", "loop", "str"):
            if not isinstance(v, str) or not v or "\x00" in v:
                what = {"path": "a file path", "matrix": "the name of a top-level matrix",
                        "loop": "the name of an inner loop", "str": "a text"}[k]
                raise ParamError(path, f"found {v!r}, expected {what}")
            return v
        raise ParamError(path, f"parameter kind {k!r} is unknown")  # pragma: no cover - declaration bug
