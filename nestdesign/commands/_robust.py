"""``nestdesign tune`` of a spec with ``tuning.robust``: the robust design beside the nominal one."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from nestdesign.jsonio import write_json
from nestdesign.robust.io import ROBUST_FILE
from nestdesign.robust.tuning import robust_tune
from nestdesign.tuning.output import write_outputs


def run_robust(spec: Any, args: Any, kw: dict[str, Any], print_result: Any) -> int:
    """Tune robustly, write the robust design (as ``nestdesign tune`` does) plus ``robust.json``."""
    res = robust_tune(spec, engine=args.engine, workers=args.workers, scheduler=args.scheduler, **kw)
    formats = None if args.formats.strip().lower() == "none" else [f for f in args.formats.split(",") if f]
    files = write_outputs(spec, res.robust, args.out, formats=formats)
    write_json(Path(args.out) / ROBUST_FILE, res.to_dict())
    print_result(res.robust)
    yn, yr = res.yield_nominal, res.yield_robust
    out = sys.stdout
    out.write(f"robust tuning: {res.status} ({res.scenarios} scenarios from {res.scenario_source}, "
              f"{res.rounds} back-off rounds, every scenario meets every hard goal: {res.scenarios_met}; "
              f"design {res.design_s:.1f} s of which tuner {res.tune_s:.1f} s, verification {res.verify_s:.1f} s)\n")
    for label, y in (("nominal", yn), ("robust", yr)):
        out.write(f"  {label:<8} design: Monte-Carlo yield {y['value']:.3f} [{y['ci_low']:.3f}, {y['ci_high']:.3f}] "
                  f"on {y['n']} fresh draws (target {res.target_yield:.3g})\n")
    for path in files.values():
        print(f"wrote {path}")
    print(f"wrote {Path(args.out) / ROBUST_FILE}")
    return 0 if res.status == "met" else 1
