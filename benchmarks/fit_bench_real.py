"""Real-data table of ``benchmarks/fit_bench.py``: every measurement in ``../shared/realdata``
(SR785 and DTT) fitted by nestdesign and by LIGO IIRrational, side by side.

IIRrational (``wield.iirrational`` 2.9.5) needs NumPy < 2 and runs in its own venv through
``benchmarks/iirrational_runner.py`` (see its docstring for the venv).  It takes minutes per
file, so its results are cached as ``<cache>/<file stem>.json`` and reused; ``--iir-python``
runs it for files missing from the cache.  It gets the same data and, where the file has them,
the same coherence; for SR785 files (no quality column) it runs with its defaults.
"""

from __future__ import annotations

import json
import subprocess
import time
import warnings
from pathlib import Path

import numpy as np

from nestdesign.errors import MeasurementFormatError
from nestdesign.fit import fit_plant
from nestdesign.fit.weights import data_weights
from nestdesign.io import read_response

ROOT = Path(__file__).resolve().parents[1]
RUNNER = ROOT / "benchmarks" / "iirrational_runner.py"


def real_files(realdata: Path) -> list[Path]:
    """The measurement files (a TFSR785 pair counted once, by its .dat)."""
    sr = sorted(p for p in (realdata / "sr785").glob("*") if p.suffix in (".txt", ".dat"))
    return sr + sorted((realdata / "dtt").glob("*.xml"))


def _rel(h_model, h):
    rel = np.abs(h_model / h - 1.0)
    return rel[np.isfinite(rel)]


def _iir(path: Path, resp, cache: Path | None, python: str | None):
    if cache is None:
        return None
    out = cache / f"{path.stem}.json"
    if not out.is_file() and python:
        args = {"f_hz": resp.f_hz.tolist(), "re": resp.h.real.tolist(), "im": resp.h.imag.tolist(),
                "coherence": None if resp.coherence is None else resp.coherence.tolist()}
        proc = subprocess.run([python, str(RUNNER)], input=json.dumps(args), text=True, check=False,
                              capture_output=True)
        if proc.returncode != 0:
            return {"error": proc.stderr.strip().splitlines()[-1] if proc.stderr else "failed"}
        cache.mkdir(parents=True, exist_ok=True)
        out.write_text(proc.stdout)
    if not out.is_file():
        return None
    try:
        return json.loads(out.read_text())
    except json.JSONDecodeError:  # a run still writing, or one that died
        return None


def run_real(realdata: Path, cache: Path | None = None, python: str | None = None) -> list[dict]:
    """One row per (file, nestdesign setting), with the IIRrational figures beside it."""
    rows = []
    for path in real_files(realdata):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                resp = read_response(path)
            except MeasurementFormatError as exc:
                rows.append({"file": path.name, "refused": str(exc).split(": ", 1)[-1][:90]})
                continue
        iir = _iir(path, resp, cache, python)
        sig = data_weights(resp).sigma
        settings = [("default", {})]
        if resp.metadata.get("format") == "dtt-xml":
            settings.append(("--unstable", {"stable": False}))
        for label, kw in settings:
            c0, t0 = time.process_time(), time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                m = fit_plant(resp, accept_failed=True, **kw)
            cpu, dt = time.process_time() - c0, time.perf_counter() - t0
            rel = _rel(m.response(resp.f_hz), resp.h)
            row = {"file": path.name, "setting": label, "n": resp.n_points,
                   "order": (m.zeros.size, m.poles.size), "median": float(np.median(rel)),
                   "p90": float(np.percentile(rel, 90)), "chi2_dof": m.stats.chi2_dof,
                   "verdict": m.stats.verdict_detail.split(" (chi2")[0], "t": dt, "cpu": cpu,
                   "rhp_poles": int(sum(m.poles.real > 0)),
                   "weights": m.stats.weights}
            if iir is not None and "re" in iir:
                hi = np.asarray(iir["re"]) + 1j * np.asarray(iir["im"])
                ok = np.isfinite(hi)
                ri = _rel(hi[ok], resp.h[ok])
                r = np.log(hi[ok] / resp.h[ok])
                npar = iir["n_zeros"] + iir["n_poles"] + 2
                chi = float(np.sum((r.real / sig[ok]) ** 2 + (np.angle(hi[ok] / resp.h[ok]) / sig[ok]) ** 2))
                row.update(iir_order=(iir["n_zeros"], iir["n_poles"]), iir_median=float(np.median(ri)),
                           iir_p90=float(np.percentile(ri, 90)),
                           iir_chi2_dof=chi / max(2 * int(ok.sum()) - npar, 1),
                           iir_t=iir["seconds"], iir_cpu=iir.get("cpu_seconds"),
                           iir_versions=iir.get("versions"),
                           iir_points=int(ok.sum()))
            elif iir is not None:
                row["iir_error"] = iir.get("error", "?")
            rows.append(row)
            print(f"{path.name[:48]:48s} {label:10s} med {row['median']:.3g} p90 {row['p90']:.3g} "
                  f"cpu {cpu:.2f}s | IIRrational med {row.get('iir_median', float('nan')):.3g} "
                  f"t {row.get('iir_t', float('nan')):.0f}s | {row['verdict']}", flush=True)
    return rows


def markdown_real(rows: list[dict]) -> str:
    """The real-data table and its notes."""
    vers = next((r["iir_versions"] for r in rows if r.get("iir_versions")), None)
    lines = [
        "## Real measurements (`../shared/realdata`)", "",
        "nestdesign `fit_plant` with default settings (`stable='auto'`: right-half-plane poles "
        "only when the stable fit fails; for the DTT file also `stable=False`, which IIRrational "
        "allows by default) against IIRrational `v2.data2filter` with its defaults (DTT: the "
        "file's coherence passed as `coherence=`). |dH/H| over every point of the file; "
        "CPU = process CPU seconds (IIRrational: getrusage of its process); "
        "IIRrational's chi2/dof uses nestdesign's sigma (same weights) and its own parameter "
        "count. IIRrational versions: " + (", ".join(f"{k} {v}" for k, v in vers.items())
                                            if vers else "not run") + ".", "",
        "| file | setting | points | nestdesign (nz, np), RHP poles | median | p90 | chi2/dof | verdict | CPU [s] | wall [s] | IIRrational (nz, np) | median | p90 | chi2/dof | CPU [s] | wall [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if "refused" in r:
            lines.append(f"| {r['file']} | - | - | refused: {r['refused']} | | | | | | | | | | | | |")
            continue
        iir = ("| {0} | {1:.3g} | {2:.3g} | {3:.3g} | {4} | {5:.0f} |".format(
            r["iir_order"], r["iir_median"], r["iir_p90"], r["iir_chi2_dof"],
            "-" if r.get("iir_cpu") is None else f"{r['iir_cpu']:.1f}", r["iir_t"])
            if "iir_median" in r else f"| {r.get('iir_error', 'not run')} | | | | | |")
        lines.append(f"| {r['file']} | {r['setting']} | {r['n']} | {r['order']}, {r['rhp_poles']} | "
                     f"{r['median']:.3g} | {r['p90']:.3g} | {r['chi2_dof']:.3g} | "
                     f"{r['verdict'].replace('|', chr(92) + '|')} | "
                     f"{r['cpu']:.2f} | {r['t']:.2f} " + iir)
    return "\n".join(lines) + "\n"
