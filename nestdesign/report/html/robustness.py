"""The report's robustness section: a Monte-Carlo result (``montecarlo.json``) and/or a robust
tuning summary (``robust.json``, nominal and robust designs side by side)."""

from __future__ import annotations

import html
from typing import Any, Mapping

from nestdesign.report.html.format import img

__all__ = ["robustness_section", "summary_rows"]


def _g(x: Any, fmt: str = ".4g") -> str:
    return "-" if x is None else format(x, fmt)


def summary_rows(doc: Mapping[str, Any]) -> list[list[str]]:
    """One row per loop and metric: nominal, median, q05, q95, worst (draw index)."""
    rows = []
    for loop, ms in doc["loops"].items():
        for metric in ("ugf_hz", "phase_margin_deg", "gain_margin_db", "modulus_margin", "disk_margin"):
            s = ms.get(metric)
            if s is None:
                continue
            w = s.get("worst") or {}
            rows.append([loop, metric, _g(s["nominal"]), _g(s["median"]), _g(s["q05"]), _g(s["q95"]),
                         f"{_g(w.get('value'))} (#{w.get('index')})" if w else "-"])
    return rows


def _yield_row(label: str, y: Mapping[str, Any], extra: str = "") -> str:
    return (f"<tr><td>{html.escape(label)}</td><td>{y['value']:.3f}</td>"
            f"<td>[{y['ci_low']:.3f}, {y['ci_high']:.3f}]</td><td>{y['k']}/{y['n']}</td><td>{extra}</td></tr>")


def robustness_section(doc: Mapping[str, Any] | None, robust: Mapping[str, Any] | None,
                       pngs: Mapping[str, bytes]) -> str:
    """The report's robustness section (HTML): the Monte-Carlo result ``doc`` (``montecarlo.json``)
    and/or a robust tuning summary ``robust`` (``robust.json``: nominal and robust designs side by
    side); empty when neither is given."""
    if doc is None and robust is None:
        return ""
    parts = ["<section id='robustness'><h2>Robustness</h2>"]
    head = ("<table><tr><th>design</th><th>yield (every hard goal)</th><th>95 % interval</th>"
            "<th>draws</th><th>note</th></tr>")
    if robust is not None:
        v = robust["verification"]
        parts.append(f"<p>Robust tuning ({html.escape(robust['scenario_source'])}, {robust['scenarios']} "
                     f"scenarios, {robust['rounds']} back-off rounds): status <b>{html.escape(robust['status'])}"
                     f"</b>; yields on {v['samples']} fresh draws (seed {v['seed']}), target "
                     f"{robust['target_yield']:.3g}.</p>")
        parts.append(head)
        parts.append(_yield_row("nominal design", v["nominal"]["yield"],
                                html.escape(", ".join(f"{k} {n}" for k, n in v["nominal"]["failed_goals"].items()))))
        parts.append(_yield_row("robust design", v["robust"]["yield"],
                                html.escape(", ".join(f"{k} {n}" for k, n in v["robust"]["failed_goals"].items()))))
        parts.append("</table>")
        keys = sorted(set(v["nominal"]["params"]) | set(v["robust"]["params"]))
        parts.append("<table><tr><th>parameter</th><th>nominal design</th><th>robust design</th></tr>" + "".join(
            f"<tr><td>{html.escape(k)}</td><td>{_g(v['nominal']['params'].get(k), '.6g')}</td>"
            f"<td>{_g(v['robust']['params'].get(k), '.6g')}</td></tr>" for k in keys) + "</table>")
    if doc is not None:
        y = doc["yield"]
        parts.append(f"<h3>Monte-Carlo</h3><p>{doc['n']} plant draws (seed {doc['seed']}, "
                     f"{html.escape(str(doc['engine']))} on {doc['workers']} workers); yield = fraction of draws "
                     f"meeting every hard goal, {int(100 * y['confidence'])} % {y['method']} interval.</p>")
        parts.append(head + _yield_row("this design", y, html.escape(", ".join(
            f"{k} {n}" for k, n in doc.get("failed_goals", {}).items()))) + "</table>")
        parts.append("<table><tr><th>loop</th><th>metric</th><th>nominal</th><th>median</th><th>q05</th>"
                     "<th>q95</th><th>worst (draw)</th></tr>")
        for r in summary_rows(doc):
            parts.append("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>")
        parts.append("</table>")
        for name in pngs:
            if name.startswith("mc_"):
                parts.append(img(name, pngs, name[3:-4].replace("_", " ")))
    parts.append("</section>")
    return "\n".join(parts)
