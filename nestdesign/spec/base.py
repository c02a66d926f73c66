"""Shared pieces of the spec schema: the pydantic base, value types with ranges, the loop order.

Every number in a spec is checked at the boundary: finite, in a sane range, with the unit its key
names (``_hz``, ``_s``, ``_db``, ``_deg``).  The types below carry those ranges so that each model
declares them once; a value out of range is reported as ``key.path: found <v>, expected <range>``.
"""

from __future__ import annotations

import math
from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, ConfigDict, Field
from pydantic_core import PydanticCustomError

from nestdesign.errors import SpecError

__all__ = [
    "SpecModel",
    "spec_error",
    "SPEC_SCHEMA",
    "SPEC_SCHEMA_VERSION",
    "LOOP_ORDER",
    "Hz",
    "Band",
    "Db",
    "Seconds",
    "Duration",
    "Factor",
    "Positive",
    "Seed",
    "Count",
    "MAX_HZ",
    "MAX_DB",
]

SPEC_SCHEMA = "nestdesign-spec"
SPEC_SCHEMA_VERSION = 1
LOOP_ORDER = ("ass", "dws", "aocs")

MAX_HZ = 1e12
MAX_DB = 400.0  # |x| in dB: 1e20 in magnitude
MAX_FACTOR = 1e30


def spec_error(message: str, path: str = "") -> PydanticCustomError:
    """A validation error in the project's own words; ``path`` extends the key path."""
    return PydanticCustomError("nestdesign", "{msg}", {"msg": message, "path": path})


class SpecModel(BaseModel):
    """Base of every spec model: frozen, unknown keys are errors, numbers must be finite."""

    model_config = ConfigDict(extra="forbid", frozen=True, arbitrary_types_allowed=True, allow_inf_nan=False)


def per_axis(value: Any, axis: str, key: str) -> Any:
    """``value`` for ``axis``: the one value, or the axis' entry of a mapping axis -> value
    (``key`` names the spec key in the error when the mapping has no such axis)."""
    if not isinstance(value, dict):
        return value
    if axis not in value:  # the spec's cross-checks refuse this at load time
        raise SpecError(f"{key}: no entry for axis {axis!r} (have {sorted(value)})")
    return value[axis]


def _ordered_band(v: tuple[float, float]) -> tuple[float, float]:
    if not v[0] < v[1]:
        what = "an empty" if v[0] == v[1] else "a reversed"
        raise spec_error(f"found {what} band [{v[0]:g}, {v[1]:g}], expected [low, high] with low < high")
    return v


def _factor(v: float) -> float:
    if v != 0 and not 1.0 / MAX_FACTOR <= abs(v) <= MAX_FACTOR:
        raise spec_error(f"found {v!r}, expected 0 or {1 / MAX_FACTOR:g} <= |x| <= {MAX_FACTOR:g}")
    return v


def _finite(v: float) -> float:
    if not math.isfinite(v):  # pragma: no cover - allow_inf_nan=False catches it first
        raise spec_error(f"found {v!r}, expected a finite number")
    return v


Hz = Annotated[float, Field(gt=0, le=MAX_HZ)]
"""A frequency in Hz: > 0 and at most 1e12."""
Band = Annotated[tuple[Hz, Hz], AfterValidator(_ordered_band)]
"""A frequency band ``[low, high]`` in Hz with ``0 < low < high``."""
Db = Annotated[float, Field(ge=-MAX_DB, le=MAX_DB)]
"""A level in dB within +-400 dB."""
Seconds = Annotated[float, Field(ge=0, le=1e4)]
"""A delay or time constant in s, in [0, 1e4]."""
Duration = Annotated[float, Field(gt=0, le=1e9)]
"""A simulated duration in s, in (0, 1e9]."""
Factor = Annotated[float, AfterValidator(_factor)]
"""A finite factor, 0 or 1e-30 <= |x| <= 1e30."""
Positive = Annotated[float, Field(gt=0, le=MAX_FACTOR), AfterValidator(_finite)]
"""A positive finite number up to 1e30."""
Seed = Annotated[int, Field(ge=0, le=2**32 - 1)]
"""A random seed (numpy accepts 0 .. 2**32-1)."""
Count = Annotated[int, Field(ge=0, le=10_000)]
"""A small non-negative count."""
