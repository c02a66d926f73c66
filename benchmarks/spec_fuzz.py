"""Long spec-fuzz run (issue 17.7): N mutated kitchen-sink specs through load_spec and analyze.

    PYTHONPATH=. python benchmarks/spec_fuzz.py --n 2000 --seed 17 --out benchmarks/spec_fuzz.json

Counts (ok / refused at load / refused at analysis / escapes / hangs over the time limit / runs
over 10 s), the unmutated spec's time in the same run (``base_s``) and the specs that escaped or
hung (``cases``, to replay) are written to ``--out`` after every spec, so a partial run is still a
record.  The same
code runs as ``pytest -m slow tests/test_spec_fuzz.py`` (2,000 specs).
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
    ap.add_argument("--limit-s", type=float, default=60.0, help="per-spec time limit (a hang)")
    ap.add_argument("--load-only", action="store_true", help="validate only, no analyze")
    ap.add_argument("--out", type=Path, default=Path("benchmarks/spec_fuzz.json"))
    args = ap.parse_args()
    t0 = time.time()

    def progress(state: dict) -> None:
        state = {**state, "n": args.n, "seed": args.seed, "analyse": not args.load_only,
                 "limit_s": args.limit_s, "elapsed_s": round(time.time() - t0, 1)}
        args.out.write_text(json.dumps(state, indent=1, default=str) + "\n")

    with tempfile.TemporaryDirectory() as tmp:
        res = campaign(args.n, args.seed, Path(tmp), analyse=not args.load_only, limit_s=args.limit_s,
                       progress=progress)
    print(json.dumps({k: v for k, v in res.items() if k not in ("escapes", "cases")}, indent=1))
    for e in res["escapes"]:
        print("ESCAPE", e)


if __name__ == "__main__":
    main()
