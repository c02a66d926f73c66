"""What a report shows, loaded: the spec, its analysis, the tuner's and exporter's documents, plants.

The source is a tuner output folder ``OUTDIR`` (``tuned.yaml``, and when present ``design.json``
from ``nestdesign tune`` and ``coefficients.json`` from ``nestdesign export``), the ``design.json``
of such a folder, or a spec YAML (analysis only).  The spec found there is analysed
(:func:`nestdesign.analysis.analyze`, cheap and deterministic) to get the responses the figures
need; stages whose output is absent are listed as skipped.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from nestdesign.analysis.core import analyze, fsm_only_budgets
from nestdesign.errors import NestDesignError
from nestdesign.io import read_response
from nestdesign.jsonio import read_json_object
from nestdesign.plant import load_plant
from nestdesign.spec.load import load_spec

__all__ = [
    "ReportInputs",
    "analyze_recording_warnings",
    "assemble_inputs",
    "collect_inputs",
    "fsm_only_budgets",
]

#: file names the report looks for in an OUTDIR
DESIGN_FILE = "design.json"
TUNED_SPEC_FILE = "tuned.yaml"
COEFFICIENTS_FILE = "coefficients.json"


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
    montecarlo : dict or None
        A ``montecarlo.json`` (``nestdesign montecarlo``): the robustness section.
    robust : dict or None
        ``robust.json`` of a robust tuning (nominal and robust designs side by side).
    simulation : dict or None
        A ``simulation.json`` (``nestdesign simulate``): the simulation section
        (:func:`nestdesign.report.simulation.attach_simulation`).
    simulation_figures : dict
        ``simulation.<name>.png`` -> PNG bytes of the figures written beside that file.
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
    montecarlo: dict | None = None
    robust: dict | None = None
    simulation: dict | None = None
    simulation_figures: dict[str, bytes] = field(default_factory=dict)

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


def analyze_recording_warnings(spec, *, raw: bool = True):
    """:func:`~nestdesign.analysis.analyze` with every warning it emits also kept in the result.

    Parameters
    ----------
    spec : nestdesign.spec.Spec
        The spec to analyse.
    raw : bool
        Analyse the raw-data view where measurements exist.

    Returns
    -------
    AnalysisResult
        Its ``warnings`` list holds each message once (the report and ``summary.json`` show them).
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        analysis = analyze(spec, raw=raw)
    for w in caught:
        if str(w.message) not in analysis.warnings:
            analysis.warnings.append(str(w.message))
    return analysis


def _load_plants(spec, notes: list[str]) -> tuple[dict[str, Any], dict[str, Any]]:
    plants: dict[str, Any] = {}
    meas: dict[str, Any] = {}
    for lname in spec.loop_names():
        for b in spec.loop(lname).plant:
            path, raw = b.block_type.model_path(b), b.block_type.raw_path(b)
            if path is None or path in plants:
                continue
            plants[path] = load_plant(spec.resolve_path(path))
            if raw:
                try:
                    meas[path] = read_response(spec.resolve_path(raw))
                except (NestDesignError, OSError) as exc:
                    notes.append(
                        f"plant {path}: measurement {raw} not readable ({exc}); fit figure omitted"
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
        design = read_json_object(design_path, "the tuner's design.json")
        files["design"] = str(design_path)
    if coeff_path is not None:
        coefficients = read_json_object(coeff_path, "the exporter's coefficients.json")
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

    Parameters
    ----------
    spec : nestdesign.spec.Spec
        The spec to report on.
    analysis : AnalysisResult, optional
        Its analysis (computed when omitted, warnings collected).
    design : dict, optional
        ``design.json`` content.
    coefficients : dict, optional
        ``coefficients.json`` content.
    files : mapping, optional
        Role -> path of the input files (hashed into the provenance).
    notes : list of str, optional
        Notes so far (what was skipped and why).
    raw : bool
        Analyse the raw-data view where measurements exist.
    plants : mapping, optional
        Spec path -> PlantModel replacing the loaded models.
    path_base : str or Path, optional
        Paths inside this folder are shown relative to it.
    stages : mapping, optional
        Stage name -> ``{"status", "detail"}`` (default: derived from what is present).

    Returns
    -------
    ReportInputs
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
        analysis = analyze_recording_warnings(spec, raw=raw)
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
