"""``nestdesign run``: the whole chain for a spec — fit, tune, export, analyse, report.

Orchestration only; every stage is another module's public function:

1. **fit** — plant blocks that name raw data get a fitted model (:func:`nestdesign.fit.fit_plant`):
   a ``model`` block whose YAML is missing or was fitted from other bytes than its ``measurement``
   (sha256 in the model's provenance), and every ``measurement`` block (it becomes a ``model``
   block with the raw file kept for the raw-data view).  Fits are cached by the source file's
   sha256 and the fit settings in ``cache_dir`` (default ``$NESTDESIGN_CACHE_DIR``, else
   ``$XDG_CACHE_HOME/nestdesign/fits``, else ``~/.cache/nestdesign/fits``); a model YAML whose
   provenance matches its measurement is used as it is.
2. **tune** — :func:`nestdesign.tune.tune` when the spec has tunable parameters, written by
   :func:`nestdesign.tune.output.write_outputs` (``design.json``, ``tuned.yaml``,
   ``coefficients.json``) into ``OUT/design/``.
3. **export** — done by the tuner's writer; for a spec with fixed compensators the coefficients of
   its sampled loops are exported directly (:func:`nestdesign.export.write_coefficients`).
4. **analyse** — :func:`nestdesign.analysis.analyze` of the tuned (or given) spec.
5. **report** — :func:`nestdesign.report.write_report_files` into ``OUT/``.

Everything is written inside one :func:`~nestdesign.atomic.atomic_directory`: ``OUT`` is replaced
only when every stage succeeded.  A stage that cannot run (module missing, nothing to tune) is
recorded as skipped, with the reason, in the report and the :class:`RunResult`.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from nestdesign._version import __version__
from nestdesign.analysis.params import tunable_parameters
from nestdesign.atomic import atomic_directory, atomic_write_text
from nestdesign.export.coefficients import write_coefficients
from nestdesign.export.design import Design, build_design
from nestdesign.fit import fit_plant
from nestdesign.io import read_response
from nestdesign.jsonio import write_json
from nestdesign.plant import load_plant
from nestdesign.report import (
    analyze_recording_warnings,
    assemble_inputs,
    check_replaceable,
    write_report_files,
)
from nestdesign.robust.montecarlo import montecarlo as run_montecarlo
from nestdesign.response import sha256_of
from nestdesign.spec.load import load_spec
from nestdesign.spec.plant_blocks import with_fitted_model
from nestdesign.tuning import tune as tune_fn
from nestdesign.tuning.output import write_outputs

__all__ = [
    "STAGES",
    "FitRecord",
    "RunResult",
    "StageRecord",
    "default_cache_dir",
    "fit_spec_plants",
    "run_pipeline",
]

STAGES = ("fit", "tune", "export", "analyze", "report")

#: fit settings used for plants the pipeline fits (``fit_plant`` defaults); part of the cache key
FIT_SETTINGS: dict[str, Any] = {"order": "auto", "delay": "auto", "weights": "auto", "stable": True}

#: progress callback: (stage, message, fraction done in [0, 1] or None)
Progress = Callable[[str, str, float | None], None]


@dataclass
class StageRecord:
    """What one stage did: ``status`` is ``done``, ``cached`` or ``skipped``; ``detail`` says why/what."""

    name: str
    status: str
    seconds: float
    detail: str


@dataclass
class FitRecord:
    """One plant the fit stage looked at."""

    loop: str
    block: int
    measurement: str
    model_path: str
    status: str  # "up to date" | "cached" | "fitted"
    model: Any = field(default=None, repr=False)


@dataclass
class RunResult:
    """Outcome of :func:`run_pipeline`."""

    out_dir: Path
    index_html: Path
    summary_json: Path
    stages: list[StageRecord]
    fits: list[FitRecord]
    tuning_status: str | None
    all_goals_met: bool


def default_cache_dir() -> Path:
    """Where fitted plants are cached (see the module docstring)."""
    env = os.environ.get("NESTDESIGN_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "nestdesign" / "fits"


def _fit_key(sha: str, seed: int) -> str:
    doc = json.dumps(
        {"sha256": sha, "settings": FIT_SETTINGS, "seed": seed, "version": __version__},
        sort_keys=True,
    )
    return hashlib.sha256(doc.encode()).hexdigest()[:20]


def _provenance_sha(model) -> str | None:
    src = (model.provenance or {}).get("source")
    if isinstance(src, Mapping):
        return src.get("sha256")
    return None


def _fit_one(meas_path: Path, cache_dir: Path, seed: int) -> tuple[Path, Any, str]:
    """(cached YAML path, model, "cached"|"fitted") for one measurement file."""

    sha = sha256_of(meas_path)
    target = cache_dir / f"{meas_path.stem}-{_fit_key(sha, seed)}.yaml"
    if target.exists():
        return target, load_plant(target), "cached"
    model = fit_plant(
        read_response(meas_path), seed=seed, **{k: v for k, v in FIT_SETTINGS.items()}
    )
    model.save(target)
    return target, model, "fitted"


def fit_spec_plants(spec, *, cache_dir: str | Path | None = None, seed: int = 0):
    """Fit the raw plants a spec names; return the spec pointing at the models, and what was done.

    Parameters
    ----------
    spec : nestdesign.spec.Spec
        The loaded spec.
    cache_dir : path, optional
        Fit cache (default :func:`default_cache_dir`).
    seed : int
        Seed passed to :func:`nestdesign.fit.fit_plant` (part of the cache key).

    Returns
    -------
    (Spec, list of FitRecord)
        The spec with ``model`` blocks pointing at up-to-date models (unchanged when nothing was
        fitted), and one record per plant block with raw data.
    """

    cache = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    records: list[FitRecord] = []
    new_axes = {}
    changed = False
    for a, axis in spec.axes.items():
        loop_updates = {}
        for lname, loop in axis.loops():
            blocks = list(loop.plant)
            for i, b in enumerate(blocks):
                raw, fitted = b.block_type.raw_path(b), b.block_type.model_path(b)
                if raw is None:
                    continue
                meas = spec.resolve_path(raw)
                if fitted is not None:
                    model_path = spec.resolve_path(fitted)
                    if model_path.exists():
                        m = load_plant(model_path)
                        if _provenance_sha(m) in (None, sha256_of(meas)):
                            records.append(
                                FitRecord(
                                    f"{a}.{lname}", i, str(meas), str(model_path), "up to date", m
                                )
                            )
                            continue
                target, model, status = _fit_one(meas, cache, seed)
                records.append(FitRecord(f"{a}.{lname}", i, str(meas), str(target), status, model))
                blocks[i] = with_fitted_model(b, str(target), str(meas))
                changed = True
            if blocks != list(loop.plant):
                loop_updates[lname] = loop.model_copy(update={"plant": tuple(blocks)})
        new_axes[a] = axis.model_copy(update=loop_updates) if loop_updates else axis
    if changed:
        spec = spec.model_copy(update={"axes": new_axes})
    return spec, records


def _has_tunables(spec) -> bool:

    return bool(tunable_parameters(spec))


def _portable(path: str | None) -> str | None:
    """A path relative to the working directory when inside it (outputs made in a repository stay portable)."""
    if path is None:
        return None
    p = Path(path).resolve()
    try:
        return p.relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        return str(p)


def _fixed_design(spec, analysis) -> Design:
    """The :class:`Design` of the spec's fixed compensators, for export."""
    return build_design(spec, dict(analysis.params), analysis, status="fixed",
                        provenance={"spec_path": _portable(spec.source_path)})


class _Timer:
    def __init__(self, stages: list[StageRecord], progress: Progress | None, name: str) -> None:
        self.stages, self.progress, self.name = stages, progress, name

    def __enter__(self) -> _Timer:
        self.t0 = time.perf_counter()
        if self.progress:
            self.progress(self.name, "running", 0.0)
        return self

    def done(self, status: str, detail: str) -> None:
        rec = StageRecord(self.name, status, time.perf_counter() - self.t0, detail)
        self.stages.append(rec)
        if self.progress:
            self.progress(self.name, f"{status}: {detail}", 1.0)

    def __exit__(self, *exc: object) -> None:
        return None


def run_pipeline(
    spec_path: str | Path,
    out_dir: str | Path | None = None,
    *,
    overrides: Sequence[str] = (),
    tune: bool = True,
    raw: bool = True,
    cache_dir: str | Path | None = None,
    starts: int | None = None,
    seed: int | None = None,
    backend: str | None = None,
    formats: Sequence[str] = ("json",),
    progress: Progress | None = None,
    montecarlo: int | None = None,
) -> RunResult:
    """Run fit -> tune -> export -> analyse -> report for one spec.

    Parameters
    ----------
    spec_path : path
        The spec YAML.
    out_dir : path, optional
        Report folder (default ``reports/<spec name>``); replaced as a whole on success; an existing
        folder must be empty or a previous report.
    overrides : sequence of str
        ``key.path=value`` spec overrides.
    tune : bool
        Run the tuner when the spec has tunable parameters.
    raw : bool
        Use raw measured data (tuner verification, raw-data margins).
    cache_dir : path, optional
        Fit cache (see :func:`default_cache_dir`).
    starts, seed, backend : optional
        Tuner options (default: the spec's ``tuning`` section); ``seed`` also seeds the fits.
    formats : sequence of str
        Coefficient formats (``json`` always).
    progress : callable, optional
        ``progress(stage, message, fraction)`` after each step.
    montecarlo : int, optional
        Also run this many Monte-Carlo draws of the (tuned) design over the spec's uncertainty
        (:func:`nestdesign.robust.montecarlo`, seed = the tuner's): ``OUT/montecarlo.json`` and the
        report's robustness section.

    Returns
    -------
    RunResult
    """

    spec = load_spec(spec_path, overrides=list(overrides))
    out = Path(out_dir) if out_dir is not None else Path("reports") / spec.name
    check_replaceable(out)
    fit_seed = spec.tuning.seed if seed is None else seed
    stages: list[StageRecord] = []
    notes: list[str] = []
    with atomic_directory(out) as tmp:
        with _Timer(stages, progress, "fit") as t:
            spec, fits = fit_spec_plants(spec, cache_dir=cache_dir, seed=fit_seed)
            if not fits:
                t.done("skipped", "the spec names no raw plant data")
            else:
                counts = {
                    s: sum(1 for r in fits if r.status == s)
                    for s in ("fitted", "cached", "up to date")
                }
                where = (
                    f" (cache {cache_dir or default_cache_dir()})"
                    if counts["fitted"] + counts["cached"]
                    else ""
                )
                t.done(
                    "done" if counts["fitted"] else "cached",
                    ", ".join(f"{n} {s}" for s, n in counts.items() if n) + where,
                )
        design = coefficients = None
        design_dir = tmp / "design"
        files: dict[str, str] = {"spec": str(Path(spec_path))}
        tuned_spec = spec
        tuning_status = None
        with _Timer(stages, progress, "tune") as t:
            if not tune:
                t.done("skipped", "disabled (--no-tune)")
            elif not _has_tunables(spec):
                t.done("skipped", "no tunable parameters in the spec (fixed compensators)")
            else:

                done_solves = [0]

                def tprog(msg: str, advance: int, total: int) -> None:
                    done_solves[0] += advance
                    if progress:
                        progress("tune", msg, done_solves[0] / total if total else None)

                result = tune_fn(
                    spec, starts=starts, seed=seed, backend=backend, raw=raw, progress=tprog
                )
                written = write_outputs(spec, result, design_dir, formats=tuple(formats))
                design = json.loads(written["design.json"].read_text())
                tuned_spec = load_spec(written["tuned.yaml"])
                files.update(
                    {
                        "tuned spec": str(written["tuned.yaml"]),
                        "design": str(written["design.json"]),
                    }
                )
                tuning_status = result.status
                t.done(
                    "done",
                    f"status {result.status}, {len(result.history)} local solves, {result.wall_s:.1f} s",
                )
        with _Timer(stages, progress, "analyze") as t:
            analysis = analyze_recording_warnings(tuned_spec, raw=raw)
            t.done(
                "done",
                f"{len(analysis.loops)} loops, all goals {'met' if analysis.all_goals_met else 'NOT met'}",
            )
        with _Timer(stages, progress, "export") as t:
            cpath = design_dir / "coefficients.json"
            if cpath.exists():
                t.done("done", "coefficients.json written by the tuner")
            elif not any(tuned_spec.loop(k).fs_hz for k in tuned_spec.loop_names()):
                t.done("skipped", "no sampled loop (no fs_hz): nothing to export")
            else:

                write_coefficients(
                    _fixed_design(tuned_spec, analysis), design_dir, formats=tuple(formats)
                )
                t.done("done", "coefficients.json of the spec's fixed compensators")
            if cpath.exists():
                coefficients = json.loads(cpath.read_text())
                files["coefficients"] = str(cpath)
        # the stage order in the report follows the chain, not the execution order above
        stages.sort(key=lambda r: STAGES.index(r.name))
        for r in stages:
            if r.status == "skipped":
                notes.append(f"{r.name}: skipped — {r.detail}")
        with _Timer(stages, progress, "report") as t:
            for r in fits:
                if r.status != "up to date":
                    atomic_write_text(
                        tmp / "plants" / Path(r.model_path).name, Path(r.model_path).read_text()
                    )
            done = {
                r.name: {"status": r.status, "detail": r.detail, "seconds": round(r.seconds, 3)}
                for r in stages
            }
            done["report"] = {"status": "done", "detail": "index.html, summary.json, figures/"}
            inputs = assemble_inputs(
                tuned_spec,
                analysis=analysis,
                design=design,
                coefficients=coefficients,
                files=files,
                notes=notes,
                raw=raw,
                path_base=tmp,
                stages=done,
                plants={_spec_path_of(tuned_spec, r): r.model for r in fits if r.model is not None},
            )
            if montecarlo:
                mc = run_montecarlo(tuned_spec, int(montecarlo), seed=fit_seed).to_dict()
                write_json(tmp / "montecarlo.json", mc)
                inputs.montecarlo = mc
            write_report_files(inputs, tmp)
            t.done("done", "index.html, summary.json, figures/" + (", montecarlo.json" if montecarlo else ""))
    return RunResult(
        out_dir=out,
        index_html=out / "index.html",
        summary_json=out / "summary.json",
        stages=stages,
        fits=fits,
        tuning_status=tuning_status,
        all_goals_met=json.loads((out / "summary.json").read_text())["all_goals_met"],
    )


def _spec_path_of(spec, rec: FitRecord) -> str:
    """The path string the (possibly tuned) spec uses for the model of a fit record."""
    lp = spec.loop(rec.loop)
    return lp.plant[rec.block].path
