"""Shared pieces of the spec schema: the frozen, extra-forbidding pydantic base and the loop order."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict

__all__ = ["SpecModel", "SPEC_SCHEMA", "SPEC_SCHEMA_VERSION", "LOOP_ORDER"]

SPEC_SCHEMA = "nestdesign-spec"
SPEC_SCHEMA_VERSION = 1
LOOP_ORDER = ("ass", "dws", "aocs")


class SpecModel(BaseModel):
    """Base of every spec model: frozen, unknown keys are errors."""

    model_config = ConfigDict(extra="forbid", frozen=True, arbitrary_types_allowed=True)
