"""The Plants section: plant chains, matrices, fitted models with their statistics and fit figures."""

from __future__ import annotations

from collections.abc import Mapping
from html import escape
from pathlib import Path

from nestdesign.analysis.loops import NestedSystem
from nestdesign.report.html.format import hz, img, num, roots, seconds, table
from nestdesign.report.plots.style import format_hz
from nestdesign.spec.compensators import _roots_from_hz

__all__ = ["plant_block_text", "plants_section"]


def plant_block_text(inputs, b) -> str:
    t = b.type
    if t == "model":
        return f"fitted model <code>{escape(inputs.display_path(b.path))}</code>" + (
            f", raw data <code>{escape(inputs.display_path(b.measurement))}</code>"
            if b.measurement
            else ""
        )
    if t == "measurement":
        return f"raw measurement <code>{escape(inputs.display_path(b.path))}</code>"
    if t == "zpk":
        z = _roots_from_hz(b.zeros_hz or [], "zeros_hz")
        p = _roots_from_hz(b.poles_hz or [], "poles_hz")
        d = f", delay {b.delay_s * 1e6:.4g} µs" if b.delay_s else ""
        return f"zpk: zeros {roots(z)}; poles {roots(p)}; k = {num(b.k if b.k is not None else 1.0, '.6g')}{d}"
    if t == "gain":
        return f"gain {b.k:.6g}"
    if t == "delay":
        return f"delay {b.delay_s * 1e3:.4g} ms"
    if t == "zoh":
        return f"zero-order hold at {format_hz(b.fs_hz, 6)}"
    if t == "decimator":
        return f"{b.kind or 'cic'} decimator, order {b.order or 1}, output {format_hz(b.fs_hz, 6)}"
    if t == "closed_loop":
        return f"inner loop closed: {b.function} of {escape(b.loop)}"
    if t == "matrix":
        return f"matrix {escape(b.name)}" + (" (inverse)" if b.inverse else "")
    params = ", ".join(f"{k} = {v:g}" for k, v in (b.params or {}).items())
    return f"{t} ({params})"


def plants_section(inputs, pngs: Mapping[str, bytes]) -> str:
    parts = ['<section id="plants"><h2>Plants</h2>']
    rows = []
    for lname in inputs.analysis.loops:
        for i, b in enumerate(inputs.spec.loop(lname).plant):
            rows.append([escape(lname), str(i), plant_block_text(inputs, b)])
    parts.append("<h3>Plant chains (signal order)</h3>")
    parts.append(table(["loop", "#", "block"], rows))
    if inputs.spec.matrices:
        system = NestedSystem(inputs.spec, dict(inputs.analysis.params))
        mrows = []
        for name, m in inputs.spec.matrices.items():
            vals = system.matrix(name)
            cells = "<br>".join("[" + ", ".join(f"{v:+.5g}" for v in row) + "]" for row in vals)
            src = f"<code>{escape(inputs.display_path(m.path))}</code>" if m.path else "literal"
            mrows.append(
                [
                    escape(name),
                    f'<span class="nw"><code>{cells}</code></span>',
                    src,
                    escape(m.description or ""),
                ]
            )
        parts.append("<h3>Matrices</h3>")
        parts.append(table(["matrix", "value (rows = outputs)", "source", "description"], mrows))
    if not inputs.plants:
        parts.append(
            '<p class="note">No fitted plant models in this spec (analytic blocks only): '
            "no fit table.</p>"
        )
    else:
        parts.append("<h3>Fitted models</h3>")
        frows = []
        for path, pm in inputs.plants.items():
            s = pm.stats
            frows.append(
                [
                    f"<code>{escape(inputs.display_path(path))}</code>"
                    + (f"<br>{escape(pm.name)}" if pm.name else ""),
                    roots(pm.poles),
                    roots(pm.zeros),
                    num(pm.k, ".6g"),
                    seconds(pm.delay_s, pm.delay_sigma_s),
                    "-"
                    if not pm.band_hz
                    else f'<span class="nw">{hz(pm.band_hz[0])} –</span> <span class="nw">{hz(pm.band_hz[1])}</span>',
                    "-"
                    if s is None
                    else f"{s.chi2:.4g} / {s.dof} = {s.chi2_dof:.3g} ({escape(s.weights)})",
                    "-" if s is None else f"{s.rms_rel_error:.3g} / {s.max_rel_error:.3g}",
                    "-" if s is None else ("reached" if s.reached_noise_floor else "NOT reached"),
                ]
            )
        parts.append(
            table(
                [
                    "model",
                    "poles (Hz, Q)",
                    "zeros (Hz, Q)",
                    "gain k",
                    "delay",
                    "band",
                    "χ² / dof",
                    "rms / max |ΔH/H|",
                    "noise floor",
                ],
                frows,
                num_cols=(3, 4),
            )
        )
        for path in inputs.plants:
            parts.append(
                img(
                    f"plant.{Path(path).stem}.png",
                    pngs,
                    f"{inputs.display_path(path)}: measured data vs fit",
                )
            )
    parts.append("</section>")
    return "".join(parts)
