"""The Loops section: margins of every view of each loop and its Bode, Nyquist and S/T figures."""

from __future__ import annotations

import math
from collections.abc import Mapping
from html import escape

from nestdesign.report.html.format import hz, img, num, seconds, table
from nestdesign.report.plots.style import format_hz

__all__ = ["margins_section"]


_MARGIN_ROWS = (
    ("UGF", lambda m: hz(m.ugf_hz)),
    ("all gain crossovers", lambda m: ", ".join(hz(f) for f in m.crossovers_hz) or "-"),
    ("phase margin", lambda m: num(m.phase_margin_deg, ".2f", "°")),
    ("gain margin", lambda m: num(m.gain_margin_db, ".2f", " dB")),
    (
        "phase crossovers",
        lambda m: (
            ", ".join(hz(f) for f in m.phase_crossovers_hz[:4])
            + (" …" if len(m.phase_crossovers_hz) > 4 else "")
            or "-"
        ),
    ),
    (
        "delay margin",
        lambda m: (
            "∞"
            if m.delay_margin_s is not None and math.isinf(m.delay_margin_s)
            else seconds(m.delay_margin_s)
        ),
    ),
    ("modulus margin", lambda m: f"{num(m.modulus_margin, '.3f')} @ {hz(m.modulus_margin_hz)}"),
    ("max |S|", lambda m: f"{num(m.s_peak_db, '.2f', ' dB')} @ {hz(m.s_peak_hz)}"),
    ("max |T|", lambda m: f"{num(m.t_peak_db, '.2f', ' dB')} @ {hz(m.t_peak_hz)}"),
    ("disk margin α", lambda m: num(m.disk_margin, ".3f")),
    (
        "disk gain / phase margin",
        lambda m: (
            f"{num(m.disk_gain_margin_db[0], '.2f')} / "
            f"+{num(m.disk_gain_margin_db[1], '.2f')} dB, {num(m.disk_phase_margin_deg, '.1f', '°')}"
        ),
    ),
    ("stable", lambda m: "yes" if m.stable else ("NO" if m.stable is False else "?")),
    (
        "stability check",
        lambda m: (
            escape(m.stability_method)
            + ("" if m.encirclements is None else f", {m.encirclements} encirclement(s)")
        ),
    ),
    ("grid", lambda m: f"{hz(m.f_min_hz)} – {hz(m.f_max_hz)}"),
)


def margins_section(inputs, pngs: Mapping[str, bytes]) -> str:
    parts = ['<section id="loops"><h2>Loops: margins and figures</h2>']
    for lname, la in inputs.analysis.loops.items():
        views = [
            (
                f"model, {la.view}"
                + (f" @ {format_hz(la.fs_hz, 6)}" if la.view == "sampled" else ""),
                la.margins,
            )
        ]
        if la.margins_continuous is not None:
            views.append(("model, continuous (design view)", la.margins_continuous))
        if la.margins_raw is not None and la.view != "raw":
            views.append(("raw measured data", la.margins_raw))
        rows = [[escape(label)] + [fn(m) for _, m in views] for label, fn in _MARGIN_ROWS]
        parts.append(f'<h3 id="loop-{escape(lname)}">{escape(lname)}</h3>')
        desc = inputs.spec.loop(lname).description
        if desc:
            parts.append(f"<p>{escape(desc)}</p>")
        if la.margins_raw is None:
            parts.append(
                '<p class="note">No raw measurement named for this loop’s plant: model view only.</p>'
            )
        parts.append(
            table(
                ["quantity"] + [v for v, _ in views], rows, num_cols=tuple(range(1, len(views) + 1))
            )
        )
        parts.append(
            img(f"{lname}.bode.png", pngs, f"{lname}: open-loop Bode with UGF, PM and GM")
        )
        parts.append('<div class="figrow">')
        parts.append(
            img(
                f"{lname}.nyquist.png",
                pngs,
                f"{lname}: Nyquist around -1 with the modulus-margin circle",
            )
        )
        parts.append(
            img(f"{lname}.sensitivity.png", pngs, f"{lname}: |S| and |T| with their goals")
        )
        parts.append("</div>")
    parts.append("</section>")
    return "".join(parts)
