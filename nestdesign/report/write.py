"""Writing a report folder: ``index.html``, ``summary.json`` and ``figures/*.png``, atomically.

Writing goes through :func:`nestdesign.atomic.atomic_directory`: a failure leaves the previous
report (or nothing) in place, never half a report.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from nestdesign.atomic import atomic_directory, atomic_write_bytes, atomic_write_text
from nestdesign.errors import SpecError
from nestdesign.jsonio import dumps_json
from nestdesign.report.figures import render_figures
from nestdesign.report.html import render_html
from nestdesign.report.inputs import ReportInputs, collect_inputs
from nestdesign.report.summary import REPORT_SCHEMA, build_summary

__all__ = [
    "ReportResult",
    "check_out_dir",
    "check_replaceable",
    "report",
    "write_report",
    "write_report_files",
]


@dataclass
class ReportResult:
    """Paths written by :func:`write_report`."""

    directory: Path
    index_html: Path
    summary_json: Path
    figures: list[Path]
    notes: list[str]


def write_report_files(inputs: ReportInputs, folder: str | Path) -> list[Path]:
    """Render and write ``index.html``, ``summary.json`` and ``figures/*.png`` into an existing folder.

    Not atomic by itself: :func:`write_report` and :mod:`nestdesign.pipeline` call it inside
    :func:`~nestdesign.atomic.atomic_directory`.  Returns the figure paths.

    Parameters
    ----------
    inputs : ReportInputs
        Loaded results.
    folder : str or Path
        Existing folder to write into.

    Returns
    -------
    list of Path
    """
    folder = Path(folder)
    pngs = render_figures(inputs)
    summary = build_summary(inputs, [f"figures/{n}" for n in pngs])
    html = render_html(inputs, summary, pngs)
    for name, data in pngs.items():
        atomic_write_bytes(folder / "figures" / name, data)
    atomic_write_text(folder / "summary.json", dumps_json(summary) + "\n")
    atomic_write_text(folder / "index.html", html)
    return [folder / "figures" / n for n in pngs]


def write_report(inputs: ReportInputs, out_dir: str | Path) -> ReportResult:
    """Write ``index.html``, ``summary.json`` and ``figures/*.png`` into ``out_dir`` atomically.

    Parameters
    ----------
    inputs : ReportInputs
        From :func:`collect_inputs` or :func:`assemble_inputs`.
    out_dir : str or Path
        The report folder; replaced as a whole only when everything was written.  An existing
        folder must be empty or a previous report (:func:`check_replaceable`).

    Returns
    -------
    ReportResult
    """
    out = Path(out_dir)
    check_replaceable(out)
    with atomic_directory(out) as tmp:
        figs = write_report_files(inputs, tmp)
    return ReportResult(
        directory=out,
        index_html=out / "index.html",
        summary_json=out / "summary.json",
        figures=[out / "figures" / p.name for p in figs],
        notes=list(inputs.notes),
    )


def check_replaceable(out_dir: str | Path) -> None:
    """Refuse to replace an existing folder that is neither empty nor a previous nestdesign report.

    The report folder is replaced as a whole; this keeps ``-o .`` or ``-o plants`` from deleting
    unrelated files.

    Parameters
    ----------
    out_dir : str or Path
        The report folder.

    Raises
    ------
    SpecError
        If the folder exists and is neither empty nor a nestdesign report.
    """
    out = Path(out_dir)
    if not out.exists():
        return
    if not out.is_dir():
        raise SpecError(f"-o {out_dir}: exists and is not a folder")
    if not any(out.iterdir()):
        return
    summary = out / "summary.json"
    try:
        ok = json.loads(summary.read_text(encoding="utf-8")).get("schema") == REPORT_SCHEMA
    except (OSError, ValueError, AttributeError):
        ok = False
    if not ok:
        raise SpecError(
            f"-o {out_dir}: folder exists and is not a nestdesign report (no {summary.name} with "
            f"schema {REPORT_SCHEMA}); it would be replaced as a whole, so choose a new or empty folder"
        )


def check_out_dir(source: str | Path, out_dir: str | Path) -> None:
    """Refuse a report folder that would replace its own input (the folder is replaced as a whole).

    Parameters
    ----------
    source : str or Path
        The report's input (OUTDIR, design.json or spec).
    out_dir : str or Path
        The report folder.

    Raises
    ------
    SpecError
        If ``out_dir`` is the input's folder or one of its parents.
    """
    src = Path(source).resolve()
    src_dir = src if src.is_dir() else src.parent
    out = Path(out_dir).resolve()
    if out == src_dir or out in src_dir.parents:
        raise SpecError(
            f"-o {out_dir}: the report folder replaces its whole content and holds the input "
            f"{source}; choose another folder (e.g. reports/NAME)"
        )


def report(
    source: str | Path,
    out_dir: str | Path,
    *,
    overrides: tuple[str, ...] | list[str] = (),
    raw: bool = True,
) -> ReportResult:
    """Collect the results at ``source`` (OUTDIR, design.json or spec) and write the report to ``out_dir``.

    Parameters
    ----------
    source : str or Path
        ``OUTDIR`` of ``nestdesign tune``, its ``design.json``, or a spec YAML.
    out_dir : str or Path
        The report folder (replaced as a whole).
    overrides : sequence of str
        ``key.path=value`` spec overrides (as ``--set``).
    raw : bool
        Analyse the raw-data view where measurements exist.

    Returns
    -------
    ReportResult
    """
    check_out_dir(source, out_dir)
    return write_report(collect_inputs(source, overrides=overrides, raw=raw), out_dir)
