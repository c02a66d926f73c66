"""Plant and compensator blocks of a loop, and tunable parameters.

Both kinds of block are written the same way: ``type`` plus the type's parameters inline
(``{type: lowpass, f_hz: 838, order: 2, q: 0.96}``).  The parameters a type has are declared in
its registry (:data:`~nestdesign.spec.compensators.REGISTRY`,
:data:`~nestdesign.spec.plant_blocks.PLANT_BLOCKS`); a key the type does not use is an error naming
the type and its keys, ``zeta`` is accepted wherever ``q`` is (one or the other), and a plant block
of a compensator-style type still accepts the old ``params: {...}`` form with a
:class:`~nestdesign.errors.SpecDeprecationWarning`.
"""

from __future__ import annotations

import warnings
from typing import Any, Mapping

from pydantic import ConfigDict, model_validator

from nestdesign.errors import SpecDeprecationWarning
from nestdesign.spec.base import SpecModel, spec_error
from nestdesign.spec.compensators import REGISTRY
from nestdesign.spec.params import ParamError, ParamSpec, check_number
from nestdesign.spec.plant_blocks import COMPENSATOR_STYLE, PLANT_BLOCKS, PlantBlockType
from nestdesign.spec.uncertainty import PlantUncertainty

__all__ = ["Tunable", "CompBlock", "PlantBlock", "check_block_values"]

_TUNABLE_KEYS = ("value", "min", "max", "tune")


def _raise(exc: ParamError) -> None:
    raise spec_error(exc.message, exc.path) from None


class Tunable(SpecModel):
    """A tunable parameter: start ``value`` and bounds ``min``/``max`` (defaults from the registry)."""

    value: float
    min: float | None = None
    max: float | None = None
    tune: bool = True

    @model_validator(mode="after")
    def _check(self) -> "Tunable":
        if self.min is not None and self.max is not None and self.min > self.max:
            raise spec_error(f"found min {self.min!r} above max {self.max!r}, expected min <= max", "min")
        if self.min is not None and self.value < self.min or self.max is not None and self.value > self.max:
            raise spec_error(f"found {self.value!r}, expected a start value within [min, max] = "
                             f"[{self.min}, {self.max}]", "value")
        return self


def _tunable(ps: ParamSpec, v: Mapping[str, Any], path: str) -> Tunable:
    bad = [k for k in v if k not in _TUNABLE_KEYS]
    if bad or "value" not in v:
        raise ParamError(path, f"found {dict(v)!r}, expected a number or {{value, min, max, tune}}")
    vals = {k: ps.check(v[k], f"{path}.{k}") for k in ("value", "min", "max") if v.get(k) is not None}
    tune = v.get("tune", True)
    if not isinstance(tune, bool):
        raise ParamError(f"{path}.tune", f"found {tune!r}, expected true or false")
    lo, hi = vals.get("min"), vals.get("max")
    if lo is not None and hi is not None and lo > hi:
        raise ParamError(f"{path}.min", f"found min {v['min']!r} above max {v['max']!r}, expected min <= max")
    if lo is not None and vals["value"] < lo or hi is not None and vals["value"] > hi:
        raise ParamError(f"{path}.value", f"found {v['value']!r}, expected a start value within "
                                          f"[min, max] = [{lo}, {hi}]")
    return Tunable.model_construct(value=vals["value"], min=lo, max=hi, tune=tune)


def _zeta_to_q(given: dict[str, Any], names: tuple[str, ...], path: str = "") -> None:
    """Replace ``zeta`` by ``q = 1/(2 zeta)`` in place where the type has a ``q`` parameter."""
    if "zeta" not in given or "q" not in names or "zeta" in names:
        return
    if "q" in given:
        raise ParamError(path + "zeta" if path else "zeta",
                         f"found both q ({given['q']!r}) and zeta ({given['zeta']!r}), expected one of them")
    z = given.pop("zeta")
    if isinstance(z, Mapping):
        t = dict(z)
        for k in ("value", "min", "max"):
            if t.get(k) is not None:
                t[k] = 1.0 / (2.0 * check_number("q", t[k], f"zeta.{k}"))
        if t.get("min") is not None or t.get("max") is not None:
            t["min"], t["max"] = t.get("max"), t.get("min")
        given["q"] = t
    else:
        given["q"] = 1.0 / (2.0 * check_number("q", z, "zeta"))


def check_block_values(kind: str, type_name: str, params: tuple[ParamSpec, ...],
                       given: dict[str, Any], *, tunable: bool) -> dict[str, Any]:
    """Validate the parameters of one block against its declaration; returns normalised values.

    Raises
    ------
    ParamError
        An unused key (naming the block type and its keys), a missing required one, or a bad value.
    """
    names = tuple(p.name for p in params)
    _zeta_to_q(given, names)
    unknown = [k for k in given if k not in names]
    if unknown:
        keys = ", ".join(["type", "name", *names, *(["zeta"] if "q" in names else [])])
        shown = repr(unknown[0]) if len(unknown) == 1 else f"{unknown}"
        raise ParamError(unknown[0], f"found key {shown}, which {kind} block {type_name!r} does not use; "
                                     f"expected its keys: {keys}")
    out: dict[str, Any] = {}
    for p in params:
        if p.name not in given or given[p.name] is None:
            if p.required:
                raise ParamError(p.name, f"missing; {kind} block {type_name!r} needs {p.name!r} "
                                         f"(its keys: {', '.join(names)})")
            continue
        v = given[p.name]
        if isinstance(v, Mapping) and p.kind != "roots":
            if not (tunable and p.tunable):
                raise ParamError(p.name, f"found {dict(v)!r}, expected a fixed value (a {kind} block "
                                         "parameter is not tuned)" if not tunable else
                                 f"found {dict(v)!r}, expected a fixed value ({p.kind} is never tuned)")
            out[p.name] = _tunable(p, v, p.name)
        elif isinstance(v, Tunable):
            out[p.name] = v
        else:
            out[p.name] = p.check(v)
    return out


class CompBlock(SpecModel):
    """A compensator block: ``type`` from the registry, an optional ``name`` and its parameters."""

    model_config = ConfigDict(extra="allow", frozen=True)
    type: str
    name: str | None = None

    @model_validator(mode="after")
    def _check_params(self) -> "CompBlock":
        if self.type not in REGISTRY:
            raise spec_error(f"found {self.type!r}, expected a compensator block type, one of {sorted(REGISTRY)} "
                             f"(unknown compensator block type {self.type!r})", "type")
        bt = REGISTRY[self.type]
        try:
            extra = check_block_values("compensator", self.type, bt.params, dict(self.model_extra or {}),
                                       tunable=True)
        except ParamError as exc:
            _raise(exc)
        object.__setattr__(self, "__pydantic_extra__", extra)
        return self

    @property
    def params(self) -> dict[str, Any]:
        """Parameter values as given (numbers, lists or :class:`Tunable`)."""
        return dict(self.model_extra or {})


class PlantBlock(SpecModel):
    """One block of a plant chain (signal order): ``type`` from the plant-block registry and its keys.

    Types and their keys (see :mod:`nestdesign.spec.plant_blocks`): ``model`` (``path``, optional
    ``measurement``), ``measurement`` (``path``), ``gain`` (``k``), ``matrix`` (``name`` of a
    top-level matrix, ``inverse``), ``delay`` (``delay_s``), ``zoh`` (``fs_hz``), ``decimator``
    (``kind`` cic|average, ``order``, ``fs_hz`` output rate, ``input_fs_hz``), ``zpk``
    (``zeros_hz``, ``poles_hz``, ``k``, ``delay_s``), ``closed_loop`` (``loop``, ``function``
    T|S), and every compensator block type as a fixed filter (``lowpass``, ``lead_lag``, ...).
    A key a type does not declare reads as its default (``None`` when it has none).
    """

    model_config = ConfigDict(extra="allow", frozen=True)
    type: str
    name: str | None = None
    # what the data do not pin down (Monte-Carlo, robust tuning): not part of the block's response,
    # so declared here for every type and accepted on `model` blocks only (nestdesign.spec.uncertainty)
    uncertainty: PlantUncertainty | None = None
    measurements: tuple[str, ...] | None = None

    @model_validator(mode="before")
    @classmethod
    def _inline_params(cls, data: Any) -> Any:
        if not isinstance(data, Mapping) or "params" not in data:
            return data
        t = data.get("type")
        if t not in COMPENSATOR_STYLE:
            return data  # 'params' is reported as a key the type does not use
        params = data["params"]
        if not isinstance(params, Mapping):
            raise spec_error(f"found {params!r}, expected the block's parameters (better written inline)",
                             "params")
        clash = sorted(set(params) & (set(data) - {"params"}))
        if clash:
            raise spec_error(f"found {clash} both inline and under params, expected each once", "params")
        warnings.warn(f"plant block {t!r}: 'params: {{...}}' is deprecated; write the parameters inline "
                      f"({{type: {t}, {', '.join(f'{k}: ...' for k in params)}}})",
                      SpecDeprecationWarning, stacklevel=2)
        out = {k: v for k, v in data.items() if k != "params"}
        out.update(params)
        return out

    @model_validator(mode="after")
    def _check(self) -> "PlantBlock":
        bt = PLANT_BLOCKS.get(self.type)
        if bt is None:
            raise spec_error(f"found {self.type!r}, expected a plant block type, one of {sorted(PLANT_BLOCKS)}",
                             "type")
        given = dict(self.model_extra or {})
        if "name" in bt.field_names and self.name is not None:
            given["name"] = self.name
        try:
            vals = check_block_values("plant", self.type, bt.fields, given, tunable=False)
        except ParamError as exc:
            _raise(exc)
        vals.pop("name", None)
        object.__setattr__(self, "__pydantic_extra__", vals)
        for key in ("uncertainty", "measurements"):
            if getattr(self, key) is not None and bt.model_path(self) is None:
                raise spec_error(f"found {key} on a {self.type!r} block, expected it on model blocks only",
                                 key)
        return self

    def __getattr__(self, item: str) -> Any:
        try:
            return super().__getattr__(item)
        except AttributeError:
            bt = self.block_type if item != "block_type" and "type" in self.__dict__ else None
            if bt is not None and item in bt.field_names:
                return bt.param(item).default
            raise

    @property
    def block_type(self) -> PlantBlockType | None:
        """The block's :class:`~nestdesign.spec.plant_blocks.PlantBlockType`."""
        return PLANT_BLOCKS.get(self.__dict__.get("type"))

    @property
    def role(self) -> str:
        """The type's role: ``lti``, ``matrix``, ``inner_loop`` or ``data``."""
        return self.block_type.role

    @property
    def values(self) -> dict[str, Any]:
        """Every declared key of the type with its value (defaults filled in)."""
        bt = self.block_type
        return {n: getattr(self, n) for n in bt.field_names}
