"""The Summary section: every goal with its value, requirement and verdict; the loops at a glance."""

from __future__ import annotations

import math
from collections.abc import Mapping
from html import escape
from typing import Any

from nestdesign.report.html.format import BAD, OK, hz, num, table
from nestdesign.report.plots.style import format_hz

__all__ = ["goal_limit", "goal_value", "overview_table", "summary_section"]


def goal_value(goal: str, v: Any) -> str:
    if v is None:
        return "-"
    if goal == "stable":
        return "yes" if v else "NO"
    if goal == "ugf_hz":
        return hz(v)
    if goal == "pm_min_deg":
        return num(v, ".2f", "°")
    if goal in ("gm_min_db", "s_peak_max_db", "mask_margin_db") or goal.startswith("s_bounds"):
        return num(v, "+.2f" if goal == "mask_margin_db" else ".2f", " dB")
    return num(v, ".3g")


def goal_limit(goal: str, limit: Any, spec_goals=None, at_hz: float | None = None) -> str:
    if goal == "stable":
        return "closed loop stable"
    if goal == "ugf_hz":
        lo, hi = limit
        if hi is None or (isinstance(hi, float) and math.isinf(hi)):
            return f"≥ {hz(lo)}"
        return f"{hz(lo)} – {hz(hi)}"
    if goal == "pm_min_deg":
        return f"≥ {num(limit, 'g')}°"
    if goal == "gm_min_db":
        return f"≥ {num(limit, 'g')} dB"
    if goal == "modulus_margin_min":
        return f"≥ {num(limit, 'g')} (max|S| ≤ {-20 * math.log10(float(limit)):.2f} dB)"
    if goal == "s_peak_max_db":
        return f"max|S| ≤ {num(limit, 'g')} dB"
    if goal == "mask_margin_db":
        return f"total ≤ mask (worst @ {hz(at_hz)})"
    if goal.startswith("s_bounds") and spec_goals is not None:
        i = int(goal[len("s_bounds[") : -1])
        b = spec_goals.s_bounds[i]
        where = (
            f"at {hz(b.f_hz)}"
            if b.f_hz is not None
            else f"on {hz(b.band_hz[0])} – {hz(b.band_hz[1])}"
        )
        return f"|{b.function}| ≤ {b.max_db:g} dB {where}"
    return escape(str(limit))


def summary_section(inputs, summary: Mapping[str, Any]) -> str:
    rows, classes = [], []
    for r in summary["goals"]:
        spec_goals = None
        if r["kind"] == "loop":
            spec_goals = inputs.spec.loop(r["loop"]).goals
        norm = r["normalized"]
        slack = r["slack"]
        rows.append(
            [
                escape(r["loop"]),
                escape(r["goal"]),
                goal_value(r["goal"], r["value"]),
                escape(goal_limit(r["goal"], r["limit"], spec_goals, r.get("at_hz"))),
                num(norm, ".3f"),
                "-" if slack is None else f"{100 * slack:+.1f} %",
                "hard" if r["hard"] else "soft",
                OK if r["met"] else BAD,
            ]
        )
        classes.append("" if r["met"] else ("fail" if r["hard"] else "softfail"))
    n_fail = sum(1 for r in summary["goals"] if not r["met"])
    n = len(summary["goals"])
    if summary["verdict"] == "met":
        verdict = f'<div class="verdict met">✓ all {n} goals met</div>'
    elif summary["verdict"] == "hard goals met":
        verdict = f'<div class="verdict soft">✓ hard goals met; {n_fail} soft goal(s) of {n} not met</div>'
    else:
        verdict = f'<div class="verdict violated">✗ {n_fail} of {n} goals violated</div>'
    goals_table = table(
        ["loop", "goal", "value", "requirement", "normalised (≤ 1 met)", "slack", "type", ""],
        rows,
        classes,
        num_cols=(2, 4, 5),
        table_id="summary-table",
    )
    expl = (
        '<p class="meta">Normalised value as in MATLAB <code>systune</code>: ≤ 1 means met; '
        "slack = 1 − normalised. Checked on the designated view of each loop (sampled-data when the loop "
        "has a controller rate), on a grid that reaches its Nyquist frequency.</p>"
    )
    return (
        f'<section id="summary"><h2>Summary</h2>{verdict}{goals_table}{expl}'
        f"<h3>Loops at a glance</h3>{overview_table(inputs)}</section>"
    )


def overview_table(inputs) -> str:
    """One row per loop: rate, designated margins, the raw-data UGF/PM, goals met."""
    rows = []
    for lname, la in inputs.analysis.loops.items():
        m, r = la.margins, la.margins_raw
        n_ok = sum(g.met for g in la.goals)
        rows.append(
            [
                f'<a href="#loop-{escape(lname)}">{escape(lname)}</a>',
                "continuous" if la.fs_hz is None else format_hz(la.fs_hz, 6),
                hz(m.ugf_hz),
                num(m.phase_margin_deg, ".2f", "°"),
                num(m.gain_margin_db, ".2f", " dB"),
                num(m.modulus_margin, ".3f"),
                "yes" if m.stable else "NO",
                "-" if r is None else hz(r.ugf_hz),
                "-" if r is None else num(r.phase_margin_deg, ".2f", "°"),
                f"{OK if n_ok == len(la.goals) else BAD} {n_ok}/{len(la.goals)}",
            ]
        )
    return table(
        ["loop", "rate", "UGF", "PM", "GM", "mod. margin", "stable", "raw UGF", "raw PM", "goals"],
        rows,
        num_cols=(2, 3, 4, 5, 7, 8),
        table_id="overview-table",
    )
