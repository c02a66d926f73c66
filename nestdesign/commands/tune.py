"""``nestdesign tune SPEC -o OUTDIR``: tune the compensators, verify, write design.json + tuned.yaml."""

from __future__ import annotations

import sys

from nestdesign.atomic import check_output_folder
from nestdesign.commands._common import add_spec_arguments, fmt, load_spec_from_args, nonneg_int, pos_int
from nestdesign.tuning import tune
from nestdesign.tuning.output import write_outputs

NAME = "tune"
HELP = "tune the compensators of a spec against its goals; write design.json, tuned.yaml, coefficients"


def add_arguments(p) -> None:
    add_spec_arguments(p)
    p.add_argument("-o", "--out", dest="out", required=True, metavar="OUTDIR",
                   help="output folder: new, or one nestdesign wrote (replaced as a whole)")
    p.add_argument("--backend", choices=("auto", "casadi", "cvxpy"), default=None,
                   help="optimiser (default: the spec's tuning.backend)")
    p.add_argument("--starts", type=pos_int, default=None, metavar="N", help="local solves per stage")
    p.add_argument("--seed", type=nonneg_int, default=None, metavar="N", help="seed of the random starts")
    p.add_argument("--sequential", action="store_true", default=None,
                   help="tune inner -> outer loop by loop, then polish jointly")
    p.add_argument("--formats", default="json", metavar="LIST",
                   help="coefficient formats for the exporter (json,csv,c,foton,fixed or all; 'none' skips)")
    p.add_argument("--no-raw", action="store_true", help="verify on the models only, not on raw data")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    g = p.add_argument_group("robust tuning (a spec with tuning.robust)")
    g.add_argument("--workers", type=pos_int, default=None, metavar="N",
                   help="local dask workers of the scenario and verification draws (default: cores)")
    g.add_argument("--scheduler", default=None, metavar="ADDRESS", help="an existing dask scheduler instead")
    g.add_argument("--engine", choices=("dask", "processes", "serial"), default="dask",
                   help="where the draws run (default dask)")


def print_result(result, out=None) -> None:
    """Rich table of the verified goals, the objective and the diagnosis."""
    from rich.console import Console  # deferred: import cost
    from rich.table import Table  # deferred: import cost

    console = Console(file=out or sys.stdout, width=140)
    t = Table(title=f"tuning: {result.status} (backend {result.backend}, seed {result.seed}, "
                    f"{result.wall_s:.2f} s)")
    for col in ("loop", "goal", "value", "limit", "normalized", "met", "hard", "active"):
        t.add_column(col)
    for g in result.goals:
        lim = g.limit if not isinstance(g.limit, (list, tuple)) else "-".join(fmt(x) for x in g.limit)
        t.add_row(g.loop, g.goal, fmt(g.value if not isinstance(g.value, bool) else float(g.value)),
                  fmt(lim) if not isinstance(lim, str) else lim, fmt(g.normalized), "✓" if g.met else "✗",
                  "hard" if g.hard else "soft", "*" if g.active else "")
    console.print(t)
    for g in result.goals:
        if g.note and not g.met:
            console.print(f"{g.loop}:{g.goal}: {g.note}", style="yellow")
    ob = result.objective
    console.print(f"objective {ob['type']}: {ob['value']:.6g} ({ob['sense']}, {ob['unit']})")
    p = Table(title="parameters")
    p.add_column("key")
    p.add_column("value")
    for k, v in result.params.items():
        p.add_row(k, f"{v:.6g}")
    console.print(p)
    if result.diagnosis is not None:
        for b in result.diagnosis.binding:
            console.print(f"binding: {b}", style="yellow")
        for r in result.diagnosis.reasons:
            console.print(f"diagnosis: {r}", style="yellow")


def run(args) -> int:
    check_output_folder(args.out)  # refuse a user's folder before any work
    spec = load_spec_from_args(args)
    kw = dict(backend=args.backend, starts=args.starts, seed=args.seed, sequential=args.sequential,
              raw=not args.no_raw)
    if spec.tuning.robust is not None:  # scenario tuning over the spec's uncertainty (nestdesign.robust)
        # deferred: the robust engine imports the simulator and scipy.signal/scipy.stats (~1 s of every
        # `nestdesign tune` start), which only robust tuning (tuning.robust) needs
        from nestdesign.commands._robust import run_robust

        return run_robust(spec, args, kw, print_result)
    if args.quiet:
        result = tune(spec, **kw)
    else:
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn  # deferred: import cost

        with Progress(TextColumn("[progress.description]{task.description}"), BarColumn(),
                      TextColumn("{task.completed}/{task.total}"), TimeElapsedColumn(),
                      transient=True) as bar:
            task = bar.add_task("tuning", total=None)

            def progress(msg: str, advance: int, total: int) -> None:
                if total:
                    bar.update(task, total=total)
                bar.update(task, advance=advance, description=msg)

            result = tune(spec, progress=progress, **kw)
    formats = None if args.formats.strip().lower() == "none" else [f for f in args.formats.split(",") if f]
    files = write_outputs(spec, result, args.out, formats=formats)
    print_result(result)
    for path in files.values():
        print(f"wrote {path}")
    return 0 if result.status == "met" else 1
