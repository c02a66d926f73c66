"""HTML rendering of the design report (see :mod:`nestdesign.report`): one self-contained page.

No external resources: the stylesheet (``report.css``, a package resource) is inlined, figures are
``data:image/png;base64`` URIs.  Every number shown comes from the analysis / design / coefficient
documents passed in; nothing is recomputed here except the discrete controller the analysis
itself uses when no ``coefficients.json`` exists.  One module per section group:
:mod:`~.goals` (summary), :mod:`~.loops` (margins), :mod:`~.plants`, :mod:`~.compensators`,
:mod:`~.results` (pointing, tuning, warnings, provenance); :mod:`~.format` holds the small pieces.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import cache
from html import escape
from importlib.resources import files
from typing import Any

from nestdesign.report.html.compensators import compensators_section
from nestdesign.report.html.goals import summary_section
from nestdesign.report.html.loops import margins_section
from nestdesign.report.html.plants import plants_section
from nestdesign.report.html.robustness import robustness_section
from nestdesign.report.html.simulation import simulation_section
from nestdesign.report.html.results import (
    pointing_section,
    provenance_section,
    tuning_section,
    warnings_section,
)

__all__ = ["render_html", "stylesheet"]


@cache
def stylesheet() -> str:
    """The report's CSS, read once from the package resource ``report.css``.

    Returns
    -------
    str
    """
    return files(__name__).joinpath("report.css").read_text(encoding="utf-8")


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
            *((("simulation", "Simulation"),) if summary.get("simulation") else ()),
            *((("robustness", "Robustness"),) if inputs.montecarlo or inputs.robust else ()),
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
            summary_section(inputs, summary),
            margins_section(inputs, pngs),
            pointing_section(inputs, pngs),
            simulation_section(summary.get("simulation"), pngs),
            robustness_section(inputs.montecarlo, inputs.robust, pngs),
            plants_section(inputs, pngs),
            compensators_section(inputs),
            tuning_section(inputs, pngs),
            warnings_section(inputs, summary),
            provenance_section(summary),
        ]
    )
    return (
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f'<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>{escape(title)}</title><style>\n{stylesheet()}</style></head>"
        f"<body><main>{body}</main></body></html>\n"
    )
