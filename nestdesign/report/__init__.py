"""The design report: one self-contained ``index.html`` plus ``summary.json`` and PNG figures.

The report assembles stored results; it never tunes.  Its input is a tuner output folder
``OUTDIR``, the ``design.json`` of such a folder, or a spec YAML (analysis only: no tuning or
export sections); see :mod:`~.inputs`.  Stages whose output is absent are listed as skipped and
their sections say so.  Writing is atomic (:mod:`~.write`): a failure leaves the previous report
(or nothing) in place, never half a report.

Layout of ``OUT/``::

    index.html          figures embedded as PNG data URIs, no network access needed
    summary.json        schema ``nestdesign-report`` v1: goals, margins, budgets, provenance
    figures/*.png       the same figures as files

Modules: :mod:`~.inputs` (load), :mod:`~.summary` (``summary.json``), :mod:`~.figures` (PNG
bytes), :mod:`~.html` (the page, with its stylesheet as a package resource), :mod:`~.write`
(files), :mod:`~.plots` (one module per figure family).
"""

from __future__ import annotations

from nestdesign.report.figures import render_figures, with_residuals
from nestdesign.report.inputs import (
    ReportInputs,
    analyze_recording_warnings,
    assemble_inputs,
    collect_inputs,
    fsm_only_budgets,
)
from nestdesign.report.summary import (
    REPORT_SCHEMA,
    REPORT_SCHEMA_VERSION,
    build_summary,
    goal_rows,
    tuning_history,
)
from nestdesign.report.write import (
    ReportResult,
    check_out_dir,
    check_replaceable,
    report,
    write_report,
    write_report_files,
)

__all__ = [
    "REPORT_SCHEMA",
    "REPORT_SCHEMA_VERSION",
    "ReportInputs",
    "ReportResult",
    "analyze_recording_warnings",
    "assemble_inputs",
    "build_summary",
    "check_out_dir",
    "check_replaceable",
    "collect_inputs",
    "fsm_only_budgets",
    "goal_rows",
    "render_figures",
    "report",
    "tuning_history",
    "with_residuals",
    "write_report",
    "write_report_files",
]
