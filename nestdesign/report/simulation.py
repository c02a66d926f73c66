"""The report's simulation part: a ``simulation.json`` of ``nestdesign simulate`` (issue 15.6/15.7).

The report shows the simulation's headline metrics (median and 16-84 % over the realisations when
``--seeds N`` ran) beside the analysis budget's nested-vs-FSM-only gain on the same band, so that
the two stories can be compared; nothing is re-simulated.  The figures the simulation wrote beside
its ``simulation.json`` (``pointing_asd.png``, ``lps.png``, ``attitude.png``) are embedded as they are.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from nestdesign.errors import NestDesignError
from nestdesign.jsonio import read_json_object
from nestdesign.sim.result import SCHEMA

__all__ = ["SIMULATION_FIGURES", "attach_simulation", "read_simulation", "simulation_summary"]

#: figures of ``nestdesign simulate`` the report embeds (as ``simulation.<name>``) when present
SIMULATION_FIGURES = ("pointing_asd.png", "lps.png", "attitude.png")
#: per-axis metrics shown, in order
AXIS_METRICS = ("pointing_std_fsm_only_rad", "pointing_std_nested_rad", "pointing_improvement_db",
                "ttl_suppression_below_6mhz", "ttl_suppression_below_0p45mhz", "saa_peak_rad")
TTL_METRICS = ("ttl_suppression_below_6mhz", "ttl_suppression_below_0p45mhz", "ttl_crossover_hz",
               "ttl_nested_max_m_rthz")


def read_simulation(path: str | Path) -> dict[str, Any]:
    """Read and check a ``simulation.json``.

    Raises
    ------
    NestDesignError
        If the file is not JSON or not a nestdesign simulation result.
    """
    p = Path(path)
    doc = read_json_object(p, "the simulation.json of 'nestdesign simulate'", SCHEMA)
    if not isinstance(doc.get("axes"), dict):
        raise NestDesignError(f"{p}: axes: found {type(doc.get('axes')).__name__}, expected an object of axes "
                              "(the simulation.json of 'nestdesign simulate')")
    return doc


def attach_simulation(inputs: Any, path: str | Path) -> None:
    """Put a simulation result (and the figures written beside it) on a report's inputs.

    A result made from another spec than the report's is kept, with a note saying so.
    """
    p = Path(path)
    doc = read_simulation(p)
    inputs.simulation = doc
    inputs.files["simulation"] = str(p)
    for name in SIMULATION_FIGURES:
        f = p.parent / name
        if f.is_file():
            inputs.simulation_figures[f"simulation.{name}"] = f.read_bytes()
    sha = (doc.get("provenance") or {}).get("spec_sha256")
    if sha is not None and sha != inputs.spec.resolved_sha256:
        inputs.notes.append(f"simulation: {p} was made from another spec (resolved sha256 {sha[:12]}..., "
                            f"the report's is {inputs.spec.resolved_sha256[:12]}...)")


def _stat(doc: dict[str, Any], axis: str | None, key: str) -> dict[str, Any] | None:
    """``{"value", "median", "p16", "p84", "n"}`` of one metric (seed statistics when present)."""
    single = doc["axes"].get(axis, {}).get(key) if axis else (doc.get("ttl_total") or {}).get(key)
    seeds = doc.get("seeds") or {}
    st = (seeds.get("axes", {}).get(axis, {}) if axis else seeds.get("ttl_total") or {}).get(key)
    if single is None and st is None:
        return None
    out: dict[str, Any] = {"value": single}
    if st:
        out.update({k: st.get(k) for k in ("median", "p16", "p84", "n")})
    return out


def simulation_summary(inputs: Any) -> dict[str, Any] | None:
    """What the report shows of the simulation (``summary.json: simulation``), or None.

    Per axis: each headline metric (``value`` of the first seed, and ``median``/``p16``/``p84``/``n``
    over the seeds when several ran), the band, and ``budget_gain_db``: the analysis budget's
    nested-vs-FSM-only gain on the simulation's band (``budget_nested_rms_rad``,
    ``budget_fsm_only_rms_rad``), None when the spec has no pointing budget for the axis.
    """
    doc = inputs.simulation
    if doc is None:
        return None
    axes: dict[str, Any] = {}
    for axis, m in doc["axes"].items():
        band = m.get("band_hz")
        row: dict[str, Any] = {"band_hz": band}
        for key in AXIS_METRICS:
            row[key] = _stat(doc, axis, key)
        pb, fo = inputs.analysis.pointing.get(axis), inputs.fsm_only.get(axis)
        bn = bf = gain = None
        if pb is not None and fo is not None and band:
            bn, bf = pb.band_rms(*band), fo.band_rms(*band)
            gain = 20 * math.log10(bf / bn) if bn > 0 and bf > 0 else None
        row.update(budget_nested_rms_rad=bn, budget_fsm_only_rms_rad=bf, budget_gain_db=gain)
        axes[axis] = row
    prov = doc.get("provenance") or {}
    return {
        "duration_s": doc.get("duration_s"),
        "configs": doc.get("configs"),
        "seeds": (doc.get("seeds") or {}).get("seeds") or [doc.get("seed")],
        "coupled": prov.get("coupled"),
        "spec_sha256": prov.get("spec_sha256"),
        "axes": axes,
        "ttl_total": {key: _stat(doc, None, key) for key in TTL_METRICS},
    }
