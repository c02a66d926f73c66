"""HTML rendering of the design report (see :mod:`nestdesign.report`): one self-contained page.

No external resources: CSS inline, figures as ``data:image/png;base64`` URIs.  Every number shown
comes from the analysis / design / coefficient documents passed in; nothing is recomputed here
except the discrete controller the analysis itself uses when no ``coefficients.json`` exists.
"""

from __future__ import annotations

import base64
import math
from collections.abc import Iterable, Mapping, Sequence
from html import escape
from typing import Any

from nestdesign.analysis.loops import NestedSystem
from nestdesign.lti.zpk import format_roots_hz
from nestdesign.report.plots.analysis import format_hz
from nestdesign.spec.compensators import _roots_from_hz

__all__ = ["render_html"]

OK = '<span class="ok">✓</span>'
BAD = '<span class="bad">✗</span>'

CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,Helvetica,Arial,sans-serif;margin:0;color:#1b1b1b;
background:#fafafa;line-height:1.4}
main{max-width:1180px;margin:0 auto;padding:1.2em 2em 3em;background:#fff}
h1{font-size:1.6em;margin:.3em 0 .1em}h2{border-bottom:2px solid #1f4e9c;padding-bottom:.15em;margin-top:1.8em}
h3{margin:1.2em 0 .4em}
nav{font-size:.92em;margin:.6em 0 1em}nav a{margin-right:1em;color:#1f4e9c;text-decoration:none}
table{border-collapse:collapse;margin:.5em 0 1em;font-size:.9em}
th,td{border:1px solid #d0d0d0;padding:.28em .6em;text-align:left;vertical-align:top}
th{background:#eef2f8}td.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}
tr.fail td{background:#fdecea}tr.softfail td{background:#fff6e0}
.ok{color:#1a7f37;font-weight:bold}.bad{color:#c62828;font-weight:bold}
.verdict{font-size:1.15em;padding:.5em .9em;border-radius:6px;display:inline-block;margin:.4em 0}
.verdict.met{background:#e6f4ea;color:#14532d}.verdict.violated{background:#fdecea;color:#7f1d1d}
.verdict.soft{background:#fff6e0;color:#7c4a03}
.meta{color:#555;font-size:.9em}.note{color:#555;font-style:italic}
figure{margin:.6em 0 1.2em}figure img{max-width:100%;border:1px solid #e2e2e2}.figrow figure img{width:100%}
figcaption{font-size:.85em;color:#555}
.figrow{display:flex;flex-wrap:wrap;gap:1em;align-items:flex-start}.figrow figure{flex:1 1 420px;min-width:0}
code,pre{font-family:ui-monospace,SFMono-Regular,Menlo,Consolas,monospace;font-size:.88em}
ul.warn li{color:#7c4a03}.nw{white-space:nowrap}
"""


# ----------------------------------------------------------------------------- small formatters
def _num(x: Any, fmt: str = ".4g", unit: str = "") -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    try:
        xf = float(x)
    except (TypeError, ValueError):
        return escape(str(x))
    if math.isinf(xf):
        return "∞" if xf > 0 else "-∞"
    if math.isnan(xf):
        return "-"
    out = f"{xf:{fmt}}"
    if out.startswith("-") and float(out) == 0.0:
        out = out[1:]  # no "-0.00"
    return out + unit


def _hz(x: Any) -> str:
    return "-" if x is None else format_hz(float(x))


def _seconds(x: float | None, sigma: float | None = None) -> str:
    """``195.7 µs ± 1.1 µs``, ``99.64 ms ± 0.27 ms`` (one unit for value and 1-sigma)."""
    if x is None:
        return "-"
    a = abs(x)
    scale, unit = (
        (1.0, "s")
        if a >= 1
        else ((1e-3, "ms") if a >= 1e-3 else ((1e-6, "µs") if a > 0 else (1.0, "s")))
    )
    out = f"{x / scale:.4g} {unit}"
    if sigma:
        out += f" ± {sigma / scale:.2g} {unit}"
    return out


def _table(
    header: Sequence[str],
    rows: Iterable[Sequence[str]],
    classes: Sequence[str] | None = None,
    num_cols: Sequence[int] = (),
    table_id: str | None = None,
) -> str:
    h = "".join(f"<th>{escape(c)}</th>" for c in header)
    body = []
    for k, r in enumerate(rows):
        cls = f' class="{classes[k]}"' if classes and classes[k] else ""
        cells = "".join(
            f'<td class="num">{c}</td>' if i in num_cols else f"<td>{c}</td>"
            for i, c in enumerate(r)
        )
        body.append(f"<tr{cls}>{cells}</tr>")
    tid = f' id="{table_id}"' if table_id else ""
    return f"<table{tid}><thead><tr>{h}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _img(name: str, pngs: Mapping[str, bytes], caption: str) -> str:
    data = pngs.get(name)
    if data is None:
        return ""
    b64 = base64.b64encode(data).decode("ascii")
    return (
        f'<figure><img src="data:image/png;base64,{b64}" alt="{escape(caption)}" '
        f'data-file="figures/{escape(name)}"><figcaption>{escape(caption)} '
        f"(<code>figures/{escape(name)}</code>)</figcaption></figure>"
    )


# ----------------------------------------------------------------------------- goals
def _goal_value(goal: str, v: Any) -> str:
    if v is None:
        return "-"
    if goal == "stable":
        return "yes" if v else "NO"
    if goal == "ugf_hz":
        return _hz(v)
    if goal == "pm_min_deg":
        return _num(v, ".2f", "°")
    if goal in ("gm_min_db", "s_peak_max_db", "mask_margin_db") or goal.startswith("s_bounds"):
        return _num(v, "+.2f" if goal == "mask_margin_db" else ".2f", " dB")
    return _num(v, ".3g")


def _goal_limit(goal: str, limit: Any, spec_goals=None, at_hz: float | None = None) -> str:
    if goal == "stable":
        return "closed loop stable"
    if goal == "ugf_hz":
        lo, hi = limit
        if hi is None or (isinstance(hi, float) and math.isinf(hi)):
            return f"≥ {_hz(lo)}"
        return f"{_hz(lo)} – {_hz(hi)}"
    if goal == "pm_min_deg":
        return f"≥ {_num(limit, 'g')}°"
    if goal == "gm_min_db":
        return f"≥ {_num(limit, 'g')} dB"
    if goal == "modulus_margin_min":
        return f"≥ {_num(limit, 'g')} (max|S| ≤ {-20 * math.log10(float(limit)):.2f} dB)"
    if goal == "s_peak_max_db":
        return f"max|S| ≤ {_num(limit, 'g')} dB"
    if goal == "mask_margin_db":
        return f"total ≤ mask (worst @ {_hz(at_hz)})"
    if goal.startswith("s_bounds") and spec_goals is not None:
        i = int(goal[len("s_bounds[") : -1])
        b = spec_goals.s_bounds[i]
        where = (
            f"at {_hz(b.f_hz)}"
            if b.f_hz is not None
            else f"on {_hz(b.band_hz[0])} – {_hz(b.band_hz[1])}"
        )
        return f"|{b.function}| ≤ {b.max_db:g} dB {where}"
    return escape(str(limit))


def _summary_section(inputs, summary: Mapping[str, Any]) -> str:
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
                _goal_value(r["goal"], r["value"]),
                escape(_goal_limit(r["goal"], r["limit"], spec_goals, r.get("at_hz"))),
                _num(norm, ".3f"),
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
    table = _table(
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
        f'<section id="summary"><h2>Summary</h2>{verdict}{table}{expl}'
        f"<h3>Loops at a glance</h3>{_overview_table(inputs)}</section>"
    )


def _overview_table(inputs) -> str:
    """One row per loop: rate, designated margins, the raw-data UGF/PM, goals met."""
    rows = []
    for lname, la in inputs.analysis.loops.items():
        m, r = la.margins, la.margins_raw
        n_ok = sum(g.met for g in la.goals)
        rows.append(
            [
                f'<a href="#loop-{escape(lname)}">{escape(lname)}</a>',
                "continuous" if la.fs_hz is None else format_hz(la.fs_hz, 6),
                _hz(m.ugf_hz),
                _num(m.phase_margin_deg, ".2f", "°"),
                _num(m.gain_margin_db, ".2f", " dB"),
                _num(m.modulus_margin, ".3f"),
                "yes" if m.stable else "NO",
                "-" if r is None else _hz(r.ugf_hz),
                "-" if r is None else _num(r.phase_margin_deg, ".2f", "°"),
                f"{OK if n_ok == len(la.goals) else BAD} {n_ok}/{len(la.goals)}",
            ]
        )
    return _table(
        ["loop", "rate", "UGF", "PM", "GM", "mod. margin", "stable", "raw UGF", "raw PM", "goals"],
        rows,
        num_cols=(2, 3, 4, 5, 7, 8),
        table_id="overview-table",
    )


# ----------------------------------------------------------------------------- margins
_MARGIN_ROWS = (
    ("UGF", lambda m: _hz(m.ugf_hz)),
    ("all gain crossovers", lambda m: ", ".join(_hz(f) for f in m.crossovers_hz) or "-"),
    ("phase margin", lambda m: _num(m.phase_margin_deg, ".2f", "°")),
    ("gain margin", lambda m: _num(m.gain_margin_db, ".2f", " dB")),
    (
        "phase crossovers",
        lambda m: (
            ", ".join(_hz(f) for f in m.phase_crossovers_hz[:4])
            + (" …" if len(m.phase_crossovers_hz) > 4 else "")
            or "-"
        ),
    ),
    (
        "delay margin",
        lambda m: (
            "∞"
            if m.delay_margin_s is not None and math.isinf(m.delay_margin_s)
            else _seconds(m.delay_margin_s)
        ),
    ),
    ("modulus margin", lambda m: f"{_num(m.modulus_margin, '.3f')} @ {_hz(m.modulus_margin_hz)}"),
    ("max |S|", lambda m: f"{_num(m.s_peak_db, '.2f', ' dB')} @ {_hz(m.s_peak_hz)}"),
    ("max |T|", lambda m: f"{_num(m.t_peak_db, '.2f', ' dB')} @ {_hz(m.t_peak_hz)}"),
    ("disk margin α", lambda m: _num(m.disk_margin, ".3f")),
    (
        "disk gain / phase margin",
        lambda m: (
            f"{_num(m.disk_gain_margin_db[0], '.2f')} / "
            f"+{_num(m.disk_gain_margin_db[1], '.2f')} dB, {_num(m.disk_phase_margin_deg, '.1f', '°')}"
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
    ("grid", lambda m: f"{_hz(m.f_min_hz)} – {_hz(m.f_max_hz)}"),
)


def _margins_section(inputs, pngs: Mapping[str, bytes]) -> str:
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
            _table(
                ["quantity"] + [v for v, _ in views], rows, num_cols=tuple(range(1, len(views) + 1))
            )
        )
        parts.append(
            _img(f"{lname}.bode.png", pngs, f"{lname}: open-loop Bode with UGF, PM and GM")
        )
        parts.append('<div class="figrow">')
        parts.append(
            _img(
                f"{lname}.nyquist.png",
                pngs,
                f"{lname}: Nyquist around -1 with the modulus-margin circle",
            )
        )
        parts.append(
            _img(f"{lname}.sensitivity.png", pngs, f"{lname}: |S| and |T| with their goals")
        )
        parts.append("</div>")
    parts.append("</section>")
    return "".join(parts)


# ----------------------------------------------------------------------------- plants
def _roots(roots) -> str:
    items = format_roots_hz(roots)
    return "<br>".join(f'<span class="nw">{escape(i)}</span>' for i in items) if items else "none"


def _plant_block_text(inputs, b) -> str:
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
        return f"zpk: zeros {_roots(z)}; poles {_roots(p)}; k = {_num(b.k if b.k is not None else 1.0, '.6g')}{d}"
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


def _plants_section(inputs, pngs: Mapping[str, bytes]) -> str:
    from pathlib import Path

    parts = ['<section id="plants"><h2>Plants</h2>']
    rows = []
    for lname in inputs.analysis.loops:
        for i, b in enumerate(inputs.spec.loop(lname).plant):
            rows.append([escape(lname), str(i), _plant_block_text(inputs, b)])
    parts.append("<h3>Plant chains (signal order)</h3>")
    parts.append(_table(["loop", "#", "block"], rows))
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
        parts.append(_table(["matrix", "value (rows = outputs)", "source", "description"], mrows))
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
                    _roots(pm.poles),
                    _roots(pm.zeros),
                    _num(pm.gain, ".6g"),
                    _seconds(pm.delay_s, pm.delay_sigma_s),
                    "-"
                    if not pm.band_hz
                    else f'<span class="nw">{_hz(pm.band_hz[0])} –</span> <span class="nw">{_hz(pm.band_hz[1])}</span>',
                    "-"
                    if s is None
                    else f"{s.chi2:.4g} / {s.dof} = {s.chi2_dof:.3g} ({escape(s.weights)})",
                    "-" if s is None else f"{s.rms_rel_error:.3g} / {s.max_rel_error:.3g}",
                    "-" if s is None else ("reached" if s.reached_noise_floor else "NOT reached"),
                ]
            )
        parts.append(
            _table(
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
                _img(
                    f"plant.{Path(path).stem}.png",
                    pngs,
                    f"{inputs.display_path(path)}: measured data vs fit",
                )
            )
    parts.append("</section>")
    return "".join(parts)


# ----------------------------------------------------------------------------- compensators
def _discrete(inputs, lname: str) -> tuple[dict | None, str]:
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


def _compensators_section(inputs) -> str:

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
                    ", ".join(f"{escape(k)} = {_num(v, '.8g')}" for k, v in vals.items()) or "-",
                ]
            )
        parts.append(_table(["block", "type", "parameters"], brows))
        z = la.compensator
        parts.append(
            _table(
                ["continuous C(s)", ""],
                [
                    ["zeros (Hz, Q)", _roots(z.zeros)],
                    ["poles (Hz, Q)", _roots(z.poles)],
                    ["k (of k·∏(s−z)/∏(s−p), rad/s)", _num(z.k, ".10g")],
                ],
            )
        )
        c, src = _discrete(inputs, lname)
        if c is None:
            parts.append('<p class="note">Continuous loop (no fs_hz): no discrete controller.</p>')
            continue
        pw = c.get("prewarp_hz")
        parts.append(
            f"<p>Discrete controller at {format_hz(float(c['fs_hz']), 8)}, method "
            f"<code>{escape(str(c.get('method')))}</code>"
            + (f", prewarp {_hz(pw)}" if pw else "")
            + f" — {escape(src)}. Rows "
            "<code>[b0, b1, b2, 1, a1, a2]</code>, all gain included, controller alone "
            "(no hold or computation delay).</p>"
        )
        srows = [[str(i)] + [f"{float(x):.12g}" for x in row] for i, row in enumerate(c["sos"])]
        parts.append(
            _table(
                ["section", "b0", "b1", "b2", "a0", "a1", "a2"], srows, num_cols=tuple(range(1, 7))
            )
        )
    parts.append("</section>")
    return "".join(parts)


# ----------------------------------------------------------------------------- pointing, tuning, rest
def _pointing_section(inputs, pngs: Mapping[str, bytes]) -> str:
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
        f"f<sub>c</sub> = {format_hz(m.f_c_hz)}, on {_hz(m.band_hz[0])} – {_hz(m.band_hz[1])}"
        + (
            ""
            if not req.rms_band_hz
            else f"; band-limited rms (paper eq. 3) on {_hz(req.rms_band_hz[0])} – {_hz(req.rms_band_hz[1])}"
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
                    _hz(b.worst_margin_hz),
                    _num(b.rms_rad, ".3e", " rad"),
                    "<br>".join(f"{escape(k)}: {_num(v, '.3e')}" for k, v in rms.items()),
                    OK if b.meets_mask else BAD,
                ]
            )
    parts.append(
        _table(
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
        parts.append(_img(f"pointing.{axis}.png", pngs, f"axis {axis}: pointing-error ASD budget"))
    parts.append("</section>")
    return "".join(parts)


def _tuning_section(inputs, pngs: Mapping[str, bytes]) -> str:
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
                f"{_num(obj.get('value'), '.6g')} {escape(str(unit or ''))}",
            ]
        )
    for key, label in (
        ("backend", "backend"),
        ("starts", "starts per stage"),
        ("seed", "seed"),
        ("wall_s", "wall time [s]"),
    ):
        if t.get(key) is not None:
            rows.append([label, _num(t[key], ".4g") if key == "wall_s" else escape(str(t[key]))])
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
                    _num(v, ".4g") if isinstance(v, float) else escape(str(v)),
                ]
            )
    parts = ['<section id="tuning"><h2>Tuning</h2>', _table(["item", "value"], rows)]
    params = t.get("params") or {}
    if params:
        parts.append(
            _table(
                ["tuned parameter", "value"],
                [[f"<code>{escape(k)}</code>", _num(v, ".8g")] for k, v in params.items()],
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
    parts.append(_img("tuning-history.png", pngs, "tuning history: objective of every local solve"))
    parts.append("</section>")
    return "".join(parts)


def _warnings_section(inputs, summary: Mapping[str, Any]) -> str:
    items = "".join(f"<li>{escape(w)}</li>" for w in summary["warnings"])
    notes = "".join(f"<li>{escape(n)}</li>" for n in summary["notes"])
    body = f'<ul class="warn">{items}</ul>' if items else "<p>No warnings.</p>"
    if notes:
        body += f"<h3>Stages skipped / notes</h3><ul>{notes}</ul>"
    return f'<section id="warnings"><h2>Warnings</h2>{body}</section>'


def _provenance_section(summary: Mapping[str, Any]) -> str:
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
        f'<section id="provenance"><h2>Provenance</h2>{_table(["item", "value"], rows)}</section>'
    )


def render_html(inputs, summary: Mapping[str, Any], pngs: Mapping[str, bytes]) -> str:
    """The complete ``index.html`` text.

    Parameters
    ----------
    inputs : nestdesign.report.ReportInputs
        Loaded results.
    summary : mapping
        :func:`nestdesign.report.build_summary` output.
    pngs : mapping
        Figure file name -> PNG bytes (embedded as data URIs).
    """
    spec = inputs.spec
    title = f"nestdesign report — {spec.name}"
    nav = "".join(
        f'<a href="#{a}">{t}</a>'
        for a, t in (
            ("summary", "Summary"),
            ("loops", "Loops"),
            ("pointing", "Pointing"),
            ("plants", "Plants"),
            ("compensators", "Compensators"),
            ("tuning", "Tuning"),
            ("warnings", "Warnings"),
            ("provenance", "Provenance"),
        )
    )
    stages = summary["stages"]
    stage_txt = " · ".join(
        f"{k} {'— (skipped)' if v.get('status') == 'skipped' else '✓'}" for k, v in stages.items()
    )
    head = (
        f'<h1>{escape(title)}</h1><p class="meta">{escape(spec.description)}<br>'
        f"{escape(summary['provenance']['date'])} · nestdesign {escape(summary['provenance']['nestdesign_version'])}"
        f" · stages: {escape(stage_txt)}</p><nav>{nav}</nav>"
    )
    body = "".join(
        [
            head,
            _summary_section(inputs, summary),
            _margins_section(inputs, pngs),
            _pointing_section(inputs, pngs),
            _plants_section(inputs, pngs),
            _compensators_section(inputs),
            _tuning_section(inputs, pngs),
            _warnings_section(inputs, summary),
            _provenance_section(summary),
        ]
    )
    return (
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f'<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>{escape(title)}</title><style>{CSS}</style></head>"
        f"<body><main>{body}</main></body></html>\n"
    )
