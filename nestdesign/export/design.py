"""The design document (``design.json``): one :class:`Design`, built once, saved and loaded once.

Schema ``nestdesign-design`` v1 (the file format is unchanged from earlier releases):

``status``
    the tuner's status (``converged`` ...) or ``"fixed"`` for a spec with fixed compensators.
``compensators``
    per loop: ``fs_hz`` (null for a continuous loop), the verified ``ugf_hz``,
    ``computation_delay_samples``, discretisation ``method`` / ``prewarp_hz``, ``params`` as
    ``block.param`` values, ``blocks`` and the s-plane ``zpk`` (``[re, im]`` roots in rad/s).
``loops``
    exactly the ``loops`` entry of ``nestdesign analyze --json``.
``pointing``, ``tuning``
    the pointing budgets and the :class:`~nestdesign.tuning.result.TuningResult` (tuned designs).
``provenance``
    spec path and sha256, versions, seed, date (and the tuner's starts / backend).

:func:`build_design` makes the document from a spec, its parameter values and their analysis;
the tuner (:mod:`nestdesign.tuning.output`) and ``nestdesign run`` (:mod:`nestdesign.pipeline`)
both call it.  :meth:`Design.load` validates a file (errors name the file and the key path).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from nestdesign._version import __version__
from nestdesign.analysis.loops import NestedSystem
from nestdesign.atomic import atomic_write_text
from nestdesign.errors import ExportError
from nestdesign.jsonio import dumps_json
from nestdesign.lti.zpk import Zpk
from nestdesign.provenance import now_utc, package_versions

__all__ = ["DESIGN_SCHEMA", "DESIGN_SCHEMA_VERSION", "CompensatorDesign", "Design", "build_design",
           "load_design"]

DESIGN_SCHEMA = "nestdesign-design"
DESIGN_SCHEMA_VERSION = 1


def _roots(r: Any) -> list[list[float]]:
    return [[float(np.real(x)), float(np.imag(x))] for x in np.atleast_1d(r)]


@dataclass(frozen=True)
class CompensatorDesign:
    """One loop's compensator in a design.

    Attributes
    ----------
    name : str
        Dotted loop name.
    zpk : Zpk
        Continuous compensator (rad/s roots).
    fs_hz : float or None
        Controller rate; ``None`` for a continuous loop (no coefficients).
    ugf_hz : float or None
        Verified unity-gain frequency.
    computation_delay_samples : float or None
    method : str or None
        Discretisation method the design was analysed with.
    prewarp_hz : float or None
    params : dict
        ``block.param`` -> value.
    blocks : list of dict
        ``{"label", "type", "values"}`` per compensator block.
    """

    name: str
    zpk: Zpk
    fs_hz: float | None = None
    ugf_hz: float | None = None
    computation_delay_samples: float | None = None
    method: str | None = None
    prewarp_hz: float | None = None
    params: dict[str, float] = field(default_factory=dict)
    blocks: list[dict[str, Any]] | None = None

    def to_dict(self) -> dict[str, Any]:
        """The ``compensators.<name>`` entry (keys that are ``None`` are written as null)."""
        d: dict[str, Any] = {
            "fs_hz": self.fs_hz,
            "ugf_hz": self.ugf_hz,
            "computation_delay_samples": self.computation_delay_samples,
        }
        if self.method is not None:
            d["method"] = self.method
            d["prewarp_hz"] = self.prewarp_hz
        d["params"] = dict(self.params)
        if self.blocks is not None:
            d["blocks"] = self.blocks
        d["zpk"] = {"zeros_rad_s": _roots(self.zpk.zeros), "poles_rad_s": _roots(self.zpk.poles),
                    "k": float(self.zpk.k)}
        return d

    @classmethod
    def from_dict(cls, name: str, c: Any, where: str) -> "CompensatorDesign":
        """Validate one ``compensators`` entry (``where`` prefixes every error)."""
        if not isinstance(c, Mapping):
            raise ExportError(f"{where}: expected a mapping")
        if "zpk" not in c:
            raise ExportError(f"{where}.zpk: missing")
        fs = c.get("fs_hz")
        if fs is not None and (isinstance(fs, bool) or not isinstance(fs, (int, float))
                               or not np.isfinite(fs) or fs <= 0):
            raise ExportError(f"{where}.fs_hz: expected a positive number or null, got {fs!r}")
        z = c["zpk"]
        if not isinstance(z, Mapping) or "k" not in z:
            raise ExportError(f"{where}.zpk: expected {{zeros_rad_s, poles_rad_s, k}}")
        for key in ("zeros_rad_s", "poles_rad_s"):
            roots = z.get(key, [])
            if not isinstance(roots, list) or any(
                not isinstance(r, (list, tuple)) or len(r) != 2 for r in roots
            ):
                raise ExportError(f"{where}.zpk.{key}: expected a list of [re, im] pairs")
        try:
            zpk = Zpk.from_dict(z)
        except (TypeError, ValueError) as exc:
            raise ExportError(f"{where}.zpk: {exc}") from None
        for key in ("ugf_hz", "computation_delay_samples", "prewarp_hz"):
            v = c.get(key)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
                raise ExportError(f"{where}.{key}: expected a number or null, got {v!r}")

        def num(key: str) -> float | None:
            return None if c.get(key) is None else float(c[key])

        return cls(name, zpk, None if fs is None else float(fs), num("ugf_hz"),
                   num("computation_delay_samples"), c.get("method"), num("prewarp_hz"),
                   dict(c.get("params") or {}), c.get("blocks"))


@dataclass(frozen=True)
class Design:
    """A design document (``design.json``): compensators of every loop, their analysis, provenance.

    Attributes
    ----------
    status : str
    compensators : dict of str to CompensatorDesign
    loops : dict
        Loop name -> analysis entry (``nestdesign analyze --json`` form).
    pointing : dict or None
    tuning : dict or None
        The tuning result (``TuningResult.to_dict()``), ``None`` for fixed designs.
    provenance : dict
    source : str
        Where it came from (a path or ``"<design>"``), for messages.
    sha256 : str or None
        sha256 of the file bytes it was loaded from (else of its canonical JSON).
    """

    status: str | None
    compensators: dict[str, CompensatorDesign]
    loops: dict[str, Any] = field(default_factory=dict)
    pointing: dict[str, Any] | None = None
    tuning: dict[str, Any] | None = None
    provenance: dict[str, Any] = field(default_factory=dict)
    source: str = "<design>"
    sha256: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """The JSON document (schema ``nestdesign-design`` v1)."""
        d: dict[str, Any] = {"schema": DESIGN_SCHEMA, "schema_version": DESIGN_SCHEMA_VERSION,
                             "status": self.status}
        if self.tuning is not None:
            d["tuning"] = self.tuning
        d["compensators"] = {n: c.to_dict() for n, c in self.compensators.items()}
        d["loops"] = self.loops
        if self.pointing is not None:
            d["pointing"] = self.pointing
        d["provenance"] = self.provenance
        return d

    def to_json(self) -> str:
        """Text of ``design.json``."""
        return dumps_json(self.to_dict()) + "\n"

    def save(self, path: str | Path) -> Path:
        """Write ``design.json`` atomically; returns the path."""
        return atomic_write_text(Path(path), self.to_json())

    def digest(self) -> str:
        """sha256 of the loaded file's bytes, else of the canonical JSON of :meth:`to_dict`."""
        if self.sha256 is not None:
            return self.sha256
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True, default=str).encode()).hexdigest()

    def sampled(self) -> dict[str, CompensatorDesign]:
        """The compensators with a sample rate (the ones that get coefficients)."""
        return {n: c for n, c in self.compensators.items() if c.fs_hz is not None}

    @classmethod
    def from_dict(cls, d: Any, source: str = "<design>", sha256: str | None = None) -> "Design":
        """Validate a document (errors name ``source`` and the key path)."""
        if not isinstance(d, Mapping):
            raise ExportError(f"{source}: expected a JSON object, got {type(d).__name__}")
        if d.get("schema") != DESIGN_SCHEMA:
            raise ExportError(f"{source}: schema: expected {DESIGN_SCHEMA!r}, got {d.get('schema')!r}")
        if d.get("schema_version") != DESIGN_SCHEMA_VERSION:
            raise ExportError(f"{source}: schema_version: expected {DESIGN_SCHEMA_VERSION}, got "
                              f"{d.get('schema_version')!r}")
        comps = d.get("compensators")
        if not isinstance(comps, Mapping) or not comps:
            raise ExportError(
                f"{source}: compensators: expected a non-empty mapping of loop name -> compensator")
        parsed = {str(n): CompensatorDesign.from_dict(str(n), c, f"{source}: compensators.{n}")
                  for n, c in comps.items()}
        loops = d.get("loops") or {}
        for n, c in parsed.items():  # a compensator without ugf_hz takes its loop analysis' UGF
            u = (loops.get(n) or {}).get("ugf_hz") if isinstance(loops, Mapping) else None
            if c.ugf_hz is None and isinstance(u, (int, float)) and not isinstance(u, bool):
                parsed[n] = replace(c, ugf_hz=float(u))
        if sha256 is None:
            sha256 = hashlib.sha256(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()
        return cls(d.get("status"), parsed, dict(d.get("loops") or {}), d.get("pointing"),
                   d.get("tuning"), dict(d.get("provenance") or {}), source, sha256)

    @classmethod
    def load(cls, path: str | Path) -> "Design":
        """Read and validate ``design.json``."""
        p = Path(path)
        try:
            raw = p.read_bytes()
        except OSError as exc:
            raise ExportError(f"{p}: cannot read ({exc.strerror})") from None
        try:
            d = json.loads(raw)
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            msg = f"{exc.msg} at line {exc.lineno}" if isinstance(exc, json.JSONDecodeError) else exc
            raise ExportError(f"{p}: not valid JSON ({msg})") from None
        return cls.from_dict(d, str(p), hashlib.sha256(raw).hexdigest())


def load_design(design: "Design | Mapping | str | Path") -> Design:
    """A :class:`Design` from a Design, a dict or a path to ``design.json``."""
    if isinstance(design, Design):
        return design
    if isinstance(design, (str, Path)):
        return Design.load(design)
    if isinstance(design, Mapping):
        return Design.from_dict(design)
    raise ExportError(f"design: expected a Design, a dict or a path, got {type(design).__name__}")


def build_design(
    spec: Any,
    params: Mapping[str, float],
    analysis: Any = None,
    *,
    status: str,
    tuning: Mapping[str, Any] | None = None,
    provenance: Mapping[str, Any] | None = None,
) -> Design:
    """The design of ``spec`` with parameter values ``params``.

    Parameters
    ----------
    spec : Spec
    params : mapping
        Tunable parameter values (``loop.block.param`` -> value); empty for fixed compensators.
    analysis : AnalysisResult, optional
        Its verified UGFs, loop entries and pointing budgets go into the design.
    status : str
        ``"fixed"`` or the tuner's status.
    tuning : mapping, optional
        The tuning result (``TuningResult.to_dict()``).
    provenance : mapping, optional
        Entries added to (or replacing) the standard provenance: spec path, name and sha256,
        versions, seed (the spec's ``tuning.seed``), date.
    """
    system = NestedSystem(spec, dict(params))
    comps: dict[str, CompensatorDesign] = {}
    loops: dict[str, Any] = {}
    for lname in spec.loop_names():
        loop = spec.loop(lname)
        la = None if analysis is None else analysis.loops.get(lname)
        blocks = [{"label": label, "type": btype, "values": dict(vals)}
                  for label, btype, vals in system.compensator_values(lname)]
        method, pw = system.discretization(lname)
        comps[lname] = CompensatorDesign(
            lname, system.compensator(lname),
            None if loop.fs_hz is None else float(loop.fs_hz),
            None if la is None else la.margins.ugf_hz,
            float(loop.computation_delay_samples), method, pw,
            {f"{b['label']}.{k}": v for b in blocks for k, v in b["values"].items()
             if isinstance(v, (int, float)) and not isinstance(v, bool)},
            blocks,
        )
        if la is not None:
            loops[lname] = la.to_dict()
    pointing = None
    if analysis is not None:
        pointing = {a: pb.to_dict() for a, pb in (getattr(analysis, "pointing", None) or {}).items()}
    prov: dict[str, Any] = {
        "spec_path": spec.source_path,
        "spec_name": spec.name,
        "spec_sha256": spec.resolved_sha256,
        "versions": package_versions(("numpy", "scipy", "casadi", "cvxpy")),
        "nestdesign_version": __version__,
        "seed": spec.tuning.seed,
        "date": now_utc(),
    }
    prov.update(provenance or {})
    return Design(status, comps, loops, pointing, None if tuning is None else dict(tuning), prov)
