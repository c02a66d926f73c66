"""Loop goals and tuner options."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, field_validator, model_validator

from nestdesign.spec.base import SpecModel

__all__ = ["UgfRange", "SBound", "Goals", "Objective", "Tuning"]


class UgfRange(SpecModel):
    """UGF goal: a ``target`` (with relative ``tolerance``) or a ``[min, max]`` range, Hz."""

    target: float | None = Field(default=None, gt=0)
    tolerance: float = Field(default=0.01, gt=0, lt=1)
    min: float | None = Field(default=None, gt=0)
    max: float | None = Field(default=None, gt=0)

    @model_validator(mode="after")
    def _one(self) -> "UgfRange":
        if self.target is None and self.min is None and self.max is None:
            raise ValueError("ugf_hz needs target or min/max")
        if self.min is not None and self.max is not None and self.min >= self.max:
            raise ValueError(f"ugf_hz.min {self.min} must be below max {self.max}")
        return self

    def bounds(self) -> tuple[float, float]:
        """(low, high) in Hz."""
        if self.target is not None:
            return self.target * (1 - self.tolerance), self.target * (1 + self.tolerance)
        return self.min or 0.0, self.max or float("inf")


class SBound(SpecModel):
    """Upper bound on |S| (or |T| with ``function: T``) at one frequency or over a band."""

    f_hz: float | None = Field(default=None, gt=0)
    band_hz: tuple[float, float] | None = None
    max_db: float
    function: Literal["S", "T"] = "S"

    @model_validator(mode="after")
    def _one(self) -> "SBound":
        if (self.f_hz is None) == (self.band_hz is None):
            raise ValueError("give exactly one of f_hz or band_hz")
        return self


class Goals(SpecModel):
    """Loop goals (checked by ``analyze``, enforced by ``tune``)."""

    ugf_hz: float | UgfRange | None = None
    pm_min_deg: float | None = Field(default=None, ge=0, le=90)
    gm_min_db: float | None = Field(default=None, ge=0)
    modulus_margin_min: float | None = Field(default=None, gt=0, le=1)
    s_peak_max_db: float | None = None
    s_bounds: tuple[SBound, ...] = ()
    soft: tuple[str, ...] = ()

    @field_validator("ugf_hz", mode="before")
    @classmethod
    def _ugf(cls, v: Any) -> Any:
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            return UgfRange(target=float(v))
        if isinstance(v, (list, tuple)) and len(v) == 2:
            return UgfRange(min=float(v[0]), max=float(v[1]))
        return v

    @field_validator("soft")
    @classmethod
    def _soft(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        allowed = {"ugf_hz", "pm_min_deg", "gm_min_db", "modulus_margin_min", "s_peak_max_db", "s_bounds"}
        bad = set(v) - allowed
        if bad:
            raise ValueError(f"soft goals {sorted(bad)} unknown; expected some of {sorted(allowed)}")
        return v


class Objective(SpecModel):
    """Tuning objective."""

    type: Literal["max_low_freq_gain", "min_pointing_rms", "min_ttl"] = "max_low_freq_gain"
    band_hz: tuple[float, float] | None = None
    loops: tuple[str, ...] | None = None


class Tuning(SpecModel):
    """Tuner options."""

    objective: Objective = Objective()
    backend: Literal["auto", "casadi", "cvxpy"] = "auto"
    starts: int = Field(default=4, ge=1, le=200)
    seed: int = 0
    sequential: bool = False


