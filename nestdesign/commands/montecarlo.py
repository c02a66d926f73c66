"""``nestdesign montecarlo SPEC -n N -o OUT``: margins, goals and pointing over plant draws."""

from __future__ import annotations

import sys
from pathlib import Path

from nestdesign.atomic import atomic_directory, check_output_folder
from nestdesign.commands._common import add_spec_arguments, fmt, load_spec_from_args, write_json
from nestdesign.errors import NestDesignError
from nestdesign.report.robustness import write_montecarlo_figures
from nestdesign.robust.engine import ENGINES
from nestdesign.robust.montecarlo import montecarlo

NAME = "montecarlo"
HELP = "Monte-Carlo over the plants' uncertainty: margin distributions, yield, envelopes (dask)"
DESCRIPTION = (
    "Draw N plant sets from the spec's uncertainty (uncertainty: fit / ranges / measurements on "
    "model blocks and matrices), analyse each (margins, stability, goals, pointing budget) and "
    "optionally simulate it; write OUT/montecarlo.json (schema nestdesign-montecarlo) and figures. "
    "Runs on dask.distributed: a LocalCluster of --workers processes, or --scheduler ADDRESS. "
    "A tuned design is analysed by giving its OUT/tuned.yaml as SPEC."
)


def add_arguments(p) -> None:
    add_spec_arguments(p)
    p.add_argument("-n", type=int, required=True, metavar="N", help="number of draws")
    p.add_argument("--seed", type=int, default=0, help="seed of the run (draw i depends on (seed, i) only)")
    p.add_argument("--simulate", default=None, metavar="DURATION",
                   help="also simulate each draw for this long (e.g. 6h); default: analysis only")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="an existing dask scheduler, e.g. tcp://host:8786 (default: a LocalCluster)")
    p.add_argument("--engine", choices=ENGINES, default="dask",
                   help="dask (default), processes (a plain local process pool) or serial")
    p.add_argument("--batch-size", type=int, default=None, help="draws per task (default: ~8 tasks per worker)")
    p.add_argument("--memory-limit", default="auto", help="per-worker memory limit of the LocalCluster")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--no-progress", "--quiet", dest="no_progress", action="store_true",
                   help="no progress bar (--quiet as in tune and run)")
    p.add_argument("-o", "--out", required=True, metavar="OUT", help="output folder")


def print_summary(doc, out=None) -> None:
    """Yield and a per-loop table (nominal, median, 1-99 %)."""
    from rich.console import Console  # deferred: rich is only needed for terminal output
    from rich.table import Table  # deferred: import cost

    console = Console(file=out or sys.stdout, width=150)
    y = doc["yield"]
    console.print(f"yield (every hard goal met): {y['value']:.4f}  95 % interval [{y['ci_low']:.4f}, "
                  f"{y['ci_high']:.4f}]  ({y['k']}/{y['n']} draws, {y['method']})")
    t = Table(title=f"{doc['n']} draws of {doc['spec']['name']} (seed {doc['seed']})")
    for c in ("loop", "metric", "nominal", "median", "q01", "q99", "worst", "worst draw"):
        t.add_column(c)
    for loop, ms in doc["loops"].items():
        for metric in ("ugf_hz", "phase_margin_deg", "gain_margin_db", "modulus_margin"):
            s = ms[metric]
            w = s.get("worst") or {}
            t.add_row(loop, metric, fmt(s["nominal"], ".5g"), fmt(s["median"], ".5g"), fmt(s["q01"], ".5g"),
                      fmt(s["q99"], ".5g"), fmt(w.get("value"), ".5g"), str(w.get("index", "-")))
    console.print(t)
    if doc["failed_goals"]:
        console.print("failed goals (draws): " + ", ".join(f"{k} {v}" for k, v in doc["failed_goals"].items()))
    if doc["errors"]:
        console.print(f"warning: {len(doc['errors'])} draws could not be analysed (counted as failing), "
                      f"first: {doc['errors'][0]}", style="yellow")


def run(args) -> int:
    if args.n < 1:
        raise NestDesignError(f"-n: expected >= 1 draws, found {args.n}")
    check_output_folder(args.out)  # refuse a file or a user's folder before any work
    spec = load_spec_from_args(args)
    res = montecarlo(spec, args.n, seed=args.seed, simulate=args.simulate, engine=args.engine,
                     workers=args.workers, scheduler=args.scheduler, batch_size=args.batch_size,
                     memory_limit=args.memory_limit, progress=not args.no_progress)
    doc = res.to_dict()
    with atomic_directory(Path(args.out)) as tmp:  # replaced as a whole: no stale figures
        if not args.no_figures:
            (tmp / "figures").mkdir()
            write_montecarlo_figures(doc, tmp / "figures")
        write_json(tmp / "montecarlo.json", doc)
    print_summary(doc)
    return 0
