"""Loop goals and tuner options."""

from __future__ import annotations

import contextlib
from typing import Any, Literal

from pydantic import Field, field_validator, model_validator

from nestdesign.spec.base import Band, Db, Hz, Seed, SpecModel, spec_error
from nestdesign.spec.uncertainty import RobustTuning

__all__ = ["UgfRange", "SBound", "LBound", "Goals", "GainAt", "Objective", "Tuning"]


class UgfRange(SpecModel):
    """UGF goal: a ``target`` (with relative ``tolerance``) or a ``[min, max]`` range, Hz."""

    target: Hz | None = None
    tolerance: float = Field(default=0.01, gt=0, lt=1)
    min: Hz | None = None
    max: Hz | None = None

    @model_validator(mode="after")
    def _one(self) -> "UgfRange":
        if self.target is None and self.min is None and self.max is None:
            raise spec_error("found none of target, min, max; expected a target or a [min, max] range")
        if self.target is not None and (self.min is not None or self.max is not None):
            raise spec_error("found both target and min/max, expected one of them")
        if self.min is not None and self.max is not None and self.min >= self.max:
            what = "an empty" if self.min == self.max else "a reversed"
            raise spec_error(f"found {what} range [{self.min:g}, {self.max:g}], expected [min, max] with min < max")
        return self

    def bounds(self) -> tuple[float, float]:
        """(low, high) in Hz."""
        if self.target is not None:
            return self.target * (1 - self.tolerance), self.target * (1 + self.tolerance)
        return self.min or 0.0, self.max or float("inf")


class _Bound(SpecModel):
    """A bound in dB at one frequency (``f_hz``) or over a band (``band_hz``).

    ``max_db``: the response stays at or below it (the largest value on the band counts);
    ``min_db``: at or above it (the smallest value counts).  Exactly one of each pair.
    """

    f_hz: Hz | None = None
    band_hz: Band | None = None
    max_db: Db | None = None
    min_db: Db | None = None

    @model_validator(mode="after")
    def _one(self) -> "_Bound":
        if (self.f_hz is None) == (self.band_hz is None):
            raise spec_error("found " + ("both f_hz and band_hz" if self.f_hz is not None else "neither f_hz nor band_hz")
                             + ", expected exactly one of them")
        if (self.max_db is None) == (self.min_db is None):
            raise spec_error("found " + ("both max_db and min_db" if self.max_db is not None else "neither max_db nor min_db")
                             + ", expected exactly one of max_db (upper bound) or min_db (lower bound)")
        return self

    @property
    def sense(self) -> str:
        """``"max"`` for an upper bound, ``"min"`` for a lower bound."""
        return "max" if self.max_db is not None else "min"

    @property
    def limit_db(self) -> float:
        """The bound in dB (``max_db`` or ``min_db``)."""
        return float(self.max_db if self.max_db is not None else self.min_db)


class SBound(_Bound):
    """Bound on |S| (or |T| with ``function: T``) at one frequency or over a band."""

    function: Literal["S", "T"] = "S"


class LBound(_Bound):
    """Bound on the open-loop gain |L| at one frequency or over a band."""


class Goals(SpecModel):
    """Loop goals (checked by ``analyze``, enforced by ``tune``)."""

    ugf_hz: UgfRange | None = None
    pm_min_deg: float | None = Field(default=None, ge=0, le=90)
    gm_min_db: float | None = Field(default=None, ge=0, le=400)
    modulus_margin_min: float | None = Field(default=None, gt=0, le=1)
    s_peak_max_db: Db | None = None
    s_bounds: tuple[SBound, ...] = ()
    l_bounds: tuple[LBound, ...] = ()
    #: False (default): every gain crossover of the loop must lie in the ``ugf_hz`` range
    allow_extra_crossovers: bool = False
    #: every local maximum of |L| above the UGF stays at least this far below unity (dB)
    gain_stabilised_min_db: float | None = Field(default=None, gt=0, le=400)
    soft: tuple[str, ...] = ()

    @field_validator("ugf_hz", mode="before")
    @classmethod
    def _ugf(cls, v: Any) -> Any:
        if isinstance(v, str):
            with contextlib.suppress(ValueError):
                v = float(v)  # '1e2': PyYAML 1.1 reads it as a string
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            return {"target": v}
        if isinstance(v, (list, tuple)):
            if len(v) != 2 or any(x is None for x in v):
                raise spec_error(f"found {list(v)!r}, expected [min, max] in Hz (or {{max: ...}} for no lower bound)")
            return {"min": v[0], "max": v[1]}
        if v is None or isinstance(v, (dict, UgfRange)):
            return v
        raise spec_error(f"found {v!r}, expected a frequency in Hz, [min, max] or {{target, tolerance}}")

    @field_validator("soft")
    @classmethod
    def _soft(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        allowed = {"ugf_hz", "pm_min_deg", "gm_min_db", "modulus_margin_min", "s_peak_max_db", "s_bounds",
                   "l_bounds", "gain_stabilised_min_db"}
        bad = set(v) - allowed
        if bad:
            raise spec_error(f"found unknown goal(s) {sorted(bad)}, expected some of {sorted(allowed)}")
        return v


class GainAt(SpecModel):
    """One frequency (Hz) at which the objective maximises |L|."""

    f_hz: Hz


class Objective(SpecModel):
    """Tuning objective (what each computes: ``docs/usage/tune.md``).

    ``max_low_freq_gain`` maximises the geometric-mean |L| over ``band_hz`` (default: the decade
    below the UGF range), or |L| at one frequency with ``max_gain_at: {f_hz: ...}``;
    ``min_pointing_rms`` / ``min_ttl`` minimise a band-limited rms of the pointing budget.
    """

    type: Literal["max_low_freq_gain", "min_pointing_rms", "min_ttl"] = "max_low_freq_gain"
    band_hz: Band | None = None
    max_gain_at: GainAt | None = None
    loops: tuple[str, ...] | None = None

    @model_validator(mode="after")
    def _gain_at(self) -> "Objective":
        if self.max_gain_at is not None:
            if self.type != "max_low_freq_gain":
                raise ValueError(f"max_gain_at: only with type max_low_freq_gain, found type {self.type}")
            if self.band_hz is not None:
                raise ValueError("give band_hz (geometric mean over a band) or max_gain_at (one frequency), "
                                 "not both")
        return self


class Tuning(SpecModel):
    """Tuner options: the objective, the backend, the number of starts, the seed, sequential stages."""

    objective: Objective = Objective()
    backend: Literal["auto", "casadi", "cvxpy"] = "auto"
    starts: int = Field(default=4, ge=1, le=200)
    seed: Seed = 0
    sequential: bool = False
    robust: RobustTuning | None = None  # see nestdesign.spec.uncertainty


