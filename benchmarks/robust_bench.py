"""Benchmark: Monte-Carlo draws per second on dask (1 and 2 local workers), per-task overhead.

Run (from the repository root)::

    python benchmarks/robust_bench.py --draws 24 --sim-draws 4 --md benchmarks/robust_bench.md

Measured in one run on ``specs/grace-fo-nested.yaml`` (4 loops, every plant drawn from its fit
covariance, both matrices from their fitted sigma):

* analysis-only draws per second on a LocalCluster of 1 and of 2 workers (parallel efficiency =
  rate(2) / (2 rate(1))), the same draws each time (the numbers are compared: identical);
* draws per second with a 6 h time-domain simulation per draw (both axes, nested loops), 1 and 2
  workers;
* the per-task overhead: round trips of empty tasks (``evaluate_batch`` on no index) on the same
  cluster, as a fraction of the batch the engine would send (``batches``) at the measured per-draw
  cost;
* the in-process (serial) per-draw cost as the reference.

The machine's load average is printed beside each figure: the project machine has 2 cores shared
by several jobs, so the absolute rates move with it; the ratios are what the benchmark shows.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from nestdesign.robust.engine import batches, local_scheduler, run_draws
from nestdesign.robust.evaluate import Job, evaluate_batch
from nestdesign.robust.montecarlo import envelope_grids
from nestdesign.robust.uncertainty import build_uncertainty
from nestdesign.spec import load_spec
from nestdesign.atomic import atomic_write_text


def _load() -> str:
    return "%.1f" % os.getloadavg()[0]


def _rate(job: Job, n: int, workers: int) -> tuple[float, dict, str]:
    with local_scheduler("dask", workers, None) as (_, address):
        run_draws(job, range(workers), engine="dask", scheduler=address, progress=False)  # warm the workers
        t = time.perf_counter()
        res, _ = run_draws(job, range(100, 100 + n), engine="dask", scheduler=address, progress=False)
        dt = time.perf_counter() - t
    return n / dt, res, _load()


def _overhead(job: Job, n_tasks: int = 200) -> float:
    """Seconds per empty task (submit, schedule, run, gather) on a 2-worker LocalCluster."""
    import distributed  # optional dependency: the benchmark is about the dask engine

    with local_scheduler("dask", 2, None) as (_, address), distributed.Client(address) as c:
        jf = c.scatter(job, broadcast=True)
        c.gather(c.map(evaluate_batch, [jf] * 4, [[]] * 4, pure=False))
        t = time.perf_counter()
        c.gather(c.map(evaluate_batch, [jf] * n_tasks, [[]] * n_tasks, pure=False))
        return (time.perf_counter() - t) / n_tasks



def emit_table(title: str, lines: list[str], md: str | None) -> int:
    """Print ``lines`` under a ``# title (machine, cores, Python, numpy)`` heading; write it to ``md``."""
    head = [f"# {title} ({platform.machine()}, {os.cpu_count()} cores, CPython {platform.python_version()}, "
            f"numpy {np.__version__})", ""]
    text = "\n".join(head + lines) + "\n"
    print(text)
    if md:
        atomic_write_text(md, text)
    return 0

def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--spec", default="specs/grace-fo-nested.yaml")
    ap.add_argument("--draws", type=int, default=24, help="analysis-only draws per configuration")
    ap.add_argument("--sim-draws", type=int, default=4, help="draws with a 6 h simulation per configuration")
    ap.add_argument("--md", default=None, help="write the table here (markdown)")
    args = ap.parse_args()
    spec = load_spec(args.spec)
    unc = build_uncertainty(spec)
    grid, _ = envelope_grids(spec)
    job = Job(spec, unc, 0, {}, grid)
    rows = []

    t = time.perf_counter()
    serial, _ = run_draws(job, range(100, 104), engine="serial", progress=False)
    per_draw = (time.perf_counter() - t) / 4
    rows.append(("serial (in-process), analysis only", f"{1 / per_draw:.3g} draws/s", f"{per_draw:.3g} s/draw", _load()))

    r1, res1, l1 = _rate(job, args.draws, 1)
    r2, res2, l2 = _rate(job, args.draws, 2)
    same = all(res1[i].metrics == res2[i].metrics for i in res1)
    rows.append(("dask, 1 worker, analysis only", f"{r1:.3g} draws/s", f"{1 / r1:.3g} s/draw", l1))
    rows.append(("dask, 2 workers, analysis only", f"{r2:.3g} draws/s",
                 f"efficiency {r2 / (2 * r1):.2f}; identical numbers: {same}", l2))

    sim_job = Job(spec, unc, 0, {}, grid, simulate_s=6 * 3600.0)
    s1, _, ls1 = _rate(sim_job, args.sim_draws, 1)
    s2, _, ls2 = _rate(sim_job, args.sim_draws, 2)
    rows.append(("dask, 1 worker, + 6 h simulation per draw", f"{s1:.3g} draws/s", f"{1 / s1:.3g} s/draw", ls1))
    rows.append(("dask, 2 workers, + 6 h simulation per draw", f"{s2:.3g} draws/s",
                 f"efficiency {s2 / (2 * s1):.2f}", ls2))

    ov = _overhead(job)
    size = len(batches(range(1000), 2)[0])
    frac = ov / (size / r1)
    rows.append(("per-task overhead (empty task, 2 workers)", f"{ov * 1e3:.3g} ms/task",
                 f"{100 * frac:.2g} % of a {size}-draw batch (n = 1000, 2 workers)", _load()))

    sim_cost = 1 / s1
    campaign = 1e4 * sim_cost * 4 / 100  # 24 h = 4 x 6 h; 100 workers
    lines = [f"`python benchmarks/robust_bench.py --draws {args.draws} --sim-draws {args.sim_draws}` on "
             f"`{args.spec}`", "",
             "| configuration | rate | note | load avg |", "| --- | --- | --- | --- |"]
    lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    lines += ["", f"Campaign estimate: 10^4 draws x 24 h simulation at the measured {sim_cost:.3g} s per "
                  f"6 h draw on one worker (x4 for 24 h, linear in the simulated time) on 100 workers: "
                  f"{campaign / 3600:.3g} h wall ({1e4 * sim_cost * 4 / 3600:.3g} worker-hours)."]
    return emit_table("robust_bench", lines, args.md)


if __name__ == "__main__":
    raise SystemExit(main())
