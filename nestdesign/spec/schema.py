"""YAML spec of nested loops, goals and requirements -> validated, frozen spec objects.

A spec describes, per axis (e.g. ``h`` and ``v``), the nested loops innermost first — ``ass``
(FSM position loop), ``dws`` (DWS -> FSM setpoint), ``aocs`` (FSM angle -> hexapod / attitude) —
each with its plant as a chain of blocks, its controller rate ``fs_hz`` and computation delay, its
compensator as parametrised blocks (fixed or tunable), and goals; plus top-level requirements
(pointing-error mask, disturbance and noise ASDs with the path they take through the loops).

Overrides: a file may start with ``+inherit: base.yaml`` (path relative to the file); its mapping
is merged recursively over the base, and a ``null`` value deletes a key (``aocs: null`` removes a
loop).  On the CLI, ``--set key.path=value`` (value parsed as YAML) is applied last.

Errors are :class:`~nestdesign.errors.SpecError` whose message reads
``file: key.path: what was expected (found value)``.  Unknown keys are errors.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Literal

from pydantic import ConfigDict, Field, model_validator

from nestdesign.errors import SpecError
from nestdesign.spec.base import LOOP_ORDER, SPEC_SCHEMA, SPEC_SCHEMA_VERSION, Factor, Hz, SpecModel, spec_error
from nestdesign.spec.blocks import CompBlock, PlantBlock, Tunable
from nestdesign.spec.compensators import REGISTRY
from nestdesign.spec.plant_blocks import PLANT_BLOCKS
from nestdesign.spec.goals import Goals, Objective, SBound, Tuning, UgfRange
from nestdesign.spec.requirements import (
    TTL,
    AsdSpec,
    Hexapod,
    Jitter,
    Mask,
    Pointing,
    Requirements,
    Simulation,
    Source,
)
from nestdesign.spec.uncertainty import MatrixUncertainty

__all__ = [
    "Spec",
    "LoopSpec",
    "AxisSpec",
    "MatrixSpec",
    "Discretization",
    "json_schema",
    # defined in the sibling modules, re-exported here for the schema's readers
    "Tunable", "CompBlock", "PlantBlock", "Goals", "UgfRange", "SBound", "Objective",
    "Tuning", "AsdSpec", "Source", "Mask", "Pointing", "TTL", "Requirements", "Hexapod", "Jitter",
    "Simulation", "SPEC_SCHEMA", "SPEC_SCHEMA_VERSION", "LOOP_ORDER",
]


MAX_DELAY_SAMPLES = 100.0
"""Largest computation delay (samples) a loop may declare; real controllers have 0-2."""
MAX_DELAY_TURNS = 2.0e4
"""Largest delay x top analysis frequency (phase turns): 2e4 (a 0.2 s delay on the default continuous
band to 100 kHz) analyses in ~1 s; 1e5 took minutes on a loaded machine."""
DEFAULT_CONTINUOUS_F_MAX_HZ = 1e5
"""Top of the analysis band of a continuous loop without f_max_hz (as ``NestedSystem.loop_band``)."""


class Discretization(SpecModel):
    """How the loop's controller is discretised at ``fs_hz``."""

    method: Literal["tustin_prewarp", "tustin", "matched", "zoh"] = "tustin_prewarp"
    prewarp_hz: Hz | None = None


class LoopSpec(SpecModel):
    """One loop of one axis."""

    fs_hz: Hz | None = None
    computation_delay_samples: float = Field(default=0.0, ge=0, le=MAX_DELAY_SAMPLES)
    hold: Literal["zoh", "none"] = "zoh"
    plant: tuple[PlantBlock, ...]
    compensator: tuple[CompBlock, ...] = ()
    goals: Goals = Goals()
    discretization: Discretization = Discretization()
    f_min_hz: Hz | None = None
    f_max_hz: Hz | None = None
    description: str = ""

    @model_validator(mode="after")
    def _band(self) -> "LoopSpec":
        if self.f_min_hz is not None and self.f_max_hz is not None and not self.f_min_hz < self.f_max_hz:
            raise spec_error(f"found f_min_hz {self.f_min_hz:g} >= f_max_hz {self.f_max_hz:g}, "
                             "expected f_min_hz < f_max_hz", "f_min_hz")
        if self.fs_hz is not None and self.f_max_hz is not None and self.f_max_hz > self.fs_hz / 2:
            raise spec_error(f"found {self.f_max_hz:g}, expected at most the Nyquist frequency "
                             f"{self.fs_hz / 2:g} Hz of fs_hz {self.fs_hz:g}", "f_max_hz")
        if not self.plant:
            raise spec_error("found an empty plant chain, expected at least one block", "plant")
        self._check_delay_turns()
        return self

    def plant_delay_s(self) -> float:
        """Sum of the plant blocks' mean delays (their sampled-data meaning, plant-block registry):
        a rational block's delay, half a sample of a hold, a decimator's group delay; a block whose
        delay needs its data files (a fitted model, an inner closed loop) adds none."""
        tau = 0.0
        for b in self.plant:
            try:
                tau += b.block_type.sampled_meaning(b).mean_delay_s
            except (AttributeError, TypeError):  # a block whose delay needs its data files: not counted
                continue
        return tau

    def _check_delay_turns(self) -> None:
        """Bounded work: the analysis grid follows every phase turn of the loop's delay."""
        f_max = self.f_max_hz or (self.fs_hz / 2 if self.fs_hz else DEFAULT_CONTINUOUS_F_MAX_HZ)
        tau = (self.computation_delay_samples / self.fs_hz if self.fs_hz else 0.0) + self.plant_delay_s()
        if tau * f_max > MAX_DELAY_TURNS:
            raise spec_error(f"found a total delay of {tau:.6g} s (computation delay and plant delays), "
                             f"{tau * f_max:.3g} phase turns up to {f_max:.6g} Hz; expected at most "
                             f"{MAX_DELAY_TURNS:g} turns (the analysis resolves each): lower the delay or "
                             "set f_max_hz", "plant")


class AxisSpec(SpecModel):
    """The nested loops of one axis, innermost first."""

    ass: LoopSpec | None = None
    dws: LoopSpec | None = None
    aocs: LoopSpec | None = None

    def loops(self) -> list[tuple[str, LoopSpec]]:
        """(name, loop) pairs present, innermost first."""
        return [(n, getattr(self, n)) for n in LOOP_ORDER if getattr(self, n) is not None]


class MatrixSpec(SpecModel):
    """A static matrix: literal ``value`` (rows) or ``path`` to a ``fit-matrix`` YAML."""

    value: tuple[tuple[Factor, ...], ...] | None = None
    path: str | None = None
    description: str = ""
    uncertainty: MatrixUncertainty | None = None  # see nestdesign.spec.uncertainty

    @model_validator(mode="after")
    def _one(self) -> "MatrixSpec":
        if self.uncertainty is not None and self.uncertainty.fit and self.path is None:
            raise ValueError("uncertainty: fit needs a fitted matrix file (path), not a literal value")
        if (self.value is None) == (self.path is None):
            raise spec_error("found " + ("both value and path" if self.value is not None else "neither value nor path")
                             + ", expected exactly one of them")
        if self.value is not None and (not self.value or len({len(r) for r in self.value}) != 1
                                       or len(self.value) != len(self.value[0])):
            raise spec_error(f"found rows of lengths {[len(r) for r in self.value]}, expected a square matrix",
                             "value")
        return self


class Spec(SpecModel):
    """A validated nestdesign spec (see module docstring)."""

    schema_: Literal["nestdesign-spec"] = Field(default=SPEC_SCHEMA, alias="schema")
    schema_version: Literal[1] = 1
    name: str = "spec"
    description: str = ""
    axes: dict[str, AxisSpec]
    matrices: dict[str, MatrixSpec] = {}
    requirements: Requirements = Requirements()
    tuning: Tuning = Tuning()
    simulation: Simulation = Simulation()
    # filled by load_spec, not by the user:
    source_path: str | None = Field(default=None, exclude=True)
    resolved_sha256: str | None = Field(default=None, exclude=True)

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)

    @model_validator(mode="after")
    def _cross(self) -> "Spec":
        if not self.axes:
            raise spec_error("found no axis, expected at least one", "axes")
        for ax, axis in self.axes.items():
            names = [n for n, _ in axis.loops()]
            for lname, loop in axis.loops():
                for i, b in enumerate(loop.plant):
                    for ps in b.block_type.fields:
                        v = getattr(b, ps.name)
                        where = f"axes.{ax}.{lname}.plant.{i}.{ps.name}"
                        if ps.kind == "matrix" and v not in self.matrices:
                            raise spec_error(f"found matrix {v!r}, which is not defined under matrices; "
                                             f"expected one of {sorted(self.matrices)}", where)
                        if ps.kind == "loop" and (v not in names or LOOP_ORDER.index(v) >= LOOP_ORDER.index(lname)):
                            raise spec_error(f"found {v!r}, expected an inner loop of axis {ax!r} "
                                             f"(it must be an inner loop; present: {names})", where)
        pt = self.requirements.pointing
        if pt is not None and isinstance(pt.rms_band_hz, dict) and set(pt.rms_band_hz) != set(self.axes):
            raise spec_error(f"found bands for axes {sorted(pt.rms_band_hz)}, expected one per axis "
                             f"{sorted(self.axes)} (or one band for all)", "requirements.pointing.rms_band_hz")
        k = self.simulation.dws_offset_coupling
        if isinstance(k, dict) and not set(self.axes) <= set(k):
            raise spec_error(f"found entries for axes {sorted(k)}, expected every axis {sorted(self.axes)} "
                             "(or one value for all)", "simulation.dws_offset_coupling")
        return self

    def base_dir(self) -> Path:
        """Folder that relative paths in the spec refer to."""
        return Path(self.source_path).parent if self.source_path else Path.cwd()

    def resolve_path(self, p: str) -> Path:
        """A path from the spec, relative to the spec's folder."""
        q = Path(p)
        return q if q.is_absolute() else self.base_dir() / q

    def loop_names(self) -> list[str]:
        """Dotted names ``axis.loop`` of every loop, axis by axis, innermost first."""
        return [f"{a}.{n}" for a, ax in self.axes.items() for n, _ in ax.loops()]

    def loop(self, dotted: str) -> LoopSpec:
        """The loop called ``axis.loop``."""
        a, _, n = dotted.partition(".")
        try:
            lp = getattr(self.axes[a], n)
        except (KeyError, AttributeError):
            lp = None
        if lp is None:
            raise SpecError(f"{self.source_path or 'spec'}: no loop {dotted!r} (have {self.loop_names()})")
        return lp

    def to_yaml_dict(self) -> dict[str, Any]:
        """The resolved spec as plain data (what ``nestdesign show`` prints)."""
        return json.loads(self.model_dump_json(by_alias=True, exclude_none=True))


def json_schema() -> dict[str, Any]:
    """JSON Schema of the spec format (for editors)."""
    schema = Spec.model_json_schema(by_alias=True)
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "nestdesign spec"
    props = schema.get("properties", {})
    props.pop("source_path", None)
    props.pop("resolved_sha256", None)
    props["+inherit"] = {"type": "string", "description": "base spec file merged under this one"}
    defs = schema.get("$defs", {})
    for def_name, registry, tunable in (("PlantBlock", {n: (b.fields, b.doc) for n, b in PLANT_BLOCKS.items()}, False),
                                        ("CompBlock", {n: (b.params, b.doc) for n, b in REGISTRY.items()}, True)):
        if def_name in defs:
            defs[def_name] = _block_schema(defs[def_name], registry, tunable)
    return schema


def _block_schema(base: dict[str, Any], registry: dict[str, Any], tunable: bool) -> dict[str, Any]:
    """One ``oneOf`` branch per registered block type: its ``type`` constant and its keys."""
    common = {k: v for k, v in base.get("properties", {}).items() if k != "type"}
    branches = []
    for name, (params, doc) in sorted(registry.items()):
        props = {"type": {"const": name}, **common}
        for p in params:
            props[p.name] = p.json_schema(tunable=tunable)
        if "q" in props:
            props["zeta"] = {"type": "number", "description": "damping ratio, instead of q (q = 1/(2 zeta))"}
        req = ["type", *(p.name for p in params if p.required)]
        branches.append({"title": name, "description": doc, "type": "object", "properties": props,
                         "required": req, "additionalProperties": False})
    return {"title": base.get("title"), "description": base.get("description"), "oneOf": branches}
