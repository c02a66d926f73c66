"""Compensator block responses written once for numpy *and* casadi.

The tuner needs each registry block (:mod:`nestdesign.compensators`) as a function of its
parameters that casadi can differentiate.  The formulas below use only ``+ - * /`` on the Laplace
variable ``s`` and on the parameters, so the same code evaluates

* numerically: ``s`` a complex ndarray, parameters floats (used by the brute-force benchmark and
  by consistency tests against :func:`nestdesign.compensators.block_zpk`);
* symbolically: ``s`` a :class:`CX` (a complex number held as a real/imaginary pair of casadi
  expressions), parameters casadi ``SX`` scalars.

Every block is a product of first- and second-order factors: no polynomial is ever expanded.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping

import numpy as np

from nestdesign.errors import TuningError
from nestdesign.spec.compensators import REGISTRY
from nestdesign.spec.params import roots_from_hz
from nestdesign.units import TWO_PI

__all__ = ["CX", "block_response", "compensator_response"]


class CX:
    """A complex value (or vector) as a pair ``(re, im)`` of real casadi/numpy expressions."""

    __slots__ = ("re", "im")
    __array_ufunc__ = None  # make numpy defer to our reflected operators

    def __init__(self, re: Any, im: Any = 0.0) -> None:
        self.re = re
        self.im = im

    @staticmethod
    def wrap(x: Any) -> "CX":
        """Turn a number, complex ndarray or real casadi expression into a :class:`CX`."""
        if isinstance(x, CX):
            return x
        if isinstance(x, (complex, np.complexfloating)):
            return CX(float(x.real), float(x.imag))
        if isinstance(x, np.ndarray):
            import casadi as ca  # deferred: import cost

            if np.iscomplexobj(x):
                return CX(ca.DM(np.real(x)), ca.DM(np.imag(x)))
            return CX(ca.DM(x), 0.0)
        return CX(x, 0.0)

    def __add__(self, o: Any) -> "CX":
        o = CX.wrap(o)
        return CX(self.re + o.re, self.im + o.im)

    __radd__ = __add__

    def __sub__(self, o: Any) -> "CX":
        o = CX.wrap(o)
        return CX(self.re - o.re, self.im - o.im)

    def __rsub__(self, o: Any) -> "CX":
        return CX.wrap(o) - self

    def __neg__(self) -> "CX":
        return CX(-self.re, -self.im)

    def __mul__(self, o: Any) -> "CX":
        if not isinstance(o, (CX, complex, np.complexfloating, np.ndarray)):
            return CX(self.re * o, self.im * o)
        o = CX.wrap(o)
        return CX(self.re * o.re - self.im * o.im, self.re * o.im + self.im * o.re)

    __rmul__ = __mul__

    def __truediv__(self, o: Any) -> "CX":
        if not isinstance(o, (CX, complex, np.complexfloating, np.ndarray)):
            return CX(self.re / o, self.im / o)
        o = CX.wrap(o)
        d = o.re * o.re + o.im * o.im
        return CX((self.re * o.re + self.im * o.im) / d, (self.im * o.re - self.re * o.im) / d)

    def __rtruediv__(self, o: Any) -> "CX":
        return CX.wrap(o) / self

    def __pow__(self, n: int) -> "CX":
        if not isinstance(n, (int, np.integer)) or n < 0:
            raise TypeError("CX ** n needs a non-negative integer n")
        out: Any = CX(1.0, 0.0)
        for _ in range(int(n)):
            out = out * self
        return out

    def abs2(self) -> Any:
        """``|x|^2``."""
        return self.re * self.re + self.im * self.im


def abs2(x: Any) -> Any:
    """``|x|^2`` of a :class:`CX` or a complex ndarray."""
    return x.abs2() if isinstance(x, CX) else np.abs(x) ** 2


def _w(f_hz: Any) -> Any:
    return TWO_PI * f_hz


def _pair_den(s: Any, w: Any, q: Any) -> Any:
    return s * s + s * (w / q) + w * w


def _gain(s: Any, p: Mapping[str, Any]) -> Any:
    return p["k"]


def _integrator(s: Any, p: Mapping[str, Any]) -> Any:
    n = int(p.get("n", 1) or 1)
    w0 = _w(p["f_unity_hz"]) if p.get("f_unity_hz") is not None else 1.0
    return (w0 ** n) / (s ** n)


def _pi(s: Any, p: Mapping[str, Any]) -> Any:
    return (s + _w(p["f_zero_hz"])) / s


def _lead_lag(s: Any, p: Mapping[str, Any]) -> Any:
    return (1.0 + s / _w(p["f_zero_hz"])) / (1.0 + s / _w(p["f_pole_hz"]))


def _lowpass(s: Any, p: Mapping[str, Any]) -> Any:
    w = _w(p["f_hz"])
    order = int(p.get("order", 1) or 1)
    if order == 1:
        return 1.0 / (1.0 + s / w)
    if order == 2:
        q = p.get("q")
        q = 1.0 / np.sqrt(2.0) if q is None else q
        return (w * w) / _pair_den(s, w, q)
    raise TuningError(f"lowpass order must be 1 or 2, found {order}")


def _highpass(s: Any, p: Mapping[str, Any]) -> Any:
    return s / (s + _w(p["f_hz"]))


def _notch(s: Any, p: Mapping[str, Any]) -> Any:
    w, q = _w(p["f_hz"]), p["q"]
    depth = p.get("depth", 0.0)
    if isinstance(depth, (int, float)) and depth <= 0:
        return (s * s + w * w) / _pair_den(s, w, q)
    return (s * s + s * (w * depth / q) + w * w) / _pair_den(s, w, q)


def _resonant(s: Any, p: Mapping[str, Any]) -> Any:
    w, q, g = _w(p["f_hz"]), p["q"], p["gain"]
    return (s * s + s * (w * g / q) + w * w) / _pair_den(s, w, q)


def _zpk(s: Any, p: Mapping[str, Any]) -> Any:
    out: Any = p.get("k", 1.0)
    for z in roots_from_hz(list(p.get("zeros_hz") or []), "zeros_hz"):
        out = out * (s - z)
    for r in roots_from_hz(list(p.get("poles_hz") or []), "poles_hz"):
        out = out / (s - r)
    return out


_FORMULAS: dict[str, Callable[[Any, Mapping[str, Any]], Any]] = {
    "gain": _gain,
    "integrator": _integrator,
    "pi": _pi,
    "lead_lag": _lead_lag,
    "lowpass": _lowpass,
    "highpass": _highpass,
    "notch": _notch,
    "resonant_gain": _resonant,
    "zpk": _zpk,
}

missing = set(REGISTRY) - set(_FORMULAS)
if missing:  # pragma: no cover - guards a registry extension without a tuner formula
    raise ImportError(f"nestdesign.tune.blocks has no formula for compensator blocks {sorted(missing)}")


def block_response(block_type: str, s: Any, values: Mapping[str, Any]) -> Any:
    """Response of one block at ``s`` (complex ndarray or :class:`CX`), defaults filled in."""
    bt = REGISTRY[block_type]
    full = {p.name: p.default for p in bt.params}
    full.update(values)
    return _FORMULAS[block_type](s, full)


def compensator_response(blocks: list[tuple[str, Mapping[str, Any]]], s: Any) -> Any:
    """Product of ``(type, values)`` blocks at ``s``."""
    out: Any = 1.0
    for btype, values in blocks:
        out = out * block_response(btype, s, values)
    return out
