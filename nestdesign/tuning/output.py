"""Output files of a tuning run: ``design.json``, ``tuned.yaml`` and the coefficient files.

``design.json`` (schema ``nestdesign-design`` v1)
    top-level ``status``; ``tuning`` (the :class:`~nestdesign.tune.result.TuningResult`);
    ``compensators`` per loop (``fs_hz``, verified ``ugf_hz``, ``computation_delay_samples``,
    discretisation ``method`` / ``prewarp_hz``, ``params`` as ``block.param`` values, ``blocks``,
    and the s-plane ``zpk`` with ``[re, im]`` roots in rad/s); ``loops`` exactly as the ``loops``
    entry of ``nestdesign analyze --json``; ``provenance`` (spec path and sha256, versions, seed,
    date).
``tuned.yaml``
    the resolved input spec with every tunable replaced by its tuned value; paths are absolute,
    so ``nestdesign analyze OUTDIR/tuned.yaml`` re-runs the analysis from anywhere.
``coefficients.json`` (+ other formats)
    written by :func:`nestdesign.export.write_coefficients` from ``design.json``.

Everything is rendered in memory and written through :func:`nestdesign.atomic.atomic_directory`:
an interrupted run leaves the previous OUTDIR untouched.
"""

from __future__ import annotations

import datetime as _dt
import platform
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np
import yaml

from nestdesign._version import __version__
from nestdesign.analysis.loops import NestedSystem, _block_labels
from nestdesign.atomic import atomic_directory, atomic_write_text
from nestdesign.export.coefficients import write_coefficients
from nestdesign.jsonio import dumps_json
from nestdesign.spec.schema import Spec
from nestdesign.tuning.result import TuningResult

__all__ = ["DESIGN_SCHEMA", "design_document", "tuned_spec_dict", "write_outputs"]

DESIGN_SCHEMA = "nestdesign-design"
DESIGN_SCHEMA_VERSION = 1


def _versions() -> dict[str, str | None]:
    out: dict[str, str | None] = {"nestdesign": __version__, "python": platform.python_version()}
    for mod in ("numpy", "scipy", "casadi", "cvxpy"):
        try:
            out[mod] = __import__(mod).__version__
        except ImportError:  # pragma: no cover
            out[mod] = None
    return out


def _roots(r: np.ndarray) -> list[list[float]]:
    return [[float(np.real(x)), float(np.imag(x))] for x in np.atleast_1d(r)]


def tuned_spec_dict(spec: Spec, params: Mapping[str, float]) -> dict[str, Any]:
    """The resolved spec as plain data with every tunable parameter replaced by its value."""
    data = spec.to_yaml_dict()
    for lname in spec.loop_names():
        a, _, n = lname.partition(".")
        loop = spec.loop(lname)
        blocks = data["axes"][a][n].get("compensator", [])
        for label, b, bd in zip(_block_labels(loop.compensator), loop.compensator, blocks):
            for pname, v in b.params.items():
                key = f"{lname}.{label}.{pname}"
                if key in params:
                    bd[pname] = float(params[key])
                elif isinstance(bd.get(pname), dict) and "value" in bd[pname]:
                    bd[pname] = float(bd[pname]["value"])
    return data


def design_document(spec: Spec, result: TuningResult) -> dict[str, Any]:
    """The ``design.json`` document of a tuning result."""
    ver = result.analysis
    system = NestedSystem(spec, dict(result.params))
    comps: dict[str, Any] = {}
    loops: dict[str, Any] = {}
    for lname in spec.loop_names():
        loop = spec.loop(lname)
        la = ver.loops.get(lname) if ver is not None else None
        z = system.compensator(lname)
        blocks = [{"label": label, "type": btype, "values": dict(vals)}
                  for label, btype, vals in system.compensator_values(lname)]
        entry = {
            "fs_hz": loop.fs_hz,
            "ugf_hz": None if la is None else la.margins.ugf_hz,
            "computation_delay_samples": loop.computation_delay_samples,
            "method": "tustin" if loop.discretization.method == "tustin_prewarp" and system.prewarp_hz(lname)
            is None else loop.discretization.method,
            "prewarp_hz": system.prewarp_hz(lname) if loop.discretization.method == "tustin_prewarp" else None,
            "params": {f"{b['label']}.{k}": v for b in blocks for k, v in b["values"].items()
                       if isinstance(v, (int, float)) and not isinstance(v, bool)},
            "blocks": blocks,
            "zpk": {"zeros_rad_s": _roots(z.zeros), "poles_rad_s": _roots(z.poles), "k": float(z.k)},
        }
        comps[lname] = entry  # continuous loops too; only sampled ones get coefficients
        if la is not None:
            loops[lname] = la.to_dict()
    return {
        "schema": DESIGN_SCHEMA,
        "schema_version": DESIGN_SCHEMA_VERSION,
        "status": result.status,
        "tuning": result.to_dict(),
        "compensators": comps,
        "loops": loops,
        "pointing": {} if ver is None else {a: pb.to_dict() for a, pb in ver.pointing.items()},
        "provenance": {
            "spec_path": spec.source_path,
            "spec_name": spec.name,
            "spec_sha256": spec.resolved_sha256,
            "versions": _versions(),
            "nestdesign_version": __version__,
            "seed": result.seed,
            "starts": result.starts,
            "backend": result.backend,
            "date": _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat(),
        },
    }


def write_outputs(spec: Spec, result: TuningResult, out_dir: str | Path, *,
                  formats: Iterable[str] | None = ("json",)) -> dict[str, Path]:
    """Write ``design.json``, ``tuned.yaml`` and coefficient files into ``out_dir`` atomically.

    Parameters
    ----------
    spec : Spec
        The spec that was tuned.
    result : TuningResult
    out_dir : path
        Replaced as a whole (the previous content is kept if anything fails).
    formats : iterable of str or None
        Coefficient formats for :func:`nestdesign.export.write_coefficients`; ``None`` skips them.
        Only sampled loops (with ``fs_hz``) get coefficients.

    Returns
    -------
    dict
        File name -> final path.
    """

    out_dir = Path(out_dir)
    doc = design_document(spec, result)
    names = ["design.json", "tuned.yaml"]
    with atomic_directory(out_dir) as tmp:
        atomic_write_text(tmp / "design.json", dumps_json(doc) + "\n")
        header = (f"# tuned by nestdesign {__version__} from {spec.source_path or spec.name} "
                  f"(sha256 {spec.resolved_sha256}), status {result.status}, seed {result.seed}\n")
        atomic_write_text(tmp / "tuned.yaml", header + yaml.safe_dump(tuned_spec_dict(spec, result.params),
                                                                      sort_keys=False))
        if formats is not None:
            sampled = {k: v for k, v in doc["compensators"].items() if v.get("fs_hz")}
            if sampled:

                res = write_coefficients({**doc, "compensators": sampled}, tmp, formats=tuple(formats))
                names.extend(Path(p).name for p in _written(res, tmp))
    return {n: out_dir / n for n in names}


def _written(res: Any, tmp: Path) -> list[Path]:
    return [Path(p) for paths in res.files.values() for p in paths]
