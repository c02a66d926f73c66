"""``nestdesign run SPEC [-o reports/NAME]``: fit, tune, export, analyse and report in one go."""

from __future__ import annotations

import sys

from nestdesign.commands._common import add_spec_arguments, nonneg_int, pos_int
from nestdesign.pipeline import STAGES, run_pipeline

NAME = "run"
HELP = "the whole chain for a spec: fit raw plants, tune, export, analyse, write the report"
DESCRIPTION = (
    "Fit the raw plants the spec names (cached by the files' sha256), tune the compensators when the "
    "spec has tunable parameters, export the discrete coefficients, analyse the result and write the "
    "report to OUT (default reports/<spec name>): index.html, summary.json, figures/, design/ "
    "(design.json, tuned.yaml, coefficients.json) and plants/ (models fitted in this run). OUT is "
    "replaced only when every stage succeeded. Stages that cannot run are skipped and listed."
)


def add_arguments(p) -> None:
    add_spec_arguments(p)
    p.add_argument(
        "-o", "--out", metavar="OUT", help="report folder (default: reports/<spec name>)"
    )
    p.add_argument(
        "--no-tune", action="store_true", help="analyse the spec's own compensator values"
    )
    p.add_argument(
        "--no-raw", action="store_true", help="skip raw-data views and raw-data verification"
    )
    p.add_argument(
        "--starts", type=pos_int, default=None, metavar="N", help="tuner: local solves per stage"
    )
    p.add_argument(
        "--seed",
        type=nonneg_int,
        default=None,
        metavar="N",
        help="tuner and fit seed (default: the spec's)",
    )
    p.add_argument(
        "--backend", choices=("auto", "casadi", "cvxpy"), default=None, help="tuner backend"
    )
    p.add_argument(
        "--formats",
        default="json",
        metavar="LIST",
        help="coefficient formats (json,csv,c,foton,fixed or all)",
    )
    p.add_argument(
        "--cache-dir",
        metavar="DIR",
        default=None,
        help="fit cache (default $NESTDESIGN_CACHE_DIR or ~/.cache/nestdesign/fits)",
    )
    p.add_argument("--montecarlo", type=int, default=None, metavar="N",
                   help="also run N Monte-Carlo plant draws of the design (robustness section, montecarlo.json)")
    p.add_argument("--quiet", action="store_true", help="no progress display")


_MARK = {"done": "[green]✓[/]", "cached": "[green]✓[/]", "skipped": "[yellow]–[/]"}


def run(args) -> int:
    from rich.console import Console  # deferred: import cost


    console = Console(file=sys.stderr, highlight=False)
    formats = tuple(f.strip() for f in args.formats.split(",") if f.strip())
    kw = dict(
        overrides=args.overrides,
        tune=not args.no_tune,
        raw=not args.no_raw,
        cache_dir=args.cache_dir,
        starts=args.starts,
        seed=args.seed,
        backend=args.backend,
        formats=formats,
        montecarlo=args.montecarlo,
    )
    if args.quiet:
        result = run_pipeline(args.spec, args.out, **kw)
    else:
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn  # deferred: import cost

        with Progress(
            TextColumn("{task.description:<9}"),
            BarColumn(),
            TextColumn("{task.fields[msg]}"),
            TimeElapsedColumn(),
            console=console,
            transient=True,
        ) as bar:
            tasks = {s: bar.add_task(s, total=1.0, msg="waiting", start=False) for s in STAGES}

            def progress(stage: str, msg: str, frac: float | None) -> None:
                task = tasks[stage]
                bar.start_task(task)
                if frac is None:
                    bar.update(task, msg=msg[:60])
                else:
                    bar.update(task, completed=min(frac, 1.0), msg=msg[:60])
                if frac == 1.0:
                    rec = msg.partition(":")[0]
                    bar.console.print(f"{_MARK.get(rec, '✓')} {stage:<8} {msg}")

            result = run_pipeline(args.spec, args.out, progress=progress, **kw)
    verdict = "all goals met" if result.all_goals_met else "NOT all goals met"
    print(
        f"report: {result.index_html} ({verdict}"
        + (f", tuning {result.tuning_status}" if result.tuning_status else "")
        + ")"
    )
    return 0 if result.all_goals_met else 1  # a failed goal is a failed run (docs/usage)
