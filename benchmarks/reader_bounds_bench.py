"""Reader parsing cost on pathological fields: the old backtracking regexes (peer) vs the current code.

    python benchmarks/reader_bounds_bench.py

Prints seconds per case and the ratio old/new.  The "old" expressions are the ones the readers used
before issue 17 (kept here only as the peer): a number regex with two ambiguous digit runs and a
header-field regex with a lazy key followed by optional spaces.
"""

from __future__ import annotations

import re
import time

from nestdesign.errors import MeasurementFormatError
from nestdesign.io._raw import parse_table
from nestdesign.io.sr785_header import split_field

OLD_NUM = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")
OLD_FIELD = re.compile(r"^([^:=]+?)\s*[:=]\s?(.*)$")


def _time(fn, *args) -> float:
    t0 = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t0


def _new_number(tok: str) -> None:
    try:
        parse_table([(1, f"{tok} 1 2")], "bench", ncols=3)
    except MeasurementFormatError:
        pass


def main() -> None:
    print("| case | old regex [s] | now [s] | old / now |")
    print("| --- | --- | --- | --- |")
    for n in (5_000, 10_000, 20_000):
        tok = "1" * n + "x"
        old = _time(OLD_NUM.match, tok)
        new = _time(_new_number, tok)
        print(f"| {n}-digit number field + 'x' | {old:.3g} | {new:.2g} | {old / new:.3g} |")
    for n in (5_000, 10_000, 20_000):
        line = "Measurement Group" + " " * n + "x"
        old = _time(OLD_FIELD.match, line)
        new = _time(split_field, line)
        print(f"| header line, {n} spaces, no ':' | {old:.3g} | {new:.2g} | {old / new:.3g} |")


if __name__ == "__main__":
    main()
