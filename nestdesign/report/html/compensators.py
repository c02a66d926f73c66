"""The Compensators section: block parameters, continuous zpk and the discrete SOS of each loop."""

from __future__ import annotations

from html import escape

from nestdesign.analysis.loops import NestedSystem
from nestdesign.report.html.format import hz, num, roots, table
from nestdesign.report.plots.style import format_hz

__all__ = ["compensators_section", "discrete_controller"]


def discrete_controller(inputs, lname: str) -> tuple[dict | None, str]:
    """(controller dict with fs_hz/method/prewarp_hz/sos, source note) of a sampled loop."""
    coeffs = (inputs.coefficients or {}).get("loops", {})
    if lname in coeffs:
        c = coeffs[lname]
        return c, "from coefficients.json (exported)"
    loop = inputs.spec.loop(lname)
    if loop.fs_hz is None:
        return None, ""

    dc = NestedSystem(inputs.spec, dict(inputs.analysis.params)).discrete_compensator(lname)
    return (
        {
            "fs_hz": dc.fs_hz,
            "method": dc.method,
            "prewarp_hz": dc.prewarp_hz,
            "sos": dc.sos.tolist(),
        },
        "as used by the analysis (no coefficients.json exported)",
    )


def compensators_section(inputs) -> str:
    system = NestedSystem(inputs.spec, dict(inputs.analysis.params))
    parts = ['<section id="compensators"><h2>Compensators</h2>']
    for lname, la in inputs.analysis.loops.items():
        parts.append(f"<h3>{escape(lname)}</h3>")
        brows = []
        for label, btype, vals in system.compensator_values(lname):
            brows.append(
                [
                    escape(label),
                    escape(btype),
                    ", ".join(f"{escape(k)} = {num(v, '.8g')}" for k, v in vals.items()) or "-",
                ]
            )
        parts.append(table(["block", "type", "parameters"], brows))
        z = la.compensator
        parts.append(
            table(
                ["continuous C(s)", ""],
                [
                    ["zeros (Hz, Q)", roots(z.zeros)],
                    ["poles (Hz, Q)", roots(z.poles)],
                    ["k (of k·∏(s−z)/∏(s−p), rad/s)", num(z.k, ".10g")],
                ],
            )
        )
        c, src = discrete_controller(inputs, lname)
        if c is None:
            parts.append('<p class="note">Continuous loop (no fs_hz): no discrete controller.</p>')
            continue
        pw = c.get("prewarp_hz")
        parts.append(
            f"<p>Discrete controller at {format_hz(float(c['fs_hz']), 8)}, method "
            f"<code>{escape(str(c.get('method')))}</code>"
            + (f", prewarp {hz(pw)}" if pw else "")
            + f" — {escape(src)}. Rows "
            "<code>[b0, b1, b2, 1, a1, a2]</code>, all gain included, controller alone "
            "(no hold or computation delay).</p>"
        )
        srows = [[str(i)] + [f"{float(x):.12g}" for x in row] for i, row in enumerate(c["sos"])]
        parts.append(
            table(
                ["section", "b0", "b1", "b2", "a0", "a1", "a2"], srows, num_cols=tuple(range(1, 7))
            )
        )
    parts.append("</section>")
    return "".join(parts)
