"""The report's simulation section (HTML) from :func:`nestdesign.report.simulation.simulation_summary`."""

from __future__ import annotations

from collections.abc import Mapping
from html import escape
from typing import Any

from nestdesign.report.html.format import hz, img, table
from nestdesign.report.simulation import AXIS_METRICS

__all__ = ["simulation_section"]

_LABELS = {
    "pointing_std_fsm_only_rad": ("pointing rms, FSM only", "rad"),
    "pointing_std_nested_rad": ("pointing rms, nested", "rad"),
    "pointing_improvement_db": ("nested vs FSM-only gain", "dB"),
    "ttl_suppression_below_6mhz": ("TTL suppression < 6 mHz", "x"),
    "ttl_suppression_below_0p45mhz": ("TTL suppression < 0.45 mHz", "x"),
    "saa_peak_rad": ("attitude peak (nested)", "rad"),
    "ttl_crossover_hz": ("TTL crossover", "Hz"),
    "ttl_nested_max_m_rthz": ("nested TTL, max", "m/√Hz"),
}


def _cell(st: Mapping[str, Any] | None) -> str:
    if st is None:
        return "-"
    fmt = ".4g"
    if st.get("median") is not None:
        return (f"{st['median']:{fmt}} [{st['p16']:{fmt}}, {st['p84']:{fmt}}]"
                if st.get("p16") is not None else f"{st['median']:{fmt}}")
    return "-" if st.get("value") is None else f"{st['value']:{fmt}}"


def simulation_section(summary: Mapping[str, Any] | None, pngs: Mapping[str, bytes]) -> str:
    """The ``#simulation`` section, or "" when no simulation result was given."""
    if summary is None:
        return ""
    seeds = summary.get("seeds") or []
    n = len(seeds)
    parts = [
        '<section id="simulation"><h2>Simulation</h2>',
        f"<p>{(summary.get('duration_s') or 0) / 3600:.4g} h, configurations "
        f"{escape(', '.join(summary.get('configs') or []))}, axes "
        f"{'coupled' if summary.get('coupled') else 'decoupled'}; "
        + (f"{n} realisations (seeds {escape(', '.join(str(s) for s in seeds))}): median [16-84 %]."
           if n > 1 else f"one realisation (seed {escape(str(seeds[0] if seeds else None))}).")
        + "</p>",
    ]
    axes = summary["axes"]
    rows = []
    for key in AXIS_METRICS:
        label, unit = _LABELS[key]
        rows.append([escape(label), unit, *(_cell(axes[a].get(key)) for a in axes)])
    parts.append(table(["metric", "unit", *axes], rows, num_cols=tuple(range(2, 2 + len(axes)))))
    gains = []
    for a, r in axes.items():
        sim = r.get("pointing_improvement_db")
        band = r.get("band_hz")
        if r.get("budget_gain_db") is None or sim is None or not band:
            continue
        gains.append(f"axis {escape(a)} ({hz(band[0])} – {hz(band[1])}): budget {r['budget_gain_db']:+.2f} dB "
                     f"(rms {r['budget_fsm_only_rms_rad']:.3e} → {r['budget_nested_rms_rad']:.3e} rad), "
                     f"simulation {_cell(sim)} dB")
    if gains:
        parts.append("<p>Nested vs FSM-only gain, analysis budget on the simulation's band and simulation: "
                     + "; ".join(gains) + ".</p>")
    ttl = summary.get("ttl_total") or {}
    if any(v is not None for v in ttl.values()):
        parts.append("<p>Total LPS (both axes): " + "; ".join(
            f"{escape(_LABELS[k][0] if k in _LABELS else k)} {_cell(v)} {escape(_LABELS.get(k, ('', ''))[1])}"
            for k, v in ttl.items() if v is not None) + ".</p>")
    for name, cap in (("simulation.pointing_asd.png", "simulated pointing ASD per configuration (paper Fig. 4)"),
                      ("simulation.lps.png", "simulated LPS and its ASD (paper Fig. 5)"),
                      ("simulation.attitude.png", "simulated attitude angles (paper Fig. 3)")):
        parts.append(img(name, pngs, cap))
    parts.append("</section>")
    return "".join(parts)
