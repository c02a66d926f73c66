"""The ``summary.json`` document of a report: goals, margins, budgets, stages, provenance."""

from __future__ import annotations

from collections.abc import Mapping
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from nestdesign._version import __version__
from nestdesign.provenance import package_versions, sha256_of
from nestdesign.report.inputs import ReportInputs
from nestdesign.report.simulation import simulation_summary

__all__ = [
    "REPORT_SCHEMA",
    "REPORT_SCHEMA_VERSION",
    "build_summary",
    "goal_rows",
    "tuning_history",
]

REPORT_SCHEMA = "nestdesign-report"
REPORT_SCHEMA_VERSION = 1

#: packages whose versions go into the provenance block
VERSION_PACKAGES = ("numpy", "scipy", "matplotlib", "control", "casadi", "cvxpy", "pydantic")


def _sha256(path: str | Path) -> str | None:
    try:
        return sha256_of(path)
    except OSError:
        return None


def _seed(inputs: ReportInputs) -> int | None:
    d = inputs.design or {}
    for where in (d.get("provenance") or {}, d.get("tuning") or {}):
        if isinstance(where, Mapping) and where.get("seed") is not None:
            return where["seed"]
    return inputs.spec.tuning.seed


def goal_rows(inputs: ReportInputs) -> list[dict[str, Any]]:
    """One row per goal of every loop plus one per pointing budget (``kind: pointing``).

    Parameters
    ----------
    inputs : ReportInputs
        Loaded results.

    Returns
    -------
    list of dict
    """
    rows = []
    for lname, la in inputs.analysis.loops.items():
        for g in la.goals:
            d = g.to_dict()
            d.update({"loop": lname, "kind": "loop"})
            rows.append(d)
    req = inputs.spec.requirements.pointing
    for axis, pb in inputs.analysis.pointing.items():
        rows.append(
            {
                "loop": f"{axis} (pointing)",
                "kind": "pointing",
                "goal": "mask_margin_db",
                "value": pb.worst_margin_db,
                "limit": 0.0,
                "at_hz": pb.worst_margin_hz,
                "normalized": 10 ** (-pb.worst_margin_db / 20.0),
                "slack": 1.0 - 10 ** (-pb.worst_margin_db / 20.0),
                "met": pb.meets_mask,
                "hard": bool(req.goal) if req is not None else False,
            }
        )
    return rows


def build_summary(inputs: ReportInputs, figures: list[str] | None = None) -> dict[str, Any]:
    """The ``summary.json`` document (strict-JSON-able after :func:`nestdesign.jsonio.dumps_json`).

    Parameters
    ----------
    inputs : ReportInputs
        Loaded results.
    figures : list of str, optional
        Figure paths relative to the report folder.

    Returns
    -------
    dict
    """
    a = inputs.analysis
    rows = goal_rows(inputs)
    hard_fail = [r for r in rows if r["hard"] and not r["met"]]
    soft_fail = [r for r in rows if not r["hard"] and not r["met"]]
    design = inputs.design or {}
    return {
        "schema": REPORT_SCHEMA,
        "schema_version": REPORT_SCHEMA_VERSION,
        "spec": {
            "name": inputs.spec.name,
            "description": inputs.spec.description,
            "sha256": inputs.spec.resolved_sha256,
            "path": None
            if "spec" not in inputs.files
            else inputs.display_path(inputs.files["spec"]),
        },
        "verdict": "met"
        if not hard_fail and not soft_fail
        else ("hard goals met" if not hard_fail else "violated"),
        "all_goals_met": not hard_fail and not soft_fail,
        "goals": rows,
        "loops": {k: v.to_dict() for k, v in a.loops.items()},
        "pointing": {k: v.to_dict() for k, v in a.pointing.items()},
        "pointing_fsm_only": {k: v.to_dict() for k, v in inputs.fsm_only.items()},
        "simulation": simulation_summary(inputs),
        "tuning": None
        if inputs.design is None
        else {
            "status": design.get("status"),
            **{
                k: (design.get("tuning") or {}).get(k)
                for k in ("objective", "wall_s", "seed", "backend", "starts")
            },
        },
        "stages": {k: dict(v) for k, v in inputs.stages.items()},
        "notes": list(inputs.notes),
        "warnings": list(a.warnings)
        + [
            f"tuning: {w}"
            for w in (design.get("tuning") or {}).get("warnings") or []
            if w not in a.warnings
        ],
        "figures": list(figures or []),
        "provenance": {
            "nestdesign_version": __version__,
            "date": datetime.now(UTC).isoformat(timespec="seconds"),
            "analysis_date": a.date,
            "spec_sha256": inputs.spec.resolved_sha256,
            "seed": _seed(inputs),
            "tuned_from": None
            if not design.get("provenance")
            else {
                k: design["provenance"].get(k)
                for k in ("spec_path", "spec_sha256", "date", "nestdesign_version")
            },
            "versions": package_versions(VERSION_PACKAGES),
            "inputs": {
                role: {"path": inputs.display_path(p), "sha256": _sha256(p)}
                for role, p in inputs.files.items()
            },
        },
    }


def tuning_history(design: Mapping[str, Any] | None) -> list:
    """The per-start history stored in a design.json (``tuning.history``; ``[]`` when absent).

    Parameters
    ----------
    design : mapping or None
        ``design.json`` content.

    Returns
    -------
    list
    """
    if not design:
        return []
    for where in (design.get("tuning") or {}, design):
        if isinstance(where, Mapping):
            h = where.get("history")
            if isinstance(h, list) and h:
                return h
    return []
