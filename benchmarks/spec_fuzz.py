"""Long spec-fuzz run (issue 17.7): N mutated kitchen-sink specs through load_spec and analyze.

    PYTHONPATH=. nice python benchmarks/spec_fuzz.py --n 2000 --seed 17 --workers 2 --out benchmarks/spec_fuzz.json

Counts (ok / refused at load / refused at analysis / escapes / hangs over the CPU-time limit /
runs over 10 CPU seconds), the unmutated spec's CPU time in the same run (``base_s``) and the specs
that escaped or hung (``cases``, to replay) are written to ``--out`` after every spec, so a partial
run is still a record.  Times are CPU seconds of the process that ran the spec (a loaded machine
does not make a slow spec a hang).  The same code runs as ``pytest -m slow tests/test_spec_fuzz.py``
(2,000 specs).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from spec_fuzz import campaign  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=17)
    ap.add_argument("--limit-s", type=float, default=60.0, help="per-spec CPU-time limit (a hang)")
    ap.add_argument("--workers", type=int, default=2, help="processes (specs are drawn up front: same outcomes)")
    ap.add_argument("--load-only", action="store_true", help="validate only, no analyze")
    ap.add_argument("--out", type=Path, default=Path("benchmarks/spec_fuzz.json"))
    args = ap.parse_args()
    t0 = time.time()
    c0 = time.process_time()

    def progress(state: dict) -> None:
        state = {**state, "n": args.n, "seed": args.seed, "analyse": not args.load_only,
                 "limit_s": args.limit_s, "workers": args.workers, "elapsed_s": round(time.time() - t0, 1),
                 "cpu_s_parent": round(time.process_time() - c0, 1)}
        args.out.write_text(json.dumps(state, indent=1, default=str) + "\n")

    with tempfile.TemporaryDirectory() as tmp:
        res = campaign(args.n, args.seed, Path(tmp), analyse=not args.load_only, limit_s=args.limit_s,
                       progress=progress, workers=args.workers)
    print(json.dumps({k: v for k, v in res.items() if k not in ("escapes", "cases")}, indent=1))
    for e in res["escapes"]:
        print("ESCAPE", e)


if __name__ == "__main__":
    main()
