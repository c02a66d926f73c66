"""Spec keys that say what the measurements do not pin down, and how robust tuning uses it.

Per ``model`` plant block::

    uncertainty: fit                       # draw from the fit's parameter covariance
    uncertainty: {fit: true, gain: {rel: 0.05}, delay_s: {abs: 2.0e-6}}
    uncertainty: {f_hz: {rel: 0.02}, q: {rel: 0.2}}   # every root's natural frequency / Q
    measurements: [../plants/dws_fsm_h_day2.txt, ...]  # alternative sweeps of the same plant

A draw picks one of the sweeps (the nominal file and each alternative, fitted at the nominal
model's order), then, with ``fit``, draws its parameters from that fit's covariance, then applies
the ranges.  With ``uncertainty: {sweeps: raw}`` the alternative sweeps are used as measured (no
fit): a draw that picks one analyses the loops whose chain holds the block on their raw-data view
with that sweep in place of the block's ``measurement`` (which the block must have); a draw that
picks the nominal model applies ``fit`` and the ranges as above.  A range is a half-width around the nominal: ``rel`` (relative) or ``abs`` (units of
the key), uniform by default or ``distribution: normal`` (the half-width is then 1 sigma); a
``value`` replaces the nominal value where the key is one number (``gain``, ``delay_s``).

Per matrix (``matrices.<name>``)::

    uncertainty: fit            # each element ~ N(fit, sigma) from the fit-matrix file
    uncertainty: {rel: 0.01}    # each element within +-1 %

Only the physical uses of a matrix are drawn; ``inverse: true`` blocks (the decoupling the
controller implements) keep the nominal value.

Robust tuning (``tuning.robust``)::

    robust: {samples: 16, yield: 0.95, seed: 1}     # scenario constraints over 16 draws
    robust: {source: measurements}                   # worst case over the listed sweeps

``augment`` fresh draws (seed ``seed + 2``) test each design that meets its scenarios; when their
yield is below the aim, the failed ones join the scenarios.  ``retune_starts`` local solves
re-tune from the previous design after each back-off.  The yield is verified on
``verify_samples`` further draws (seed ``seed + 1``), never used in the tuning.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, model_validator

from nestdesign.spec.base import SpecModel

__all__ = ["Range", "PlantUncertainty", "MatrixUncertainty", "RobustTuning"]


class Range(SpecModel):
    """A half-width around the nominal (or ``value``): ``rel`` or ``abs``, uniform or normal."""

    value: float | None = None
    rel: float | None = Field(default=None, gt=0)
    abs: float | None = Field(default=None, gt=0)
    distribution: Literal["uniform", "normal"] = "uniform"

    @model_validator(mode="after")
    def _one(self) -> "Range":
        if (self.rel is None) == (self.abs is None):
            raise ValueError("give exactly one of rel (relative half-width) or abs (absolute half-width)")
        return self

    def half_width(self, nominal: float) -> float:
        """Absolute half-width around ``nominal``."""
        return float(self.abs) if self.abs is not None else float(self.rel) * abs(nominal)


def _fit_shorthand(data: Any) -> Any:
    if data == "fit":
        return {"fit": True}
    if isinstance(data, str):
        raise ValueError("expected 'fit' or a mapping of ranges")
    return data


class PlantUncertainty(SpecModel):
    """Uncertainty of a ``model`` plant block (see module docstring)."""

    fit: bool = False
    gain: Range | None = None
    delay_s: Range | None = None
    f_hz: Range | None = None
    q: Range | None = None
    sweeps: Literal["fit", "raw"] = "fit"

    @model_validator(mode="before")
    @classmethod
    def _shorthand(cls, data: Any) -> Any:
        return _fit_shorthand(data)

    @model_validator(mode="after")
    def _check(self) -> "PlantUncertainty":
        for key in ("f_hz", "q"):
            r = getattr(self, key)
            if r is not None and r.value is not None:
                raise ValueError(f"{key}.value: a root range applies to every root around its own nominal; "
                                 "give rel or abs only")
        if not (self.fit or self.gain or self.delay_s or self.f_hz or self.q or self.sweeps == "raw"):
            raise ValueError("says nothing is uncertain: give fit: true, a range or sweeps: raw")
        return self


class MatrixUncertainty(SpecModel):
    """Uncertainty of a matrix: ``fit`` (element sigma of the fit-matrix file) or an elementwise range."""

    fit: bool = False
    rel: float | None = Field(default=None, gt=0)
    abs: float | None = Field(default=None, gt=0)
    distribution: Literal["uniform", "normal"] = "uniform"

    @model_validator(mode="before")
    @classmethod
    def _shorthand(cls, data: Any) -> Any:
        return _fit_shorthand(data)

    @model_validator(mode="after")
    def _check(self) -> "MatrixUncertainty":
        if self.fit + (self.rel is not None) + (self.abs is not None) != 1:
            raise ValueError("give exactly one of fit, rel or abs")
        return self


class RobustTuning(SpecModel):
    """``tuning.robust``: tune over scenarios so every hard goal holds on each of them."""

    source: Literal["draws", "measurements"] = "draws"
    samples: int = Field(default=16, ge=1, le=512)
    yield_: float = Field(default=0.95, gt=0, le=1, alias="yield")
    seed: int = 1
    verify_samples: int = Field(default=200, ge=10, le=100000)
    augment: int = Field(default=64, ge=0, le=100000)
    retune_starts: int = Field(default=1, ge=1, le=64)
