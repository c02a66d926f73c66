"""``coefficients_fixed.json``: integer tables of a quantised realisation (see
:mod:`nestdesign.export.fixedpoint`) with the quantisation report of every loop."""

from __future__ import annotations

import json
from typing import Any, Mapping

import numpy as np

from nestdesign.errors import ExportError
from nestdesign.export.coefficient_set import CoefficientSet
from nestdesign.export.formats.json import compact_json

__all__ = ["FIXED_SCHEMA", "render_fixed", "parse_fixed"]

FIXED_SCHEMA = "nestdesign-coefficients-fixed"


def render_fixed(cs: CoefficientSet, reports: Mapping[str, Any]) -> str:
    """Text of ``coefficients_fixed.json``: integer tables and the quantisation reports."""
    any_rep = next(iter(reports.values()))
    q0 = any_rep.quantised
    fmt = q0.fmt
    cols = {"df2t": ["b0", "b1", "b2", "a1", "a2"], "biquad": ["g", "a11", "a12", "c1", "c2"]}[q0.form]
    loops = {}
    for name, rep in reports.items():
        q = rep.quantised
        entry: dict[str, Any] = {"fs_hz": cs.loops[name].fs_hz, "check": rep.to_dict()}
        if q.integers is not None:
            entry["integers"] = q.integers.tolist()
            entry["shifts"] = q.shifts.tolist()
        else:
            entry["values"] = q.table.tolist()
        loops[name] = entry
    doc = {
        "schema": FIXED_SCHEMA, "schema_version": 1,
        "format": fmt.label, "kind": fmt.kind, "word_bits": fmt.word_bits, "frac_bits": fmt.frac_bits,
        "form": q0.form, "columns": cols,
        "value": "integer * 2**(shift - frac_bits)" if fmt.kind == "fixed" else "value",
        "loops": loops, "provenance": cs.provenance,
    }
    return compact_json(doc)


def parse_fixed(text: str, source: str = "<coefficients_fixed.json>") -> dict[str, Any]:
    """Read ``coefficients_fixed.json``: ``{"form", "format", "loops": {name: (fs_hz, table)}}``.

    ``table`` holds the coefficient values (floats) rebuilt from the integers and shifts.
    """
    d = json.loads(text)
    if d.get("schema") != FIXED_SCHEMA:
        raise ExportError(f"{source}: schema: expected {FIXED_SCHEMA!r}, got {d.get('schema')!r}")
    frac = d.get("frac_bits")
    loops = {}
    for name, e in d["loops"].items():
        if "integers" in e:
            ints = np.array(e["integers"], dtype=np.int64)
            sh = np.array(e["shifts"], dtype=np.int64)
            table = ints * 2.0 ** (sh - frac)
        else:
            table = np.array(e["values"], dtype=float)
        loops[name] = (float(e["fs_hz"]), table)
    return {"form": d["form"], "format": d["format"], "loops": loops}
