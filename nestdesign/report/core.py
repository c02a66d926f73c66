"""The design report: one self-contained ``index.html`` plus ``summary.json`` and PNG figures.

The report assembles stored results; it never tunes.  Its input is one of

* a tuner output folder ``OUTDIR`` (``tuned.yaml``, and when present ``design.json`` from
  ``nestdesign tune`` and ``coefficients.json`` from ``nestdesign export``),
* the ``design.json`` file of such a folder,
* a spec YAML (analysis only: no tuning or export sections).

The spec found there is analysed (:func:`nestdesign.analysis.analyze`, cheap and deterministic)
to get the responses the figures need; stages whose output is absent are listed as skipped and
their sections say so.  Writing goes through :func:`nestdesign.atomic.atomic_directory`: a failure
leaves the previous report (or nothing) in place, never half a report.

Layout of ``OUT/``::

    index.html          figures embedded as PNG data URIs, no network access needed
    summary.json        schema ``nestdesign-report`` v1: goals, margins, budgets, provenance
    figures/*.png       the same figures as files
"""

from __future__ import annotations

import hashlib
import json
import platform
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from nestdesign._version import __version__
from nestdesign.analysis.core import analyze, pointing_budget
from nestdesign.analysis.loops import NestedSystem
from nestdesign.atomic import atomic_directory, atomic_write_bytes, atomic_write_text
from nestdesign.errors import NestDesignError, SpecError
from nestdesign.fit.weights import data_weights
from nestdesign.io import read_response
from nestdesign.jsonio import dumps_json
from nestdesign.plant import load_plant
from nestdesign.report.html import render_html
from nestdesign.report.plots import analysis as plot
from nestdesign.report.plots.fit import plot_fit
from nestdesign.spec.load import load_spec

__all__ = [
    "REPORT_SCHEMA",
    "REPORT_SCHEMA_VERSION",
    "ReportInputs",
    "ReportResult",
    "assemble_inputs",
    "build_summary",
    "check_out_dir",
    "check_replaceable",
    "collect_inputs",
    "fsm_only_budgets",
    "render_figures",
    "report",
    "with_residuals",
    "write_report",
    "write_report_files",
]

REPORT_SCHEMA = "nestdesign-report"
REPORT_SCHEMA_VERSION = 1

#: file names the report looks for in an OUTDIR
DESIGN_FILE = "design.json"
TUNED_SPEC_FILE = "tuned.yaml"
COEFFICIENTS_FILE = "coefficients.json"

#: packages whose versions go into the provenance block
VERSION_PACKAGES = ("numpy", "scipy", "matplotlib", "control", "casadi", "cvxpy", "pydantic")


@dataclass
class ReportInputs:
    """Everything a report shows, already loaded.

    Attributes
    ----------
    spec : nestdesign.spec.Spec
        The analysed spec (the tuned one when a tuner output is given).
    analysis : nestdesign.analysis.AnalysisResult
        Its analysis.
    fsm_only : dict
        Axis -> pointing budget with the AOCS loop open (empty without pointing requirement or AOCS).
    design : dict or None
        ``design.json`` content (tuner output).
    coefficients : dict or None
        ``coefficients.json`` content (exporter output).
    plants : dict
        Spec path -> :class:`~nestdesign.plant.PlantModel` of every ``model`` plant block.
    measurements : dict
        Spec path of a model -> its raw measurement (``FrequencyResponse``) when the spec names one.
    notes : list of str
        What was skipped and why.
    files : dict
        Role -> path of every input file (hashed into the provenance).
    path_base : Path or None
        Paths inside this folder are shown relative to it (the pipeline's output folder).
    stages : dict
        Stage name -> ``{"status": "done"|"cached"|"skipped", "detail": str}`` in chain order.
    """

    spec: Any
    analysis: Any
    fsm_only: dict[str, Any] = field(default_factory=dict)
    design: dict | None = None
    coefficients: dict | None = None
    plants: dict[str, Any] = field(default_factory=dict)
    measurements: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    files: dict[str, str] = field(default_factory=dict)
    path_base: Path | None = None
    stages: dict[str, dict[str, Any]] = field(default_factory=dict)

    def display_path(self, path: str | Path) -> str:
        """A file path as shown in the report: relative to ``path_base`` when inside it, else relative
        to the working directory when inside it (reports made in a repository stay portable), else
        absolute."""
        p = Path(path).resolve()
        for base in (self.path_base, Path.cwd()):
            if base is None:
                continue
            try:
                return p.relative_to(Path(base).resolve()).as_posix()
            except ValueError:
                pass
        return str(p)


@dataclass
class ReportResult:
    """Paths written by :func:`write_report`."""

    directory: Path
    index_html: Path
    summary_json: Path
    figures: list[Path]
    notes: list[str]


def _read_json(path: Path, what: str) -> dict:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise NestDesignError(
            f"{path}: not valid JSON ({exc.msg} at line {exc.lineno}); expected the {what}"
        ) from None
    if not isinstance(doc, dict):
        raise NestDesignError(
            f"{path}: expected a JSON object (the {what}), found {type(doc).__name__}"
        )
    return doc


def _locate(source: str | Path) -> tuple[Path, Path | None, Path | None]:
    """(spec path, design.json or None, coefficients.json or None) for an OUTDIR, design.json or spec."""
    p = Path(source)
    if not p.exists():
        raise FileNotFoundError(2, "No such file or directory", str(p))
    if p.is_dir():
        folder = p
        if (
            not (folder / TUNED_SPEC_FILE).exists()
            and (folder / "design" / TUNED_SPEC_FILE).exists()
        ):
            folder = folder / "design"  # the output folder of ``nestdesign run``
        spec = folder / TUNED_SPEC_FILE
        if not spec.exists():
            yamls = sorted(folder.glob("*.yaml"))
            if len(yamls) != 1:
                raise NestDesignError(
                    f"{folder}: expected {TUNED_SPEC_FILE} (a tuner output folder) or exactly one spec *.yaml, "
                    f"found {[y.name for y in yamls]}"
                )
            spec = yamls[0]
    elif p.suffix == ".json":
        folder = p.parent
        spec = folder / TUNED_SPEC_FILE
        if not spec.exists():
            raise NestDesignError(
                f"{p}: no {TUNED_SPEC_FILE} beside it; the report needs the tuned spec to analyse"
            )
    elif p.suffix in (".yaml", ".yml"):
        return p, None, None
    else:
        raise NestDesignError(f"{p}: expected a tuner output folder, a design.json or a spec .yaml")
    design = folder / DESIGN_FILE
    coeffs = folder / COEFFICIENTS_FILE
    return spec, design if design.exists() else None, coeffs if coeffs.exists() else None


def fsm_only_budgets(spec, params: Mapping[str, float] | None = None) -> dict[str, Any]:
    """Pointing budgets of the FSM-only design: the same spec with every AOCS loop removed.

    Factors ``S.aocs`` / ``T.aocs`` of the sources' paths then evaluate to 1 / 0 (the loop is open),
    which is what "FSM only" means in the paper's comparison.  Returns ``{}`` when the spec has no
    pointing requirement or no AOCS loop.
    """

    if spec.requirements.pointing is None or not any(
        ax.aocs is not None for ax in spec.axes.values()
    ):
        return {}
    axes = {a: ax.model_copy(update={"aocs": None}) for a, ax in spec.axes.items()}
    reduced = spec.model_copy(update={"axes": axes})
    keep = {k: v for k, v in (params or {}).items() if k.split(".")[1] != "aocs"}
    system = NestedSystem(reduced, keep)
    out = {}
    for a in reduced.axes:
        pb = pointing_budget(system, a)
        if pb is not None:
            out[a] = pb
    return out


def _load_plants(spec, notes: list[str]) -> tuple[dict[str, Any], dict[str, Any]]:

    plants: dict[str, Any] = {}
    meas: dict[str, Any] = {}
    for lname in spec.loop_names():
        for b in spec.loop(lname).plant:
            if b.type != "model" or b.path in plants:
                continue
            plants[b.path] = load_plant(spec.resolve_path(b.path))
            if b.measurement:
                try:
                    meas[b.path] = read_response(spec.resolve_path(b.measurement))
                except (NestDesignError, OSError) as exc:
                    notes.append(
                        f"plant {b.path}: measurement {b.measurement} not readable ({exc}); fit figure omitted"
                    )
    return plants, meas


def collect_inputs(
    source: str | Path,
    *,
    overrides: tuple[str, ...] | list[str] = (),
    analysis=None,
    raw: bool = True,
) -> ReportInputs:
    """Load what a report shows from a tuner output folder, a design.json or a spec.

    Parameters
    ----------
    source : str or Path
        ``OUTDIR`` of ``nestdesign tune``, its ``design.json``, or a spec YAML.
    overrides : sequence of str
        ``key.path=value`` spec overrides (as ``--set``).
    analysis : AnalysisResult, optional
        An analysis already computed for this spec (e.g. by :mod:`nestdesign.pipeline`); computed
        here when omitted.
    raw : bool
        Analyse the raw-data view where measurements exist.

    Returns
    -------
    ReportInputs
    """

    spec_path, design_path, coeff_path = _locate(source)
    spec = load_spec(spec_path, overrides=list(overrides))
    notes: list[str] = []
    files = {"spec": str(spec_path)}
    design = coefficients = None
    if design_path is not None:
        design = _read_json(design_path, "tuner's design.json")
        files["design"] = str(design_path)
    if coeff_path is not None:
        coefficients = _read_json(coeff_path, "exporter's coefficients.json")
        files["coefficients"] = str(coeff_path)
    return assemble_inputs(
        spec,
        analysis=analysis,
        design=design,
        coefficients=coefficients,
        files=files,
        notes=notes,
        raw=raw,
    )


def assemble_inputs(
    spec,
    *,
    analysis=None,
    design: dict | None = None,
    coefficients: dict | None = None,
    files: Mapping[str, str] | None = None,
    notes: list[str] | None = None,
    raw: bool = True,
    plants: Mapping[str, Any] | None = None,
    path_base: str | Path | None = None,
    stages: Mapping[str, Mapping[str, Any]] | None = None,
) -> ReportInputs:
    """:class:`ReportInputs` from an already loaded spec (and optionally its analysis and stage outputs).

    Analyses the spec when ``analysis`` is None, computes the FSM-only budgets and loads the fitted
    plants (and their measurements) the spec names; ``plants`` (spec path -> PlantModel) replaces
    loaded models by in-memory ones (fits made in this run keep their residuals for the fit figure).
    """

    notes = list(notes or [])
    if stages is None and design is None:
        notes.append(
            "tune: no design.json, so the compensators are the spec's values (no tuning section)"
        )
    if stages is None and coefficients is None:
        notes.append(
            "export: no coefficients.json; the discrete SOS shown are the ones the analysis used"
        )
    files = dict(files or {})
    if "spec" not in files and spec.source_path:
        files["spec"] = spec.source_path
    if analysis is None:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            analysis = analyze(spec, raw=raw)
        for w in caught:
            if str(w.message) not in analysis.warnings:
                analysis.warnings.append(str(w.message))
    if stages is None:
        stages = {
            "tune": {
                "status": "done" if design is not None else "skipped",
                "detail": "design.json" if design is not None else "no design.json",
            },
            "export": {
                "status": "done" if coefficients is not None else "skipped",
                "detail": "coefficients.json"
                if coefficients is not None
                else "no coefficients.json",
            },
            "analyze": {"status": "done", "detail": "by the report"},
        }
    loaded, meas = _load_plants(spec, notes)
    loaded.update(plants or {})
    for path in loaded:
        files[f"plant {Path(path).name}"] = str(spec.resolve_path(path))
    return ReportInputs(
        spec=spec,
        analysis=analysis,
        fsm_only=fsm_only_budgets(spec, analysis.params),
        design=design,
        coefficients=coefficients,
        plants=loaded,
        measurements=meas,
        notes=notes,
        files=files,
        path_base=None if path_base is None else Path(path_base),
        stages={k: dict(v) for k, v in stages.items()},
    )


# ----------------------------------------------------------------------------- summary
def _sha256(path: str | Path) -> str | None:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


def _versions() -> dict[str, str | None]:
    from importlib import metadata

    out: dict[str, str | None] = {"nestdesign": __version__, "python": platform.python_version()}
    for name in VERSION_PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def _seed(inputs: ReportInputs) -> int | None:
    d = inputs.design or {}
    for where in (d.get("provenance") or {}, d.get("tuning") or {}):
        if isinstance(where, Mapping) and where.get("seed") is not None:
            return where["seed"]
    return inputs.spec.tuning.seed


def goal_rows(inputs: ReportInputs) -> list[dict[str, Any]]:
    """One row per goal of every loop plus one per pointing budget (``kind: pointing``)."""
    rows = []
    for lname, la in inputs.analysis.loops.items():
        for g in la.goals:
            d = g.to_dict()
            d.update({"loop": lname, "kind": "loop"})
            rows.append(d)
    req = inputs.spec.requirements.pointing
    for axis, pb in inputs.analysis.pointing.items():
        rows.append(
            {
                "loop": f"{axis} (pointing)",
                "kind": "pointing",
                "goal": "mask_margin_db",
                "value": pb.worst_margin_db,
                "limit": 0.0,
                "at_hz": pb.worst_margin_hz,
                "normalized": 10 ** (-pb.worst_margin_db / 20.0),
                "slack": 1.0 - 10 ** (-pb.worst_margin_db / 20.0),
                "met": pb.meets_mask,
                "hard": bool(req.goal) if req is not None else False,
            }
        )
    return rows


def build_summary(inputs: ReportInputs, figures: list[str] | None = None) -> dict[str, Any]:
    """The ``summary.json`` document (strict-JSON-able after :func:`nestdesign.commands._common.dumps_json`)."""
    a = inputs.analysis
    rows = goal_rows(inputs)
    hard_fail = [r for r in rows if r["hard"] and not r["met"]]
    soft_fail = [r for r in rows if not r["hard"] and not r["met"]]
    design = inputs.design or {}
    return {
        "schema": REPORT_SCHEMA,
        "schema_version": REPORT_SCHEMA_VERSION,
        "spec": {
            "name": inputs.spec.name,
            "description": inputs.spec.description,
            "sha256": inputs.spec.resolved_sha256,
            "path": None
            if "spec" not in inputs.files
            else inputs.display_path(inputs.files["spec"]),
        },
        "verdict": "met"
        if not hard_fail and not soft_fail
        else ("hard goals met" if not hard_fail else "violated"),
        "all_goals_met": not hard_fail and not soft_fail,
        "goals": rows,
        "loops": {k: v.to_dict() for k, v in a.loops.items()},
        "pointing": {k: v.to_dict() for k, v in a.pointing.items()},
        "pointing_fsm_only": {k: v.to_dict() for k, v in inputs.fsm_only.items()},
        "tuning": None
        if inputs.design is None
        else {
            "status": design.get("status"),
            **{
                k: (design.get("tuning") or {}).get(k)
                for k in ("objective", "wall_s", "seed", "backend", "starts")
            },
        },
        "stages": {k: dict(v) for k, v in inputs.stages.items()},
        "notes": list(inputs.notes),
        "warnings": list(a.warnings)
        + [
            f"tuning: {w}"
            for w in (design.get("tuning") or {}).get("warnings") or []
            if w not in a.warnings
        ],
        "figures": list(figures or []),
        "provenance": {
            "nestdesign_version": __version__,
            "date": datetime.now(UTC).isoformat(timespec="seconds"),
            "analysis_date": a.date,
            "spec_sha256": inputs.spec.resolved_sha256,
            "seed": _seed(inputs),
            "tuned_from": None
            if not design.get("provenance")
            else {
                k: design["provenance"].get(k)
                for k in ("spec_path", "spec_sha256", "date", "nestdesign_version")
            },
            "versions": _versions(),
            "inputs": {
                role: {"path": inputs.display_path(p), "sha256": _sha256(p)}
                for role, p in inputs.files.items()
            },
        },
    }


# ----------------------------------------------------------------------------- figures
def with_residuals(model, measurement):
    """The model with its fit residuals restored when it was loaded from YAML (which keeps no arrays).

    ``residual = log(H_model / H_data)`` on the model's fit band, ``sigma`` from the same weighting
    kind the fit recorded (:func:`nestdesign.fit.weights.data_weights`).  Returns the model unchanged
    when it already has them, has no statistics, or the weights were user-given arrays.
    """
    from dataclasses import replace

    import numpy as np

    st = model.stats
    if st is None or st.residual is not None or st.weights == "user":
        return model

    resp = measurement.band(*model.band_hz) if model.band_hz else measurement
    try:
        sigma = data_weights(resp, st.weights).sigma
    except NestDesignError:
        return model
    residual = np.log(model.response(resp.f_hz) / resp.h)
    return replace(model, stats=replace(st, f_hz=resp.f_hz.copy(), residual=residual, sigma=sigma))


def _fit_figure(model, measurement):
    """The data-vs-fit figure of :mod:`nestdesign.report.plots.fit`."""
    return plot_fit(measurement, with_residuals(model, measurement))


def render_figures(inputs: ReportInputs) -> dict[str, bytes]:
    """Every figure of the report as PNG bytes, keyed by file name (ordered as shown)."""

    figs: dict[str, Any] = {}
    for lname, la in inputs.analysis.loops.items():
        for kind, fig in plot.loop_figures(la, goals=inputs.spec.loop(lname).goals).items():
            figs[f"{lname}.{kind}.png"] = fig
    for axis, pb in inputs.analysis.pointing.items():
        figs[f"pointing.{axis}.png"] = plot.plot_pointing_comparison(pb, inputs.fsm_only.get(axis))
    history = tuning_history(inputs.design)
    if history:
        figs["tuning-history.png"] = plot.plot_tuning_history(history)
    for path, model in inputs.plants.items():
        meas = inputs.measurements.get(path)
        if meas is not None:
            try:
                fig = _fit_figure(model, meas)
            except (NestDesignError, ValueError) as exc:  # an optional figure never sinks the report
                inputs.notes.append(f"plant {path}: fit figure not drawn ({exc})")
                fig = None
            if fig is not None:
                figs[f"plant.{Path(path).stem}.png"] = fig
    return {name: plot.png_bytes(fig) for name, fig in figs.items()}


def tuning_history(design: Mapping[str, Any] | None) -> list:
    """The per-start history stored in a design.json (``tuning.history``; ``[]`` when absent)."""
    if not design:
        return []
    for where in (design.get("tuning") or {}, design):
        if isinstance(where, Mapping):
            h = where.get("history")
            if isinstance(h, list) and h:
                return h
    return []


# ----------------------------------------------------------------------------- writing
def write_report_files(inputs: ReportInputs, folder: str | Path) -> list[Path]:
    """Render and write ``index.html``, ``summary.json`` and ``figures/*.png`` into an existing folder.

    Not atomic by itself: :func:`write_report` and :mod:`nestdesign.pipeline` call it inside
    :func:`~nestdesign.atomic.atomic_directory`.  Returns the figure paths.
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
    """Refuse a report folder that would replace its own input (the folder is replaced as a whole)."""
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
    """Collect the results at ``source`` (OUTDIR, design.json or spec) and write the report to ``out_dir``."""
    check_out_dir(source, out_dir)
    return write_report(collect_inputs(source, overrides=overrides, raw=raw), out_dir)
