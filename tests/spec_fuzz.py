"""Spec fuzzing: mutated variants of a spec that uses every plant and compensator block type and every
goal, run through ``load_spec`` (YAML text) and ``analyze``.  Outcomes: ``ok`` (a result),
``refused`` (a nestdesign error naming the file), ``escape`` (anything else, or a nestdesign error
in pydantic's words), ``hang`` (over the time limit).  Used by tests/test_spec_fuzz.py and
benchmarks/spec_fuzz.py."""

from __future__ import annotations

import atexit
import copy
import math
import shutil
import signal
import tempfile
import time
import warnings
from collections import Counter
from pathlib import Path
from typing import Any

import yaml

from nestdesign.analysis import analyze
from nestdesign.errors import NestDesignError
from nestdesign.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
PLANTS = ROOT / "plants"
PYDANTIC_WORDS = ("Value error", "Input should", "validation error", "For further information")


def kitchen_sink() -> dict[str, Any]:
    """A valid spec with every plant block type, every compensator block type and every goal."""
    fsm = str(PLANTS / "dws_fsm_h.yaml")
    fsm_txt = str(PLANTS / "dws_fsm_h.txt")
    hexa = str(PLANTS / "hexapod_h.yaml")
    return {
        "schema": "nestdesign-spec", "schema_version": 1, "name": "fuzz",
        "matrices": {"m1": {"value": [[1.0]]}},
        "axes": {"h": {
            "dws": {
                "fs_hz": 19531.25, "computation_delay_samples": 0.5, "hold": "zoh",
                "plant": [
                    {"type": "model", "path": fsm, "measurement": fsm_txt},
                    {"type": "matrix", "name": "m1"},
                    {"type": "matrix", "name": "m1", "inverse": True},
                    {"type": "gain", "k": 1.0},
                    {"type": "delay", "delay_s": 1e-5},
                    {"type": "zpk", "zeros_hz": [5000.0], "poles_hz": [{"f_hz": 6000.0, "q": 0.7}, 7000.0],
                     "k": 1.0, "delay_s": 0.0},
                    {"type": "lowpass", "f_hz": 8000.0, "order": 2, "zeta": 0.6},
                    {"type": "lead_lag", "f_zero_hz": 4000.0, "f_pole_hz": 8000.0},
                    {"type": "notch", "f_hz": 9000.0, "q": 3.0, "depth": 0.1},
                    {"type": "resonant_gain", "f_hz": 2000.0, "q": 5.0, "gain": 1.1},
                    {"type": "highpass", "f_hz": 1e-3},
                    {"type": "pi", "f_zero_hz": 1e-3},
                    {"type": "integrator", "n": 0},
                ],
                "compensator": [
                    {"type": "gain", "k": {"value": 700.0, "min": 50.0, "max": 5000.0}},
                    {"type": "integrator"},
                    {"type": "lowpass", "f_hz": 3000.0},
                    {"type": "lead_lag", "f_zero_hz": 50.0, "f_pole_hz": 300.0},
                    {"type": "notch", "f_hz": 1500.0, "q": 2.0},
                    {"type": "resonant_gain", "f_hz": 0.1, "q": 2.0, "gain": 2.0},
                    {"type": "pi", "f_zero_hz": 1.0},
                    {"type": "highpass", "f_hz": 1e-4},
                    {"type": "zpk", "zeros_hz": [], "poles_hz": [20000.0], "k": 1.0},
                ],
                "goals": {
                    "ugf_hz": {"target": 110.0, "tolerance": 0.2}, "pm_min_deg": 30, "gm_min_db": 3,
                    "modulus_margin_min": 0.3, "s_peak_max_db": 10.0,
                    "s_bounds": [{"f_hz": 1.0, "max_db": -20}, {"band_hz": [0.1, 1.0], "max_db": -20, "function": "S"},
                                 {"f_hz": 5000.0, "max_db": 6, "function": "T"}],
                    "l_bounds": [{"band_hz": [0.1, 1.0], "min_db": 20}],
                    "allow_extra_crossovers": True, "gain_stabilised_min_db": 1.0, "soft": ["s_bounds"],
                },
            },
            "aocs": {
                "fs_hz": 2.384185791015625, "computation_delay_samples": 0, "hold": "none",
                "plant": [
                    {"type": "model", "path": hexa},
                    {"type": "closed_loop", "loop": "dws", "function": "T"},
                    {"type": "decimator", "kind": "cic", "order": 4, "fs_hz": 2.384185791015625},
                    {"type": "zoh", "fs_hz": 2.384185791015625},
                ],
                "compensator": [{"type": "gain", "k": 0.4456}, {"type": "integrator"}],
                "goals": {"ugf_hz": [0.03, 0.1], "pm_min_deg": 20},
                "discretization": {"method": "tustin_prewarp", "prewarp_hz": 0.067},
            },
        }},
        "requirements": {
            "pointing": {
                "mask": {"level_rad_rthz": 1e-8, "f_c_hz": 3e-3, "band_hz": [1e-3, 1.0]},
                "rms_band_hz": [1e-3, 1.0],
                "sources": {
                    "jitter": {"asd": {"model": "grace_fo_jitter", "a0": 1e-6}, "through": ["S.dws", "S.aocs"]},
                    "dws": {"asd": {"model": "dws_noise", "level": 1e-9, "f_corner_hz": 1e-2}, "through": ["T.dws"]},
                    "ass": {"asd": {"model": "ass_noise", "level": 1e-9, "f_corner_hz": 1e-2}, "through": ["T.dws", 0.5]},
                    "white": {"asd": {"model": "white", "level": 1e-10}, "through": ["S.dws"]},
                    "pl": {"asd": {"model": "power_law", "level": 1e-10, "f_corner_hz": 1e-2, "alpha": 1.0},
                           "through": ["S.aocs"]},
                },
            },
            "ttl": {},
        },
        "tuning": {"objective": {"type": "max_low_freq_gain", "band_hz": [0.1, 1.0]}, "seed": 3},
        "simulation": {"duration_s": 100.0, "seed": 1},
    }


def leaf_paths(d: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path into the spec (mappings and lists), leaves and inner nodes alike."""
    out = [prefix] if prefix else []
    if isinstance(d, dict):
        for k, v in d.items():
            out += leaf_paths(v, prefix + (k,))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out += leaf_paths(v, prefix + (i,))
    return out


HOSTILE: list[Any] = [
    None, True, 0, -1, 1e300, -1e308, 1e-320, float("nan"), float("inf"), "abc", "1e2", "", "\x01", [],
    [None], ["abc"], [1.0, 0.5], [2, 2], {}, {1: 2}, {"value": 1e9}, {"f_hz": 1, "q": {}}, 10**40, 2**63,
    "S.nowhere", [[1, 2], [3]], {"type": "lowpass"}, 1e6, -0.0, 0.5, 3, "T",
]


def mutate(base: dict[str, Any], rnd: Any, n_ops: int) -> dict[str, Any]:
    """Apply ``n_ops`` random mutations (``rnd`` is a ``random.Random`` or hypothesis-driven chooser)."""
    d = copy.deepcopy(base)
    for _ in range(n_ops):
        paths = leaf_paths(d)
        if not paths:
            break
        path = rnd.choice(paths)
        parent = d
        for p in path[:-1]:
            parent = parent[p]
        key = path[-1]
        op = rnd.choice(["hostile", "hostile", "scale", "scale", "delete", "unknown", "retype", "swap"])
        cur = parent[key]
        if op == "hostile":
            parent[key] = copy.deepcopy(rnd.choice(HOSTILE))
        elif op == "scale" and isinstance(cur, (int, float)) and not isinstance(cur, bool):
            parent[key] = cur * 10 ** rnd.uniform(-8, 8) * rnd.choice([1, 1, 1, -1])
        elif op == "delete":
            if isinstance(parent, list):
                parent.pop(key)
            else:
                parent.pop(key)
        elif op == "unknown" and isinstance(cur, dict):
            cur[rnd.choice(["order", "params", "kind", "zzz", "q", "zeta", "k"])] = rnd.choice(HOSTILE)
        elif op == "retype" and isinstance(cur, dict) and "type" in cur:
            cur["type"] = rnd.choice(["model", "measurement", "gain", "matrix", "delay", "zoh", "decimator",
                                      "zpk", "closed_loop", "lowpass", "lead_lag", "notch", "integrator",
                                      "pi", "highpass", "resonant_gain", "wobble"])
        elif op == "swap" and isinstance(cur, list) and len(cur) > 1:
            cur.reverse()
        else:
            parent[key] = copy.deepcopy(rnd.choice(HOSTILE))
    return d


class _Timeout(Exception):
    pass


def _alarm(signum: int, frame: Any) -> None:
    raise _Timeout(signal.Signals(signum).name)


#: wall-clock backstop of a spec, as a multiple of its CPU limit (work blocked without CPU)
WALL_FACTOR = 10.0


def _located(msg: str, p: Path) -> bool:
    """An analysis error names the spec file and then a key path (issue 17: file and key path)."""
    from nestdesign.errors import _KEY_FIRST

    for f in (str(p.resolve()), str(p)):
        if msg.startswith(f + ": ") and _KEY_FIRST.match(msg[len(f) + 2:]):
            return True
    return False


def run_one(data: dict[str, Any], tmp: Path, *, analyse: bool = True, limit_s: float = 60.0) -> tuple[str, str, float]:
    """Write ``data`` as YAML, load it and (if valid) analyse it; returns (outcome, detail, CPU seconds).

    A hang is judged in CPU seconds of this process (``ITIMER_PROF``: user + system time), so a
    loaded machine does not turn slow specs into hangs; a wall-clock backstop of
    ``WALL_FACTOR * limit_s`` catches work that blocks without using the CPU.
    """
    p = tmp / "fuzz.yaml"
    try:
        text = yaml.safe_dump(data, allow_unicode=True)
    except Exception as exc:  # noqa: BLE001 - the fuzzer built something PyYAML cannot write
        return "skipped", repr(exc), 0.0
    p.write_text(text, encoding="utf-8")
    c0 = time.process_time()
    old = {sig: signal.signal(sig, _alarm) for sig in (signal.SIGPROF, signal.SIGALRM)}
    signal.setitimer(signal.ITIMER_PROF, limit_s)
    signal.setitimer(signal.ITIMER_REAL, WALL_FACTOR * limit_s)
    stage = "load"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            spec = load_spec(p)
            if analyse:
                stage = "analyze"
                analyze(spec, raw=False, continuous=False)
        outcome, detail = "ok", ""
    except _Timeout as exc:
        outcome, detail = "hang", f"{stage} ({'CPU' if str(exc) == 'SIGPROF' else 'wall'} limit)"
    except NestDesignError as exc:
        msg = str(exc)
        bad = [w for w in PYDANTIC_WORDS if w in msg]
        if bad or (stage == "load" and not msg.startswith(str(p))):
            outcome, detail = "escape", f"{stage}: {type(exc).__name__}: wording: {msg[:300]}"
        elif stage == "analyze" and not _located(msg, p):
            outcome, detail = "escape", f"analyze: {type(exc).__name__} without file and key path: {msg[:300]}"
        else:
            outcome, detail = f"refused_{stage}", msg[:200]
    except Exception as exc:  # noqa: BLE001 - this is what the fuzzer looks for
        outcome, detail = "escape", f"{stage}: {type(exc).__name__}: {str(exc)[:300]}"
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.setitimer(signal.ITIMER_REAL, 0)
        for sig, handler in old.items():
            signal.signal(sig, handler)
    return outcome, detail, time.process_time() - c0


def mutated_specs(n: int, seed: int) -> list[dict[str, Any]]:
    """The ``n`` mutated kitchen-sink specs of ``seed`` (1-3 mutations each), in order."""
    import random

    rnd = random.Random(seed)
    base = kitchen_sink()
    return [mutate(base, rnd, rnd.randint(1, 3)) for _ in range(n)]


_WORKER: dict[str, Any] = {}


def _worker_init(analyse: bool, limit_s: float) -> None:
    _WORKER.update(tmp=Path(tempfile.mkdtemp(prefix="specfuzz-")), analyse=analyse, limit_s=limit_s)
    atexit.register(shutil.rmtree, _WORKER["tmp"], True)


def _worker_run(item: tuple[int, dict[str, Any]]) -> tuple[int, str, str, float]:
    i, data = item
    return (i, *run_one(data, _WORKER["tmp"], analyse=_WORKER["analyse"], limit_s=_WORKER["limit_s"]))


def campaign(n: int, seed: int, tmp: Path, *, analyse: bool = True, limit_s: float = 60.0,
             progress: Any = None, workers: int = 1) -> dict[str, Any]:
    """``n`` mutated kitchen-sink specs from ``seed``; counts of each outcome and the escapes.

    ``workers > 1`` runs the specs in that many processes (the same specs and outcomes as one:
    they are drawn up front, and each is judged by its own CPU time).  Times are CPU seconds.
    """
    specs = mutated_specs(n, seed)
    # the unmutated spec's time in the same run: the reference for "slow" on a loaded machine
    base_s = run_one(kitchen_sink(), tmp, analyse=analyse, limit_s=limit_s)[2]
    counts: Counter = Counter()
    escapes: list[str] = []
    cases: list[Any] = []  # the specs that escaped or hung, to replay
    slow: list[float] = []
    t_max = 0.0
    if workers > 1:
        import multiprocessing

        pool = multiprocessing.get_context("fork").Pool(workers, _worker_init, (analyse, limit_s),
                                                        maxtasksperchild=200)
        results = pool.imap(_worker_run, enumerate(specs), chunksize=1)
    else:
        pool = None
        results = ((i, *run_one(d, tmp, analyse=analyse, limit_s=limit_s)) for i, d in enumerate(specs))
    try:
        for i, outcome, detail, dt in results:
            counts[outcome] += 1
            t_max = max(t_max, dt)
            if dt > 10.0:
                slow.append(dt)
            if outcome in ("escape", "hang"):
                escapes.append(f"#{i}: {detail}")
                cases.append(specs[i])
            if progress is not None:
                progress({"done": sum(counts.values()), "counts": dict(counts), "escapes": escapes,
                          "over_10s": len(slow), "max_s": t_max, "base_s": base_s, "cases": cases})
    finally:
        if pool is not None:
            pool.terminate()
    return {"n": n, "seed": seed, "counts": dict(counts), "escapes": escapes, "over_10s": len(slow),
            "max_s": t_max if math.isfinite(t_max) else None, "base_s": base_s, "cases": cases,
            "workers": workers, "time": "CPU seconds per spec"}
