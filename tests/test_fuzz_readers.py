"""Fuzzing the readers: corrupted variants of valid files either read as a valid response or raise
MeasurementFormatError naming the file -- nothing else may escape, and the safety net inside
read_raw must never be what catches it."""

from __future__ import annotations

import time
import warnings
from collections import Counter

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nestdesign import FrequencyResponse, MeasurementFormatError, read_response
from nestdesign.errors import DataQualityWarning
from nestdesign.io import RawFile, read_raw

from _fixtures import DATA, REALDATA

# seeds: (name, bytes, in-memory siblings)
_SEEDS: list[tuple[str, bytes, dict[str, bytes]]] = []
for p in sorted(DATA.glob("srm_*.txt")) + sorted(DATA.glob("gen_*")):
    _SEEDS.append((p.name, p.read_bytes(), {}))
for stem in ("tf3", "tf5", "tfsent", "ag"):
    dat, par = (DATA / f"{stem}.dat").read_bytes(), (DATA / f"{stem}.par").read_bytes()
    _SEEDS.append((f"{stem}.dat", dat, {f"{stem}.par": par}))
    _SEEDS.append((f"{stem}.par", par, {f"{stem}.dat": dat}))
_real = REALDATA / "sr785"
if _real.is_dir():  # read in memory only, never copied
    for p in sorted(_real.glob("*.txt")) + sorted(_real.glob("*.dat")):
        sib = {}
        if p.suffix == ".dat" and p.with_suffix(".par").is_file():
            sib = {p.with_suffix(".par").name: p.with_suffix(".par").read_bytes()}
        _SEEDS.append((p.name, p.read_bytes(), sib))

JUNK = [b"nan", b"NaN", b"inf", b"-inf", b"1e999", b"-1e400", b"abc", b"1.2.3", b"+", b"",
        b"1e308", b"-2.5252232e+007", b"0", b"-0", b"\xfb", b"\x00", b"1,5", b"9" * 400]


def _lines(b: bytes) -> list[bytes]:
    return b.split(b"\n")


@st.composite
def mutated(draw):
    name, data, sib = draw(st.sampled_from(_SEEDS))
    target_sibling = bool(sib) and draw(st.booleans()) and draw(st.booleans())
    key = next(iter(sib)) if target_sibling else None
    buf = sib[key] if target_sibling else data
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(
            ["truncate", "token", "shuffle", "duplicate", "delete", "columns", "noise", "flip", "empty", "huge",
             "digits", "spaces", "hashrow", "droprows"]))
        lines = _lines(buf)
        i = draw(st.integers(0, max(len(lines) - 1, 0)))
        if op == "truncate":
            buf = buf[: draw(st.integers(0, len(buf)))]
        elif op == "token":
            sep = b"," if b"," in lines[i] else (b"\t" if b"\t" in lines[i] else b" ")
            toks = lines[i].split(sep)
            j = draw(st.integers(0, max(len(toks) - 1, 0)))
            toks[j] = draw(st.sampled_from(JUNK))
            lines[i] = sep.join(toks)
            buf = b"\n".join(lines)
        elif op == "shuffle":
            perm = draw(st.permutations(range(len(lines))))
            buf = b"\n".join(lines[k] for k in perm)
        elif op == "duplicate":
            lines.insert(i, lines[i])
            buf = b"\n".join(lines)
        elif op == "delete":
            del lines[i]
            buf = b"\n".join(lines)
        elif op == "columns":
            lines[i] = lines[i] + draw(st.sampled_from([b" 1.0", b",1.0", b"\t1"])) if draw(st.booleans()) \
                else lines[i].rsplit(b" ", 1)[0]
            buf = b"\n".join(lines)
        elif op == "noise":
            at = draw(st.integers(0, len(buf)))
            buf = buf[:at] + draw(st.binary(min_size=1, max_size=64)) + buf[at:]
        elif op == "flip":
            if buf:
                at = draw(st.integers(0, len(buf) - 1))
                buf = buf[:at] + bytes([draw(st.integers(0, 255))]) + buf[at + 1:]
        elif op == "empty":
            buf = draw(st.sampled_from([b"", b"\n\n", b"   ", b"#\n"]))
        elif op == "huge":
            toks = lines[i].split()
            if toks:
                toks[-1] = draw(st.sampled_from([b"1e300", b"-1e300", b"1e38", b"1e-320", b"123456789e100"]))
                lines[i] = b"    ".join(toks)
                buf = b"\n".join(lines)
        elif op == "digits":  # a 20,000-40,000-digit field (the old number regex took 34 s on it)
            toks = lines[i].split()
            if toks:
                toks[draw(st.integers(0, len(toks) - 1))] = b"1" * draw(st.sampled_from([20000, 40000])) + \
                    draw(st.sampled_from([b"", b"x", b"e", b".5e+"]))
                lines[i] = b" ".join(toks)
                buf = b"\n".join(lines)
        elif op == "spaces":  # a long run of spaces in a header-like line (the old header regex backtracked)
            lines[i] = lines[i][:8] + b" " * draw(st.sampled_from([3000, 20000])) + lines[i][8:]
            buf = b"\n".join(lines)
        elif op == "hashrow":  # a bit flip turning a data row's leading '+' into '#'
            rows = [k for k, ln in enumerate(lines) if ln[:1] in (b"+", b"-") or ln[:1].isdigit()]
            if rows:
                k = rows[draw(st.integers(0, len(rows) - 1))]
                lines[k] = b"#" + lines[k][1:]
                buf = b"\n".join(lines)
        elif op == "droprows":  # a truncated sweep: the last rows lost, the header still says N
            rows = [k for k, ln in enumerate(lines) if ln[:1] in (b"+", b"-") or ln[:1].isdigit()]
            if len(rows) > 2:
                cut = rows[-draw(st.integers(1, len(rows) - 1))]
                buf = b"\n".join(lines[:cut])
    if target_sibling:
        return name, data, {**sib, key: buf}
    return name, buf, sib


#: a read slower than this counts as a hang
HANG_S = 10.0


def classify(name: str, data: bytes, sib: dict[str, bytes]) -> str:
    """``"read"``, ``"refused"`` (MeasurementFormatError naming the file), or what went wrong:
    ``"escape"`` (any other exception, or a refusal without the file name / from the safety net),
    ``"hang"`` (> HANG_S), ``"short"`` (fewer rows than the header states, without a warning),
    ``"invalid"`` (a response that is not finite and increasing)."""
    raw = RawFile(name, data, sib)
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            r = read_raw(raw)
            outcome = "read"
        except MeasurementFormatError as exc:
            msg = str(exc)
            outcome = "refused" if name in msg and "internal reader error" not in msg else "escape"
        except Exception:  # noqa: BLE001 - counted, reported by the callers
            outcome = "escape"
    if time.perf_counter() - t0 > HANG_S:
        return "hang"
    if outcome != "read":
        return outcome
    if not (isinstance(r, FrequencyResponse) and r.n_points >= 1 and np.all(np.diff(r.f_hz) > 0)
            and np.all(r.f_hz > 0) and np.all(np.isfinite(r.h))):
        return "invalid"
    stated, rows = r.metadata.get("points_in_header"), r.metadata.get("rows_in_file")
    if rows is not None:
        rows -= sum(d["count"] for d in r.metadata.get("dropped", []) if d["reason"].startswith("wrap row"))
    if stated is not None and rows is not None and rows != stated:
        if not any(issubclass(w.category, DataQualityWarning) and "header states" in str(w.message)
                   for w in caught):
            return "short"
    return "read"


def _check(name: str, data: bytes, sib: dict[str, bytes]) -> None:
    outcome = classify(name, data, sib)
    assert outcome in ("read", "refused"), (outcome, name, data[:200])


@settings(max_examples=2500, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
@given(mutated())
def test_corrupted_variants(case):
    _check(*case)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.binary(max_size=2048), st.sampled_from(["x.txt", "x.dat", "x.par", "x.csv", "x_param.txt"]))
def test_binary_noise(data, name):
    _check(name, data, {})


@pytest.mark.parametrize("seed", range(len(_SEEDS)))
def test_seeds_themselves_read_or_refuse_cleanly(seed):
    _check(*_SEEDS[seed])


def test_on_disk_variants(tmp_path):
    base = (DATA / "tf3.dat").read_bytes()
    variants = [base[:37], base.replace(b"+", b"-", 5), base + b"\x00\x01", b"", base.replace(b"e+001", b"e+999")]
    (tmp_path / "v.par").write_bytes((DATA / "tf3.par").read_bytes())
    for k, v in enumerate(variants):
        p = tmp_path / "v.dat"
        p.write_bytes(v)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                read_response(p)
        except MeasurementFormatError as exc:
            assert str(p) in str(exc) and "internal reader error" not in str(exc)


def test_header_point_count_mismatch_warns_with_both_numbers():
    base = (DATA / "srm_dbdeg.txt").read_bytes()
    lines = base.split(b"\n")
    rows = [k for k, ln in enumerate(lines) if ln[:1] in (b"+", b"-")]
    lines[rows[3]] = b"#" + lines[rows[3]][1:]  # the bit flip of the audit
    with pytest.warns(DataQualityWarning, match=r"header states (\d+) frequency points but the file has (\d+)"):
        r = read_raw(RawFile("flip.txt", b"\n".join(lines)))
    stated = r.metadata["points_in_header"]
    assert r.metadata["rows_in_file"] == stated  # N + 1 rows with the wrap row, one lost


def test_pathological_fields_are_fast():
    base = (DATA / "srm_dbdeg.txt").read_bytes().split(b"\n")
    k = next(i for i, ln in enumerate(base) if ln[:1] in (b"+", b"-"))
    for bad in (b"1" * 40000 + b"x", b"1" * 40000, b"." + b"1" * 40000 + b"e"):
        lines = list(base)
        lines[k] = bad + b" 1 2"
        t0 = time.perf_counter()
        assert classify("long.txt", b"\n".join(lines), {}) == "refused"
        assert time.perf_counter() - t0 < 1.0
    lines = list(base)
    lines[1] = b"# Measurement Group" + b" " * 30000 + b"x"  # no ':' after a long run of spaces
    t0 = time.perf_counter()
    assert classify("spaces.txt", b"\n".join(lines), {}) in ("read", "refused")
    assert time.perf_counter() - t0 < 1.0


def run_long_fuzz(n: int, seed: int = 0) -> Counter:
    """Classify ``n`` hypothesis-generated corrupted files (deterministic for a seed); the counts."""
    counts: Counter = Counter()

    @settings(max_examples=n, deadline=None, suppress_health_check=list(HealthCheck), database=None,
              derandomize=True)
    @given(mutated())
    def body(case):
        counts[classify(*case)] += 1

    body()
    return counts


@pytest.mark.slow
def test_long_fuzz_run_10000_files():
    """The long run of BENCHMARKS.md: ``pytest -m slow tests/test_fuzz_readers.py -k long -s``."""
    counts = run_long_fuzz(10_000)
    print(f"\nreader fuzz, 10000 files: {dict(counts)}")
    assert sum(counts.values()) >= 10_000 * 0.95
    assert counts["escape"] == counts["hang"] == counts["short"] == counts["invalid"] == 0, counts
