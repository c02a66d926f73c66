"""Registry of plant block types: the one place that knows what each ``type`` of plant block means.

A plant chain is a list of blocks in signal order.  Each block type (:class:`PlantBlockType`)
declares

* its **fields** (:class:`~nestdesign.spec.params.ParamSpec`), validated by the spec: a key the
  type does not use is an error naming the type and its keys;
* its **response** ``response(block, f_hz, env)`` on a frequency grid;
* its **zpk** ``zpk(block, env)`` (rad/s, with delay) where it is rational, else ``None``;
* its **sampled-data meaning** ``sampled(block)`` (:class:`Sampled`): an LTI factor, a hold, a
  decimator, an inner closed loop, a coupling matrix or raw data, with the mean delay it adds;
* ``describe(block, fmt)``, one line for the report, built with a :class:`TextFormat` (plain text
  by default; the report passes one that writes HTML);
* the files it reads: ``model_path(block)``, a fitted plant YAML (the plant that Monte-Carlo draws
  replace, the report shows and ``nestdesign run`` refits), and ``raw_path(block)``, a raw
  measurement (the raw-data view, and what ``nestdesign run`` fits: :func:`with_fitted_model`).

Analysis, tuning diagnostics, simulation set-up, Monte-Carlo draws, ``nestdesign run`` and the
report go through this registry; adding a block type is one :func:`register_plant_block` call (or
one entry below).  Compensator block types
(:data:`~nestdesign.spec.compensators.REGISTRY`) that are not plant types of their own are also
plant types with the same inline parameters (``{type: lowpass, f_hz: 838, order: 2, q: 0.96}``).

``env`` is whatever evaluates the chain (the analysis' ``NestedSystem``): blocks that need data
ask it through :class:`BlockEnv` (fitted plant files, raw measurements, inner loops).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Protocol

import numpy as np
from numpy.typing import NDArray

from nestdesign.lti.hold import decimator_response, hold_response
from nestdesign.lti.zpk import Zpk
from nestdesign.spec.compensators import REGISTRY as COMPENSATOR_REGISTRY
from nestdesign.spec.compensators import block_zpk
from nestdesign.spec.params import ParamSpec, roots_from_hz

__all__ = [
    "PlantBlockType",
    "Sampled",
    "BlockEnv",
    "TextFormat",
    "PLAIN",
    "PLANT_BLOCKS",
    "plant_block_type",
    "register_plant_block",
    "unregister_plant_block",
    "with_fitted_model",
]

ROLES = ("lti", "matrix", "inner_loop", "data")


class BlockEnv(Protocol):
    """What a block may ask of the code evaluating a chain."""

    source: str  # "model" or "raw"

    def plant_model(self, path: str) -> Any:
        """The fitted ``PlantModel`` of a plant file."""

    def raw_response(self, path: str, f_hz: NDArray) -> NDArray:
        """A measured response interpolated on ``f_hz``."""

    def inner_loop(self, loop: str, function: str, f_hz: NDArray) -> NDArray:
        """``T`` or ``S`` of an inner loop of the same axis."""


class TextFormat:
    """How ``describe`` renders the pieces of a block's description (plain text here).

    A report subclasses it to render paths as code, frequencies with prefixes, and to escape
    text for HTML; ``describe`` functions only join the pieces.
    """

    def text(self, s: str) -> str:
        """Literal text (names)."""
        return s

    def path(self, p: str) -> str:
        """A file path from the spec."""
        return p

    def hz(self, f: float) -> str:
        """A frequency in Hz."""
        return f"{f:.6g} Hz"

    def number(self, x: float) -> str:
        """A number."""
        return f"{x:.6g}"

    def roots(self, items: Any) -> str:
        """A root list in Hz (numbers or ``{f_hz, q}``)."""
        if not items:
            return "none"
        return ", ".join(f"{self.hz(it['f_hz'])} (Q {it['q']:.4g})" if isinstance(it, Mapping) else self.hz(it)
                         for it in items)


PLAIN = TextFormat()


@dataclass(frozen=True)
class Sampled:
    """Sampled-data meaning of a block.

    ``kind``: ``lti`` (a continuous factor of the plant), ``hold`` (a zero-order hold at
    ``fs_hz``), ``decimator`` (CIC/averaging of ``order`` to output rate ``fs_hz``), ``inner_loop``,
    ``matrix``, ``data`` (raw measurement, no model).  ``mean_delay_s``: the group delay the block
    adds (what a delay-only design model of the block keeps).
    """

    kind: str
    mean_delay_s: float = 0.0
    fs_hz: float | None = None
    order: int = 1


@dataclass(frozen=True)
class PlantBlockType:
    """One plant block type (see the module docstring).

    Parameters
    ----------
    name : str
        The ``type`` key in a spec.
    fields : tuple of ParamSpec
        Its keys (besides ``type``, and ``name`` unless declared here).
    doc : str
        One line for docs and the JSON schema.
    zpk : callable, optional
        ``zpk(block, env) -> Zpk`` when the block is rational (with its delay).
    response : callable, optional
        ``response(block, f_hz, env) -> ndarray``; defaults to the zpk's response.
    sampled : callable, optional
        ``sampled(block) -> Sampled``; defaults to ``Sampled("lti", zpk delay)``.
    describe : callable, optional
        ``describe(block, fmt: TextFormat) -> str``; defaults to ``"<type> (k = v, ...)"``.
    role : str
        ``lti`` (a scalar factor), ``matrix`` (couples the axes, handled by the stage algebra),
        ``inner_loop`` (closes an inner loop), ``data`` (raw measurement only).
    raw_path : callable, optional
        ``raw_path(block) -> str | None``: the raw measurement file the block reads (as written in
        the spec), or None (the default).
    model_path : callable, optional
        ``model_path(block) -> str | None``: the fitted plant file (``PlantModel`` YAML) the block
        evaluates, or None (the default).
    """

    name: str
    fields: tuple[ParamSpec, ...]
    doc: str = ""
    zpk: Callable[[Any, Any], Zpk] | None = None
    response: Callable[[Any, NDArray, Any], NDArray] | None = None
    sampled: Callable[[Any], Sampled] | None = None
    describe: Callable[[Any, TextFormat], str] | None = None
    role: str = "lti"
    raw_path: Callable[[Any], str | None] = field(default=lambda b: None)
    model_path: Callable[[Any], str | None] = field(default=lambda b: None)
    field_names: tuple[str, ...] = field(init=False)

    def __post_init__(self) -> None:
        if self.role not in ROLES:
            raise ValueError(f"plant block {self.name!r}: role {self.role!r} is not one of {ROLES}")
        if self.zpk is None and self.response is None and self.role in ("lti",):
            raise ValueError(f"plant block {self.name!r}: an lti block needs zpk or response")
        object.__setattr__(self, "field_names", tuple(f.name for f in self.fields))

    def param(self, name: str) -> ParamSpec:
        """The :class:`ParamSpec` of one field (KeyError if none)."""
        try:
            return self.fields[self.field_names.index(name)]
        except ValueError:
            raise KeyError(name) from None

    # -- behaviour, with defaults derived from the zpk -----------------------------------
    def rational(self, block: Any, env: Any = None) -> Zpk | None:
        """The block as zpk with delay (rad/s), or None when it is not rational."""
        return None if self.zpk is None else self.zpk(block, env)

    def evaluate(self, block: Any, f_hz: NDArray, env: Any = None) -> NDArray:
        """Response on ``f_hz`` (Hz)."""
        if self.response is not None:
            return self.response(block, f_hz, env)
        return self.zpk(block, env).response(np.asarray(f_hz, dtype=float))

    def sampled_meaning(self, block: Any, env: Any = None) -> Sampled:
        """The block's sampled-data meaning (:class:`Sampled`)."""
        if self.sampled is not None:
            return self.sampled(block)
        if self.role != "lti":
            return Sampled(self.role)
        z = self.rational(block, env)
        return Sampled("lti", float(z.delay_s) if z is not None else 0.0)

    def text(self, block: Any, fmt: TextFormat = PLAIN) -> str:
        """One line describing the block (for the report)."""
        if self.describe is not None:
            return self.describe(block, fmt)
        vals = ", ".join(f"{n} = {fmt.number(v) if isinstance(v, float) else fmt.text(str(v))}"
                         for n in self.field_names if (v := getattr(block, n)) is not None)
        return f"{self.name} ({vals})" if vals else self.name


# ----------------------------------------------------------------------------- block types
def _model_response(b: Any, f: NDArray, env: Any) -> NDArray:
    if env.source == "raw" and b.measurement:
        return env.raw_response(b.measurement, f)
    return env.plant_model(b.path).response(f)


def _measurement_response(b: Any, f: NDArray, env: Any) -> NDArray:
    return env.raw_response(b.path, f)


def _zpk_block(b: Any, env: Any) -> Zpk:
    return Zpk(roots_from_hz(b.zeros_hz, "zeros_hz"), roots_from_hz(b.poles_hz, "poles_hz"),
               b.k, b.delay_s)


def _decimator_delay(b: Any) -> float:
    order = 1 if b.kind == "average" else b.order
    t_in = 1.0 / b.input_fs_hz if b.input_fs_hz else 0.0
    return order * 0.5 * (1.0 / b.fs_hz - t_in)


def _decimator_sampled(b: Any) -> Sampled:
    order = 1 if b.kind == "average" else b.order
    return Sampled("decimator", _decimator_delay(b), b.fs_hz, order)


def _decimator_response(b: Any, f: NDArray, env: Any) -> NDArray:
    return decimator_response(f, b.fs_hz, 1 if b.kind == "average" else b.order, b.input_fs_hz)


_BUILTIN: list[PlantBlockType] = [
    PlantBlockType(
        "model",
        (ParamSpec("path", "path", doc="fitted plant YAML"),
         ParamSpec("measurement", "path", required=False, doc="its raw file, for the raw-data view")),
        "fitted plant model",
        zpk=lambda b, env: env.plant_model(b.path).to_zpk(),
        response=_model_response,
        sampled=lambda b: Sampled("lti"),
        describe=lambda b, fmt: f"fitted model {fmt.path(b.path)}" + (
            f", raw data {fmt.path(b.measurement)}" if b.measurement else ""),
        raw_path=lambda b: b.measurement,
        model_path=lambda b: b.path,
    ),
    PlantBlockType(
        "measurement",
        (ParamSpec("path", "path", doc="raw measurement used as FRD"),),
        "raw measurement (raw view only)",
        response=_measurement_response,
        role="data",
        describe=lambda b, fmt: f"raw measurement {fmt.path(b.path)}",
        raw_path=lambda b: b.path,
    ),
    PlantBlockType(
        "gain",
        (ParamSpec("k", "gain"),),
        "static gain",
        zpk=lambda b, env: Zpk([], [], b.k),
        describe=lambda b, fmt: f"gain {fmt.number(b.k)}",
    ),
    PlantBlockType(
        "matrix",
        (ParamSpec("name", "matrix", doc="a top-level matrix"),
         ParamSpec("inverse", "bool", False, required=False)),
        "static coupling matrix (couples the axes)",
        role="matrix",
        describe=lambda b, fmt: f"matrix {fmt.text(b.name)}" + (" (inverse)" if b.inverse else ""),
    ),
    PlantBlockType(
        "delay",
        (ParamSpec("delay_s", "delay"),),
        "pure delay",
        zpk=lambda b, env: Zpk([], [], 1.0, b.delay_s),
        describe=lambda b, fmt: f"delay {b.delay_s * 1e3:.4g} ms",
    ),
    PlantBlockType(
        "zoh",
        (ParamSpec("fs_hz", "frequency"),),
        "zero-order hold at fs_hz",
        response=lambda b, f, env: hold_response(f, b.fs_hz, "zoh"),
        sampled=lambda b: Sampled("hold", 0.5 / b.fs_hz, b.fs_hz),
        describe=lambda b, fmt: f"zero-order hold at {fmt.hz(b.fs_hz)}",
    ),
    PlantBlockType(
        "decimator",
        (ParamSpec("fs_hz", "frequency", doc="output rate"),
         ParamSpec("kind", "choice", "cic", required=False, choices=("cic", "average")),
         ParamSpec("order", "int", 1, required=False, lo=1, hi=8),
         ParamSpec("input_fs_hz", "frequency", required=False)),
        "CIC / averaging decimator to fs_hz",
        response=_decimator_response,
        sampled=_decimator_sampled,
        describe=lambda b, fmt: f"{b.kind} decimator, order {b.order}, output {fmt.hz(b.fs_hz)}",
    ),
    PlantBlockType(
        "zpk",
        (ParamSpec("zeros_hz", "roots", (), required=False),
         ParamSpec("poles_hz", "roots", (), required=False),
         ParamSpec("k", "gain", 1.0, required=False),
         ParamSpec("delay_s", "delay", 0.0, required=False)),
        "zeros, poles (Hz), gain and delay",
        zpk=_zpk_block,
        describe=lambda b, fmt: (f"zpk: zeros {fmt.roots(b.zeros_hz)}; poles {fmt.roots(b.poles_hz)}; "
                                 f"k = {fmt.number(b.k)}" + (f", delay {b.delay_s * 1e6:.4g} µs" if b.delay_s else "")),
    ),
    PlantBlockType(
        "closed_loop",
        (ParamSpec("loop", "loop", doc="an inner loop of the same axis"),
         ParamSpec("function", "choice", "T", required=False, choices=("T", "S"))),
        "an inner loop closed (its T or S)",
        response=lambda b, f, env: env.inner_loop(b.loop, b.function, f),
        role="inner_loop",
        describe=lambda b, fmt: f"inner loop closed: {b.function} of {fmt.text(b.loop)}",
    ),
]


def _from_compensator(name: str) -> PlantBlockType:
    """A fixed plant block with the parameters of a compensator block type."""
    bt = COMPENSATOR_REGISTRY[name]
    return PlantBlockType(
        name, bt.params, f"fixed {bt.doc}",
        zpk=lambda b, env: block_zpk(name, {p: getattr(b, p) for p in bt.param_names}),
    )


PLANT_BLOCKS: dict[str, PlantBlockType] = {b.name: b for b in _BUILTIN}
for _name in COMPENSATOR_REGISTRY:
    PLANT_BLOCKS.setdefault(_name, _from_compensator(_name))
COMPENSATOR_STYLE = frozenset(n for n in COMPENSATOR_REGISTRY if PLANT_BLOCKS[n].fields is COMPENSATOR_REGISTRY[n].params)
"""Plant types that share a compensator block type's parameters (``params:`` accepted, deprecated)."""


def with_fitted_model(block: Any, path: str, measurement: str) -> Any:
    """The block that replaces ``block`` once its raw data are fitted: a ``model`` block.

    Parameters
    ----------
    block : PlantBlock
        A block with raw data (``raw_path`` not None).
    path : str
        The fitted plant YAML.
    measurement : str
        The raw file it was fitted from (kept for the raw-data view).

    Returns
    -------
    PlantBlock
    """
    return block.model_copy(update={"type": "model", "path": path, "measurement": measurement})


def plant_block_type(name: str) -> PlantBlockType:
    """The registered :class:`PlantBlockType` called ``name`` (KeyError if none).

    Parameters
    ----------
    name : str
        The block type name (``"gain"``, ``"zoh"``, ...).

    Returns
    -------
    PlantBlockType
    """
    return PLANT_BLOCKS[name]


def register_plant_block(bt: PlantBlockType) -> PlantBlockType:
    """Add a plant block type; the spec schema, analysis, simulation set-up and report use it.

    Parameters
    ----------
    bt : PlantBlockType
        The new type.

    Returns
    -------
    PlantBlockType
        ``bt`` (so that it can be used as a decorator-like one-liner).

    Raises
    ------
    ValueError
        A type of that name exists already.
    """
    if bt.name in PLANT_BLOCKS:
        raise ValueError(f"plant block type {bt.name!r} is registered already")
    PLANT_BLOCKS[bt.name] = bt
    return bt


def unregister_plant_block(name: str) -> None:
    """Remove a plant block type added by :func:`register_plant_block` (tests).

    Parameters
    ----------
    name : str
        The type's name; unknown names are ignored.

    Raises
    ------
    ValueError
        For a built-in type.
    """
    if name in {b.name for b in _BUILTIN} or name in COMPENSATOR_REGISTRY:
        raise ValueError(f"plant block type {name!r} is built in")
    PLANT_BLOCKS.pop(name, None)
