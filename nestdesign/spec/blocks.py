"""Plant and compensator blocks of a loop, and tunable parameters."""

from __future__ import annotations

from typing import Any, Literal, Mapping

from pydantic import ConfigDict, Field, ValidationError, model_validator

from nestdesign.spec.base import LOOP_ORDER, SpecModel
from nestdesign.spec.compensators import REGISTRY

__all__ = ["Tunable", "CompBlock", "PlantBlock", "PlantType"]


class Tunable(SpecModel):
    """A tunable parameter: start ``value`` and bounds ``min``/``max`` (defaults from the registry)."""

    value: float
    min: float | None = None
    max: float | None = None
    tune: bool = True

    @model_validator(mode="after")
    def _check(self) -> "Tunable":
        if self.min is not None and self.max is not None and self.min > self.max:
            raise ValueError(f"min {self.min} is above max {self.max}")
        if self.min is not None and self.value < self.min or self.max is not None and self.value > self.max:
            raise ValueError(f"value {self.value} outside [{self.min}, {self.max}]")
        return self


class CompBlock(SpecModel):
    """A compensator block: ``type`` from the registry, an optional ``name`` and its parameters."""

    model_config = ConfigDict(extra="allow", frozen=True)
    type: str
    name: str | None = None

    @model_validator(mode="after")
    def _check_params(self) -> "CompBlock":
        if self.type not in REGISTRY:
            raise ValueError(f"unknown compensator block type {self.type!r}; expected one of {sorted(REGISTRY)}")
        bt = REGISTRY[self.type]
        extra = dict(self.model_extra or {})
        unknown = set(extra) - set(bt.param_names)
        if unknown:
            raise ValueError(
                f"unknown parameter(s) {sorted(unknown)} for block {self.type!r}; expected {list(bt.param_names)}"
            )
        for p in bt.params:
            if p.name not in extra:
                if p.required:
                    raise ValueError(f"block {self.type!r} needs parameter {p.name!r}")
                continue
            v = extra[p.name]
            if p.kind == "roots":
                if not isinstance(v, list):
                    raise ValueError(f"{p.name} must be a list of roots in Hz, found {v!r}")
                continue
            if p.kind == "int":
                if not isinstance(v, int) or isinstance(v, bool) or v < 0:
                    raise ValueError(f"{p.name} must be a non-negative integer, found {v!r}")
                continue
            if isinstance(v, Mapping):
                try:
                    t = Tunable(**v)
                except ValidationError as exc:
                    raise ValueError(f"{p.name}: {exc.errors()[0]['msg']} (found {v!r})") from None
                if t.value <= 0 and p.kind in ("frequency", "q", "gain") and p.kind != "gain":
                    raise ValueError(f"{p.name} must be > 0, found {t.value!r}")
                extra[p.name] = t
            elif isinstance(v, (int, float)) and not isinstance(v, bool):
                if p.kind in ("frequency", "q") and v <= 0:
                    raise ValueError(f"{p.name} must be > 0, found {v!r}")
            elif isinstance(v, Tunable):
                pass
            else:
                raise ValueError(f"{p.name} must be a number or {{value, min, max}}, found {v!r}")
        object.__setattr__(self, "__pydantic_extra__", extra)
        return self

    @property
    def params(self) -> dict[str, Any]:
        """Parameter values as given (numbers, lists or :class:`Tunable`)."""
        return dict(self.model_extra or {})


PlantType = Literal[
    "model", "measurement", "gain", "matrix", "delay", "zoh", "decimator", "zpk", "closed_loop",
    "lowpass", "lead_lag", "notch", "integrator",
]


class PlantBlock(SpecModel):
    """One block of a plant chain (signal order).

    ``model`` (``path``: fitted plant YAML; optional ``measurement``: its raw file for the raw-data
    view), ``measurement`` (``path``: raw file used as FRD), ``gain`` (``k``), ``matrix`` (``name``
    of a top-level matrix, ``inverse``), ``delay`` (``delay_s``), ``zoh`` (``fs_hz``),
    ``decimator`` (``kind`` cic|average, ``order``, ``fs_hz`` output rate, optional
    ``input_fs_hz``), ``zpk`` (``zeros_hz``, ``poles_hz``, ``k``, ``delay_s``), ``closed_loop``
    (``loop``: inner loop name, ``function``: T|S), and fixed compensator-style blocks (``lowpass``,
    ``lead_lag``, ``notch``, ``integrator`` with their registry parameters under ``params``).
    """

    type: PlantType
    name: str | None = None
    path: str | None = None
    measurement: str | None = None
    k: float | None = None
    inverse: bool = False
    delay_s: float | None = Field(default=None, ge=0)
    fs_hz: float | None = Field(default=None, gt=0)
    input_fs_hz: float | None = Field(default=None, gt=0)
    kind: Literal["cic", "average"] | None = None
    order: int | None = Field(default=None, ge=1, le=8)
    zeros_hz: list[Any] | None = None
    poles_hz: list[Any] | None = None
    loop: str | None = None
    function: Literal["T", "S"] = "T"
    params: dict[str, float | int] | None = None

    @model_validator(mode="after")
    def _need(self) -> "PlantBlock":
        need = {
            "model": ["path"],
            "measurement": ["path"],
            "gain": ["k"],
            "matrix": ["name"],
            "delay": ["delay_s"],
            "zoh": ["fs_hz"],
            "decimator": ["fs_hz"],
            "closed_loop": ["loop"],
        }.get(self.type, [])
        missing = [n for n in need if getattr(self, n) is None]
        if missing:
            raise ValueError(f"plant block {self.type!r} needs {missing}")
        if self.type in ("lowpass", "lead_lag", "notch", "integrator"):
            bt = REGISTRY[self.type]
            p = self.params or {}
            unknown = set(p) - set(bt.param_names)
            if unknown:
                raise ValueError(f"unknown params {sorted(unknown)} for {self.type!r}; expected {list(bt.param_names)}")
            for ps in bt.params:
                if ps.required and ps.name not in p:
                    raise ValueError(f"plant block {self.type!r} needs params.{ps.name}")
        if self.type == "closed_loop" and self.loop not in LOOP_ORDER:
            raise ValueError(f"closed_loop.loop must be one of {LOOP_ORDER}, found {self.loop!r}")
        return self


