"""Registry of parametrised compensator blocks: parameters (Hz at the boundary) <-> continuous zpk.

Every block maps a dict of named parameter values to a :class:`~nestdesign.zpk.Zpk` in rad/s.  A
compensator is the product of its blocks.  The registry also declares, per block, which parameters
exist, which are required, their physical kind (``gain``, ``frequency``, ``q``, ``ratio``, ``int``)
and default tuning bounds relative to the start value, so the tuner can log-scale them.

Blocks (``type`` key in a spec):

=================  ====================================================  =========================
type               transfer function                                     parameters
=================  ====================================================  =========================
``gain``           ``k``                                                 ``k``
``integrator``     ``(w0 / s)^n``  (w0 = 2 pi f_unity_hz, default 1 rad/s)  ``n``, ``f_unity_hz``
``pi``             ``(s + wz) / s``                                      ``f_zero_hz``
``lead_lag``       ``(1 + s/wz) / (1 + s/wp)``                           ``f_zero_hz``, ``f_pole_hz``
``lowpass``        1st: ``1/(1 + s/wp)``; 2nd: ``w^2/(s^2 + w s/Q + w^2)``  ``f_hz``, ``order``, ``q``
``highpass``       1st: ``s/(s + w)``                                     ``f_hz``
``notch``          ``(s^2 + w s depth/Q + w^2)/(s^2 + w s/Q + w^2)``      ``f_hz``, ``q``, ``depth``
``resonant_gain``  ``(s^2 + w s g/Q + w^2)/(s^2 + w s/Q + w^2)``          ``f_hz``, ``q``, ``gain``
``zpk``            ``k * prod(s - z)/prod(s - p)``, roots in Hz            ``zeros_hz``, ``poles_hz``, ``k``
=================  ====================================================  =========================

``zpk`` roots are given in Hz as plain numbers ``f`` (a real root at ``s = -2 pi f``; ``0`` is
``s = 0``) or as ``{f_hz, q}`` pairs (a complex pair with natural frequency ``f_hz`` and quality ``q``).
All blocks except ``gain``/``integrator``/``zpk`` have unit gain at DC (``pi``: unit gain at high
frequency), so the loop gain lives in ``gain`` blocks and tuning stays well conditioned.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from nestdesign.errors import SpecError
from nestdesign.lti.zpk import Zpk
from nestdesign.spec.params import ParamSpec, quadratic_roots, roots_from_hz
from nestdesign.units import TWO_PI

__all__ = ["BlockType", "REGISTRY", "block_zpk", "compensator_zpk", "ParamSpec"]


def _w(f_hz: float) -> float:
    return TWO_PI * float(f_hz)


def _gain(p: Mapping[str, Any]) -> Zpk:
    return Zpk([], [], p["k"])


def _integrator(p: Mapping[str, Any]) -> Zpk:
    n = int(p["n"])
    w0 = _w(p["f_unity_hz"]) if p.get("f_unity_hz") is not None else 1.0
    return Zpk([], [0.0] * n, w0**n)


def _pi(p: Mapping[str, Any]) -> Zpk:
    return Zpk([-_w(p["f_zero_hz"])], [0.0], 1.0)


def _lead_lag(p: Mapping[str, Any]) -> Zpk:
    wz, wp = _w(p["f_zero_hz"]), _w(p["f_pole_hz"])
    return Zpk([-wz], [-wp], wp / wz)


def _lowpass(p: Mapping[str, Any]) -> Zpk:
    w = _w(p["f_hz"])
    order = int(p.get("order", 1))
    if order == 1:
        return Zpk([], [-w], w)
    if order == 2:
        q = float(p.get("q", 1 / np.sqrt(2)))
        return Zpk([], quadratic_roots(w, q), w * w)
    raise SpecError(f"lowpass order must be 1 or 2, found {order}")


def _highpass(p: Mapping[str, Any]) -> Zpk:
    return Zpk([0.0], [-_w(p["f_hz"])], 1.0)


def _biquad_ratio(w: float, q_num: float, q_den: float) -> Zpk:
    return Zpk(quadratic_roots(w, q_num), quadratic_roots(w, q_den), 1.0)


def _notch(p: Mapping[str, Any]) -> Zpk:
    q, depth = float(p["q"]), float(p.get("depth", 0.0))
    if depth <= 0:
        z = [complex(0, _w(p["f_hz"])), complex(0, -_w(p["f_hz"]))]
        return Zpk(z, quadratic_roots(_w(p["f_hz"]), q), 1.0)
    return _biquad_ratio(_w(p["f_hz"]), q / depth, q)


def _resonant(p: Mapping[str, Any]) -> Zpk:
    q, g = float(p["q"]), float(p["gain"])
    return _biquad_ratio(_w(p["f_hz"]), q / g, q)


def _zpk(p: Mapping[str, Any]) -> Zpk:
    return Zpk(
        roots_from_hz(p.get("zeros_hz", []), "zeros_hz"),
        roots_from_hz(p.get("poles_hz", []), "poles_hz"),
        p.get("k", 1.0),
    )


@dataclass(frozen=True)
class BlockType:
    """A compensator block type: its parameters and its map to zpk."""

    name: str
    params: tuple[ParamSpec, ...]
    build: Callable[[Mapping[str, Any]], Zpk]
    doc: str = ""
    param_names: tuple[str, ...] = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "param_names", tuple(p.name for p in self.params))

    def param(self, name: str) -> ParamSpec:
        """The :class:`ParamSpec` called ``name``."""
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(name)


REGISTRY: dict[str, BlockType] = {
    b.name: b
    for b in [
        BlockType("gain", (ParamSpec("k", "gain", lower_factor=1e-2, upper_factor=1e2),), _gain, "static gain"),
        BlockType(
            "integrator",
            (ParamSpec("n", "int", 1, required=False, lo=0, hi=4), ParamSpec("f_unity_hz", "frequency", None, required=False)),
            _integrator,
            "n integrators (w0/s)^n",
        ),
        BlockType("pi", (ParamSpec("f_zero_hz", "frequency"),), _pi, "PI zero (s + wz)/s"),
        BlockType(
            "lead_lag",
            (ParamSpec("f_zero_hz", "frequency"), ParamSpec("f_pole_hz", "frequency")),
            _lead_lag,
            "lead (f_zero < f_pole) or lag, unit DC gain",
        ),
        BlockType(
            "lowpass",
            (
                ParamSpec("f_hz", "frequency"),
                ParamSpec("order", "int", 1, required=False, lo=1, hi=2),
                ParamSpec("q", "q", 0.7071067811865476, required=False, lower_factor=0.3, upper_factor=3.0),
            ),
            _lowpass,
            "1st/2nd-order low-pass, unit DC gain",
        ),
        BlockType("highpass", (ParamSpec("f_hz", "frequency"),), _highpass, "1st-order high-pass"),
        BlockType(
            "notch",
            (
                ParamSpec("f_hz", "frequency", lower_factor=0.7, upper_factor=1.4),
                ParamSpec("q", "q", lower_factor=0.2, upper_factor=5.0),
                ParamSpec("depth", "ratio", 0.0, required=False, lower_factor=0.1, upper_factor=10.0, lo=0.0),
            ),
            _notch,
            "notch at f_hz with width Q and residual depth",
        ),
        BlockType(
            "resonant_gain",
            (
                ParamSpec("f_hz", "frequency", lower_factor=0.7, upper_factor=1.4),
                ParamSpec("q", "q", lower_factor=0.2, upper_factor=5.0),
                ParamSpec("gain", "ratio", lower_factor=0.1, upper_factor=10.0),
            ),
            _resonant,
            "resonant gain of `gain` at f_hz",
        ),
        BlockType(
            "zpk",
            (
                ParamSpec("zeros_hz", "roots", (), required=False),
                ParamSpec("poles_hz", "roots", (), required=False),
                ParamSpec("k", "gain", 1.0, required=False),
            ),
            _zpk,
            "generic zpk, roots in Hz",
        ),
    ]
}


def block_zpk(block_type: str, values: Mapping[str, Any]) -> Zpk:
    """Zpk of one block from its parameter values (defaults filled in)."""
    bt = REGISTRY[block_type]
    full = {p.name: p.default for p in bt.params}
    full.update(values)
    return bt.build(full)


def compensator_zpk(blocks: list[tuple[str, Mapping[str, Any]]]) -> Zpk:
    """Product of blocks given as ``(type, values)`` pairs."""
    out = Zpk([], [], 1.0)
    for btype, values in blocks:
        out = out * block_zpk(btype, values)
    return out
