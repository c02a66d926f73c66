"""The Plants section: plant chains, matrices, fitted models with their statistics and fit figures."""

from __future__ import annotations

from collections.abc import Mapping
from html import escape
from pathlib import Path

from nestdesign.analysis.loops import NestedSystem
from nestdesign.report.html.format import hz, img, num, roots, seconds, table
from nestdesign.report.plots.style import format_hz
from nestdesign.spec.params import roots_from_hz
from nestdesign.spec.plant_blocks import TextFormat

__all__ = ["plant_block_text", "plants_section"]


class _HtmlFormat(TextFormat):
    """Pieces of a plant block's description (plant-block registry ``describe``) as HTML."""

    def __init__(self, inputs) -> None:
        self.inputs = inputs

    def text(self, s: str) -> str:
        return escape(s)

    def path(self, p: str) -> str:
        return f"<code>{escape(self.inputs.display_path(p))}</code>"

    def hz(self, f: float) -> str:
        return format_hz(f, 6)

    def number(self, x: float) -> str:
        return num(x, ".6g")

    def roots(self, items) -> str:
        return roots(roots_from_hz(items, "roots"))


def plant_block_text(inputs, b) -> str:
    """One line per plant block, from the plant-block registry's ``describe``."""
    return b.block_type.text(b, _HtmlFormat(inputs))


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
