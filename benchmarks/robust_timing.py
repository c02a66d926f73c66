"""Benchmark: what a Monte-Carlo draw costs, a 1000-draw run on 1 and 2 workers, a robust tune.

Run (from the repository root)::

    python benchmarks/robust_timing.py --md benchmarks/robust_timing.md

Three measurements on the shipped examples, each with CPU seconds (this process and its
children: the dask workers, the tuner's start pool) beside the wall time and the machine's load
average (the project machine has 2 cores shared by several jobs, so wall times move with the
load; CPU seconds much less):

1. the CPU cost of one analysis-only draw of ``specs/grace-fo-nested.yaml`` in process (one BLAS
   thread, as in a dask worker), mean over ``--draws`` draws;
2. ``nestdesign montecarlo specs/grace-fo-nested.yaml -n N --workers W`` for W = 2 and 1 (a
   LocalCluster each), and whether the two ``montecarlo.json`` agree draw by draw (every metric
   of every draw, the hard-goal verdicts, the yield);
3. ``nestdesign tune specs/grace-fo-nested-robust.yaml`` (2 dask workers): the design phase
   (nominal tune, back-off rounds, scenarios, augmentation) and the verification on fresh draws
   timed apart (``design_s``, ``verify_s`` of ``robust.json``), with both yields.
"""

from __future__ import annotations

import argparse
import json
import os

for _k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_k, "1")  # before numpy loads BLAS: the dask workers' setting

import resource  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402


sys.path.insert(0, str(Path(__file__).resolve().parent))
from robust_bench import emit_table  # noqa: E402


def _load() -> str:
    return "%.1f" % os.getloadavg()[0]


def _cpu_children() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _run(cmd: list[str]) -> tuple[float, float, str, int]:
    """(wall s, CPU s of the command and its children, load average at the end, exit code)."""
    c0, t0 = _cpu_children(), time.perf_counter()
    p = subprocess.run(cmd, check=False, capture_output=True, text=True)
    wall, cpu = time.perf_counter() - t0, _cpu_children() - c0
    if p.returncode not in (0, 1):
        sys.stderr.write(p.stdout + p.stderr)
        raise SystemExit(f"{' '.join(cmd)}: exit {p.returncode}")
    return wall, cpu, _load(), p.returncode


def per_draw_cpu(spec_path: str, n: int) -> float:
    """Mean CPU seconds of one analysis-only draw (envelopes included), in this process."""
    from nestdesign.robust.evaluate import Job, evaluate
    from nestdesign.robust.montecarlo import envelope_grids
    from nestdesign.robust.uncertainty import build_uncertainty
    from nestdesign.spec import load_spec

    spec = load_spec(spec_path)
    unc = build_uncertainty(spec)
    grid, raw = envelope_grids(spec)
    env = dict(grid)
    env.update({f"{k}@raw": f for k, f in raw.items()})
    job = Job(spec, unc, 0, {}, env)
    evaluate(job, unc.draw(0, 0))  # the nominal system is built once per worker
    t = time.process_time()
    for i in range(1, n + 1):
        evaluate(job, unc.draw(0, i))
    return (time.process_time() - t) / n


def same_draws(a: Path, b: Path) -> bool:
    da, db = json.loads(a.read_text()), json.loads(b.read_text())
    return da["values"] == db["values"] and da["hard_goals_met"] == db["hard_goals_met"] and \
        da["yield"] == db["yield"] and da["loops"] == db["loops"]


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--draws", type=int, default=20, help="in-process draws for the per-draw cost")
    ap.add_argument("-n", type=int, default=1000, help="draws of the montecarlo runs")
    ap.add_argument("--skip-tune", action="store_true")
    ap.add_argument("--md", default=None, help="write the table here (markdown)")
    args = ap.parse_args()
    nd = [sys.executable, "-m", "nestdesign.cli"]
    rows = []
    c = per_draw_cpu("specs/grace-fo-nested.yaml", args.draws)
    rows.append((f"one analysis-only draw, in process (mean of {args.draws})", "", f"{c:.3f}", _load(), ""))
    out = Path(tempfile.mkdtemp(prefix="robust_timing_"))
    mc = {}
    for w in (2, 1):
        mc[w] = out / f"mc{w}"
        wall, cpu, load, _ = _run(nd + ["montecarlo", "specs/grace-fo-nested.yaml", "-n", str(args.n),
                                        "--seed", "0", "--workers", str(w), "--no-progress", "-o", str(mc[w])])
        d = json.loads((mc[w] / "montecarlo.json").read_text())
        y = d["yield"]
        rows.append((f"`nestdesign montecarlo specs/grace-fo-nested.yaml -n {args.n} --workers {w}`",
                     f"{wall:.0f}", f"{cpu:.0f}", load,
                     f"yield {y['value']:.3f} [{y['ci_low']:.3f}, {y['ci_high']:.3f}]; "
                     f"{cpu / args.n:.3f} CPU s/draw all in"))
    rows.append(("the two runs agree draw by draw (every metric, verdict, yield)", "", "", "",
                 str(same_draws(mc[1] / "montecarlo.json", mc[2] / "montecarlo.json"))))
    if not args.skip_tune:
        wall, cpu, load, rc = _run(nd + ["tune", "specs/grace-fo-nested-robust.yaml", "--workers", "2",
                                         "-o", str(out / "robust")])
        r = json.loads((out / "robust" / "robust.json").read_text())
        v = r["verification"]
        yn, yr = v["nominal"]["yield"], v["robust"]["yield"]
        rows.append(("`nestdesign tune specs/grace-fo-nested-robust.yaml --workers 2`", f"{wall:.0f}", f"{cpu:.0f}",
                     load, f"status {r['status']}; {r['rounds']} back-off rounds, {r['scenarios']} scenarios"))
        rows.append(("  of which the design (tunes, scenarios, augmentation)", f"{r['design_s']:.0f}", "", "",
                     f"tuner {r['tune_s']:.0f} s"))
        rows.append((f"  of which the verification ({v['samples']} fresh draws x 2 designs)", f"{r['verify_s']:.0f}",
                     "", "", f"nominal yield {yn['value']:.3f} [{yn['ci_low']:.3f}, {yn['ci_high']:.3f}], "
                     f"robust {yr['value']:.3f} [{yr['ci_low']:.3f}, {yr['ci_high']:.3f}]"))
    lines = ["`python benchmarks/robust_timing.py`", "",
             "| what | wall s | CPU s | load avg | result |", "| --- | --- | --- | --- | --- |"]
    lines += [f"| {a} | {b} | {c_} | {d} | {e} |" for a, b, c_, d, e in rows]
    return emit_table("robust_timing", lines, args.md)


if __name__ == "__main__":
    raise SystemExit(main())
