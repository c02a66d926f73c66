"""The Pointing, Tuning, Warnings and Provenance sections."""

from __future__ import annotations

import math
from collections.abc import Mapping
from html import escape
from typing import Any

from nestdesign.report.html.format import BAD, OK, hz, img, num, table
from nestdesign.report.plots.style import format_hz

__all__ = ["pointing_section", "provenance_section", "tuning_section", "warnings_section"]


def pointing_section(inputs, pngs: Mapping[str, bytes]) -> str:
    a = inputs.analysis
    req = inputs.spec.requirements.pointing
    if req is None or not a.pointing:
        return (
            '<section id="pointing"><h2>Pointing budget</h2><p class="note">The spec has no pointing '
            "requirement (requirements.pointing): no budget.</p></section>"
        )
    m = req.mask
    parts = [
        '<section id="pointing"><h2>Pointing budget</h2>',
        f"<p>Mask {m.level_rad_rthz:.3g} rad/√Hz × NSF(f), NSF = √(1 + (f<sub>c</sub>/f)<sup>4</sup>), "
        f"f<sub>c</sub> = {format_hz(m.f_c_hz)}, on {hz(m.band_hz[0])} – {hz(m.band_hz[1])}"
        + (
            ""
            if not req.rms_band_hz
            else "; band-limited rms (paper eq. 3) on "
            + ", ".join(
                f"{hz(b[0])} – {hz(b[1])}" + (f" ({escape(a)})" if isinstance(req.rms_band_hz, dict) else "")
                for a, b in (req.rms_band_hz.items() if isinstance(req.rms_band_hz, dict) else [("", req.rms_band_hz)])
            )
        )
        + ".</p>",
    ]
    rows = []
    for axis, pb in a.pointing.items():
        for label, b in (("nested", pb), ("FSM only (AOCS open)", inputs.fsm_only.get(axis))):
            if b is None:
                continue
            rms = b.to_dict()["contributions_rms_rad"]
            rows.append(
                [
                    escape(axis),
                    label,
                    f"{b.worst_margin_db:+.2f} dB",
                    hz(b.worst_margin_hz),
                    num(b.rms_rad, ".3e", " rad"),
                    "<br>".join(f"{escape(k)}: {num(v, '.3e')}" for k, v in rms.items()),
                    OK if b.meets_mask else BAD,
                ]
            )
    parts.append(
        table(
            ["axis", "design", "worst margin to mask", "at", "rms", "rms per source [rad]", "mask"],
            rows,
            num_cols=(2, 3, 4),
        )
    )
    if inputs.fsm_only:
        gains = []
        for axis, pb in a.pointing.items():
            fo = inputs.fsm_only.get(axis)
            if fo is not None and pb.rms_rad and fo.rms_rad:
                gains.append(
                    f"axis {escape(axis)}: rms {20 * math.log10(fo.rms_rad / pb.rms_rad):+.1f} dB better nested"
                )
        if gains:
            parts.append(f"<p>Gain of the nested design over FSM only: {'; '.join(gains)}.</p>")
    for axis in a.pointing:
        parts.append(img(f"pointing.{axis}.png", pngs, f"axis {axis}: pointing-error ASD budget"))
    parts.append("</section>")
    return "".join(parts)


def tuning_section(inputs, pngs: Mapping[str, bytes]) -> str:
    d = inputs.design
    if d is None:
        return (
            '<section id="tuning"><h2>Tuning</h2><p class="note">No design.json: this report analyses the '
            "spec's own compensator values (tuning not run).</p></section>"
        )
    t = d.get("tuning") if isinstance(d.get("tuning"), Mapping) else {}
    obj = t.get("objective") if isinstance(t.get("objective"), Mapping) else {}
    rows = [["status", f"<b>{escape(str(d.get('status', t.get('status', '-'))))}</b>"]]
    if obj:
        unit = obj.get("unit", "")
        sense = {"max": "maximised", "min": "minimised"}.get(
            obj.get("sense"), obj.get("sense") or ""
        )
        rows.append(
            [
                "objective",
                f"<code>{escape(str(obj.get('type', '')))}</code> ({escape(sense)}) = "
                f"{num(obj.get('value'), '.6g')} {escape(str(unit or ''))}",
            ]
        )
    for key, label in (
        ("backend", "backend"),
        ("starts", "starts per stage"),
        ("seed", "seed"),
        ("wall_s", "wall time [s]"),
    ):
        if t.get(key) is not None:
            rows.append([label, num(t[key], ".4g") if key == "wall_s" else escape(str(t[key]))])
    if t.get("active_goals"):
        rows.append(
            ["active goals (within 2 % of the limit)", escape(", ".join(t["active_goals"]))]
        )
    solver = t.get("solver") if isinstance(t.get("solver"), Mapping) else {}
    for key, v in solver.items():
        if not isinstance(v, (dict, list)):
            rows.append(
                [
                    f"solver: {escape(str(key))}",
                    num(v, ".4g") if isinstance(v, float) else escape(str(v)),
                ]
            )
    parts = ['<section id="tuning"><h2>Tuning</h2>', table(["item", "value"], rows)]
    params = t.get("params") or {}
    if params:
        parts.append(
            table(
                ["tuned parameter", "value"],
                [[f"<code>{escape(k)}</code>", num(v, ".8g")] for k, v in params.items()],
                num_cols=(1,),
            )
        )
    diag = t.get("diagnosis")
    if isinstance(diag, Mapping) and (diag.get("binding") or diag.get("reasons")):
        reasons = "".join(f"<li>{escape(str(r))}</li>" for r in diag.get("reasons") or [])
        parts.append(
            f"<p><b>Diagnosis</b> ({'proven' if diag.get('proven') else 'not proven'}): binding goals "
            f"{escape(', '.join(diag.get('binding') or []))}</p><ul>{reasons}</ul>"
        )
    parts.append(img("tuning-history.png", pngs, "tuning history: objective of every local solve"))
    parts.append("</section>")
    return "".join(parts)


def warnings_section(inputs, summary: Mapping[str, Any]) -> str:
    items = "".join(f"<li>{escape(w)}</li>" for w in summary["warnings"])
    notes = "".join(f"<li>{escape(n)}</li>" for n in summary["notes"])
    body = f'<ul class="warn">{items}</ul>' if items else "<p>No warnings.</p>"
    if notes:
        body += f"<h3>Stages skipped / notes</h3><ul>{notes}</ul>"
    return f'<section id="warnings"><h2>Warnings</h2>{body}</section>'


def provenance_section(summary: Mapping[str, Any]) -> str:
    p = summary["provenance"]
    rows = [
        ["spec", escape(summary["spec"]["name"])],
        ["spec sha256 (resolved)", f"<code>{escape(str(p['spec_sha256']))}</code>"],
        ["report date", escape(p["date"])],
        ["analysis date", escape(p["analysis_date"])],
        ["seed", escape(str(p["seed"]))],
    ]
    tf = p.get("tuned_from")
    if tf:
        rows.append(
            [
                "tuned from spec",
                f"<code>{escape(str(tf.get('spec_path')))}</code><br><code>sha256 "
                f"{escape(str(tf.get('spec_sha256')))}</code><br>tuned {escape(str(tf.get('date')))} by nestdesign "
                f"{escape(str(tf.get('nestdesign_version')))}",
            ]
        )
    rows += [
        [f"version: {escape(k)}", escape(str(v))] for k, v in p["versions"].items() if v is not None
    ]
    rows += [
        [
            f"input: {escape(role)}",
            f"<code>{escape(d['path'])}</code><br><code>sha256 {escape(str(d['sha256']))}</code>",
        ]
        for role, d in p["inputs"].items()
    ]
    return (
        f'<section id="provenance"><h2>Provenance</h2>{table(["item", "value"], rows)}</section>'
    )
