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

import copy
import hashlib
import json
from pathlib import Path
from typing import Any, Literal, Mapping, Sequence

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from nestdesign.errors import SpecError
from nestdesign.spec.compensators import REGISTRY

__all__ = [
    "Spec",
    "LoopSpec",
    "AxisSpec",
    "Tunable",
    "CompBlock",
    "PlantBlock",
    "Goals",
    "load_spec",
    "load_spec_dict",
    "resolve_yaml",
    "json_schema",
    "SPEC_SCHEMA",
    "LOOP_ORDER",
]

SPEC_SCHEMA = "nestdesign-spec"
SPEC_SCHEMA_VERSION = 1
LOOP_ORDER = ("ass", "dws", "aocs")


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, arbitrary_types_allowed=True)


class Tunable(_Model):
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


class CompBlock(_Model):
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


class PlantBlock(_Model):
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


class UgfRange(_Model):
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


class SBound(_Model):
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


class Goals(_Model):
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


class Discretization(_Model):
    """How the loop's controller is discretised at ``fs_hz``."""

    method: Literal["tustin_prewarp", "tustin", "matched", "zoh"] = "tustin_prewarp"
    prewarp_hz: float | None = Field(default=None, gt=0)


class LoopSpec(_Model):
    """One loop of one axis."""

    fs_hz: float | None = Field(default=None, gt=0)
    computation_delay_samples: float = Field(default=0.0, ge=0)
    hold: Literal["zoh", "none"] = "zoh"
    plant: tuple[PlantBlock, ...]
    compensator: tuple[CompBlock, ...] = ()
    goals: Goals = Goals()
    discretization: Discretization = Discretization()
    f_min_hz: float | None = Field(default=None, gt=0)
    f_max_hz: float | None = Field(default=None, gt=0)
    description: str = ""


class AxisSpec(_Model):
    """The nested loops of one axis, innermost first."""

    ass: LoopSpec | None = None
    dws: LoopSpec | None = None
    aocs: LoopSpec | None = None

    def loops(self) -> list[tuple[str, LoopSpec]]:
        """(name, loop) pairs present, innermost first."""
        return [(n, getattr(self, n)) for n in LOOP_ORDER if getattr(self, n) is not None]


class MatrixSpec(_Model):
    """A static matrix: literal ``value`` (rows) or ``path`` to a ``fit-matrix`` YAML."""

    value: tuple[tuple[float, ...], ...] | None = None
    path: str | None = None
    description: str = ""

    @model_validator(mode="after")
    def _one(self) -> "MatrixSpec":
        if (self.value is None) == (self.path is None):
            raise ValueError("give exactly one of value or path")
        if self.value is not None and len({len(r) for r in self.value}) != 1:
            raise ValueError("matrix rows must have equal length")
        return self


AsdModel = Literal["white", "power_law", "grace_fo_jitter", "dws_noise", "ass_noise", "file"]


class AsdSpec(_Model):
    """An amplitude spectral density model (rad/sqrt(Hz)).

    ``white``: ``level``; ``power_law``: ``level * sqrt(1 + (f_corner/f)^alpha)``;
    ``grace_fo_jitter``: ``a0 * f0 / sqrt(f^2 + f_lo^2) / sqrt(1 + (f/f2)^2)`` (physics sheet §4.2);
    ``dws_noise``: ``level * sqrt(1 + (f_corner/f)^2)``; ``ass_noise``: ``level * sqrt(1 + f_corner/f)``;
    ``file``: CSV ``f_hz, asd`` interpolated in log-log.
    """

    model: AsdModel
    level: float | None = Field(default=None, gt=0)
    f_corner_hz: float | None = Field(default=None, gt=0)
    alpha: float = 2.0
    a0: float | None = Field(default=None, gt=0)
    f0_hz: float = 1e-3
    f_lo_hz: float = 5e-5
    f2_hz: float = 2e-2
    path: str | None = None
    scale: float = 1.0

    @model_validator(mode="after")
    def _need(self) -> "AsdSpec":
        need = {
            "white": ["level"],
            "power_law": ["level", "f_corner_hz"],
            "dws_noise": ["level", "f_corner_hz"],
            "ass_noise": ["level", "f_corner_hz"],
            "grace_fo_jitter": ["a0"],
            "file": ["path"],
        }[self.model]
        missing = [n for n in need if getattr(self, n) is None]
        if missing:
            raise ValueError(f"ASD model {self.model!r} needs {missing}")
        return self


class Source(_Model):
    """A disturbance or noise source and the closed-loop path it takes to the pointing error.

    ``through`` lists factors ``S.<loop>`` / ``T.<loop>`` (and numbers) multiplied together, e.g.
    ``[S.dws, S.aocs]`` for attitude jitter, ``[T.dws]`` for DWS sensor noise.  Factors of a loop
    that an axis does not have evaluate to ``S = 1``, ``T = 0`` (the loop is open).
    """

    asd: AsdSpec
    through: tuple[str | float, ...]
    axes: tuple[str, ...] | None = None
    description: str = ""

    @field_validator("through")
    @classmethod
    def _through(cls, v: tuple) -> tuple:
        for item in v:
            if isinstance(item, str):
                fn, _, loop = item.partition(".")
                if fn not in ("S", "T") or loop not in LOOP_ORDER:
                    raise ValueError(f"factor {item!r}: expected S.<loop> or T.<loop> with loop in {LOOP_ORDER}")
        return v


class Mask(_Model):
    """Pointing-error mask ``level * NSF(f)``, ``NSF = sqrt(1 + (f_c/f)^4)``, on ``band_hz``."""

    level_rad_rthz: float = Field(gt=0)
    f_c_hz: float = Field(default=3e-3, gt=0)
    band_hz: tuple[float, float]

    @model_validator(mode="after")
    def _band(self) -> "Mask":
        if not 0 < self.band_hz[0] < self.band_hz[1]:
            raise ValueError(f"band_hz must be increasing and > 0, found {list(self.band_hz)}")
        return self


class Pointing(_Model):
    """Pointing-error requirement: mask, sources and the rms band of the paper's eq. (3)."""

    mask: Mask
    sources: dict[str, Source] = {}
    rms_band_hz: tuple[float, float] | None = None
    goal: bool = False


class TTL(_Model):
    """Tilt-to-length coefficients: LPS = a1 alpha + a2 alpha^2 + b1 beta + b2 beta^2 (paper eq. 4)."""

    a1_m_per_rad: float = 50e-6
    a2_m_per_rad2: float = 0.3
    b1_m_per_rad: float = -30e-6
    b2_m_per_rad2: float = 0.2
    alpha_axis: str = "h"
    beta_axis: str = "v"

    def part(self, axis: str, saa: Any) -> Any:
        """One axis' contribution to the LPS (m) for its attitude angle ``saa`` (rad)."""
        if axis == self.alpha_axis:
            return self.a1_m_per_rad * saa + self.a2_m_per_rad2 * saa**2
        if axis == self.beta_axis:
            return self.b1_m_per_rad * saa + self.b2_m_per_rad2 * saa**2
        return 0.0 * saa


class Requirements(_Model):
    """Top-level requirements."""

    pointing: Pointing | None = None
    ttl: TTL | None = None


class Objective(_Model):
    """Tuning objective."""

    type: Literal["max_low_freq_gain", "min_pointing_rms", "min_ttl"] = "max_low_freq_gain"
    band_hz: tuple[float, float] | None = None
    loops: tuple[str, ...] | None = None


class Tuning(_Model):
    """Tuner options."""

    objective: Objective = Objective()
    backend: Literal["auto", "casadi", "cvxpy"] = "auto"
    starts: int = Field(default=4, ge=1, le=200)
    seed: int = 0
    sequential: bool = False


class Hexapod(_Model):
    """Hexapod nonlinearity for the time-domain simulation."""

    quantum_rad: float = Field(default=2.5e-6, ge=0)
    backlash_rad: float = Field(default=10e-6, ge=0)
    rate_limit_rad_s: float | None = Field(default=10e-3, gt=0)
    enabled: bool = True


class Jitter(_Model):
    """Jitter injection for the time-domain simulation (physics sheet §4.2)."""

    asd: AsdSpec | None = None
    orbital_line_amplitude_rad: float = 100e-6
    orbital_frequency_hz: float = 0.1765e-3
    n_lines: int = Field(default=10, ge=0)
    thruster_rate_per_day: float = Field(default=300.0, ge=0)
    thruster_rate_step_rad_s: tuple[float, float] = (1e-6, 5e-6)
    thruster_damping_s: float = 100.0
    update_s: float = Field(default=1.0, gt=0)
    file: str | None = None
    scale: float = 1.0


class Simulation(_Model):
    """Time-domain simulation settings."""

    inner_rate_hz: float | None = Field(default=None, gt=0)
    duration_s: float = Field(default=86400.0, gt=0)
    seed: int = 0
    jitter: Jitter = Jitter()
    hexapod: Hexapod = Hexapod()
    jitter_hexapod_tau_s: float = 0.774
    jitter_hexapod_delay_s: float = 0.1
    dws_offset_coupling: float = Field(default=0.0, ge=0)
    """Pointing error (rad) per rad of spacecraft attitude from the SAA-dependent DWS offset
    (the paper: "the DWS offset ... varies with the SAA"); 0 disables it."""


class Spec(_Model):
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
            raise ValueError("axes: at least one axis is needed")
        for ax, axis in self.axes.items():
            names = [n for n, _ in axis.loops()]
            for lname, loop in axis.loops():
                for i, b in enumerate(loop.plant):
                    if b.type == "matrix" and b.name not in self.matrices:
                        raise ValueError(
                            f"axes.{ax}.{lname}.plant.{i}.name: matrix {b.name!r} is not defined under "
                            f"matrices (defined: {sorted(self.matrices)})"
                        )
                    if b.type == "closed_loop":
                        if b.loop not in names or LOOP_ORDER.index(b.loop) >= LOOP_ORDER.index(lname):
                            raise ValueError(
                                f"axes.{ax}.{lname}.plant.{i}.loop: {b.loop!r} must be an inner loop of "
                                f"axis {ax!r} (present: {names})"
                            )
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


# ---------------------------------------------------------------------------------- loading
def _merge(base: Any, over: Any) -> Any:
    if isinstance(base, dict) and isinstance(over, dict):
        out = dict(base)
        for k, v in over.items():
            if v is None:
                out.pop(k, None)
            elif k in out:
                out[k] = _merge(out[k], v)
            else:
                out[k] = v
        return out
    return copy.deepcopy(over)


def _read_yaml(path: Path) -> dict[str, Any]:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SpecError(f"{path}: file not found") from None
    except UnicodeDecodeError as exc:
        raise SpecError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        raise SpecError(f"{path}: {where}invalid YAML ({getattr(exc, 'problem', exc)})") from None
    if not isinstance(data, dict):
        raise SpecError(f"{path}: expected a mapping at the top level, found {type(data).__name__}")
    return data


def _absolutize(data: Any, base_dir: Path, key: str | None = None) -> Any:
    """Make relative ``path``/``measurement`` values absolute so inherited files keep their meaning."""
    if isinstance(data, dict):
        return {k: _absolutize(v, base_dir, k) for k, v in data.items()}
    if isinstance(data, list):
        return [_absolutize(v, base_dir, key) for v in data]
    if key in ("path", "measurement", "file") and isinstance(data, str) and not Path(data).is_absolute():
        return str((base_dir / data).resolve())
    return data


def resolve_yaml(path: str | Path, _seen: tuple[Path, ...] = ()) -> dict[str, Any]:
    """Read a spec file and apply ``+inherit`` chains; returns plain data with absolute paths."""
    path = Path(path).resolve()
    if path in _seen:
        raise SpecError(f"{path}: +inherit cycle ({' -> '.join(str(p) for p in _seen + (path,))})")
    data = _absolutize(_read_yaml(path), path.parent)
    parent = data.pop("+inherit", None)
    if parent is None:
        return data
    if not isinstance(parent, str):
        raise SpecError(f"{path}: +inherit: expected a file name, found {parent!r}")
    base = resolve_yaml(path.parent / parent, _seen + (path,))
    return _merge(base, data)


def _apply_set(data: dict[str, Any], assignment: str, where: str) -> None:
    key, eq, raw = assignment.partition("=")
    if not eq or not key:
        raise SpecError(f"{where}: --set {assignment!r}: expected key.path=value")
    try:
        value = yaml.safe_load(raw)
    except yaml.YAMLError:
        raise SpecError(f"{where}: --set {assignment!r}: value is not valid YAML") from None
    node: Any = data
    parts = key.split(".")
    for i, part in enumerate(parts[:-1]):
        nxt = node[int(part)] if isinstance(node, list) and part.isdigit() and int(part) < len(node) else (
            node.get(part) if isinstance(node, dict) else None
        )
        if nxt is None:
            if not isinstance(node, dict):
                raise SpecError(f"{where}: --set {key}: {'.'.join(parts[: i + 1])} is not a mapping")
            nxt = node[part] = {}
        node = nxt
    last = parts[-1]
    if isinstance(node, list) and last.isdigit():
        idx = int(last)
        if idx >= len(node):
            raise SpecError(f"{where}: --set {key}: index {idx} out of range (length {len(node)})")
        node[idx] = value
    elif isinstance(node, dict):
        if value is None:
            node.pop(last, None)
        else:
            node[last] = value
    else:
        raise SpecError(f"{where}: --set {key}: {'.'.join(parts[:-1])} is not a mapping")


def _format_errors(err: ValidationError, where: str, data: Any) -> str:
    msgs = []
    for e in err.errors()[:6]:
        loc = ".".join(str(p) for p in e["loc"] if not (isinstance(p, str) and p.startswith("function-")))
        msg = e["msg"].removeprefix("Value error, ")
        if e["type"] == "extra_forbidden":
            msg = "unknown key"
        val = e.get("input")
        shown = "" if isinstance(val, (dict, list)) or e["type"] == "missing" else f" (found {val!r})"
        msgs.append(f"{where}: {loc or '<top>'}: {msg}{shown}")
    more = len(err.errors()) - 6
    if more > 0:
        msgs.append(f"... and {more} more")
    return "; ".join(msgs)


def load_spec_dict(data: Mapping[str, Any], *, where: str = "spec", source_path: str | None = None) -> Spec:
    """Validate plain spec data (already inherited/merged)."""
    data = dict(data)
    data.pop("+inherit", None)
    try:
        spec = Spec.model_validate(data)
    except ValidationError as exc:
        raise SpecError(_format_errors(exc, where, data)) from None
    digest = hashlib.sha256(json.dumps(spec.to_yaml_dict(), sort_keys=True).encode()).hexdigest()
    return spec.model_copy(update={"source_path": source_path, "resolved_sha256": digest})


def load_spec(path: str | Path, *, overrides: Sequence[str] = ()) -> Spec:
    """Load, inherit, override (``key.path=value``) and validate a spec file.

    Parameters
    ----------
    path : str or Path
        The YAML spec.
    overrides : sequence of str
        ``key.path=value`` assignments (value parsed as YAML) applied after ``+inherit``.

    Returns
    -------
    Spec
        Frozen, validated; ``resolved_sha256`` hashes the resolved content.

    Raises
    ------
    SpecError
        With ``file: key.path: what was expected (found value)``.
    """
    path = Path(path)
    data = resolve_yaml(path)
    for a in overrides:
        _apply_set(data, a, str(path))
    return load_spec_dict(data, where=str(path), source_path=str(path.resolve()))


def json_schema() -> dict[str, Any]:
    """JSON Schema of the spec format (for editors)."""
    schema = Spec.model_json_schema(by_alias=True)
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "nestdesign spec"
    props = schema.get("properties", {})
    props.pop("source_path", None)
    props.pop("resolved_sha256", None)
    props["+inherit"] = {"type": "string", "description": "base spec file merged under this one"}
    return schema
