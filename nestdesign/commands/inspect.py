"""``nestdesign inspect FILE...``: what the readers make of measurement files."""

from __future__ import annotations

import argparse
import io
import sys
import warnings
from pathlib import Path

import numpy as np

from nestdesign.atomic import atomic_write_bytes
from nestdesign.commands._common import figure_format
from nestdesign.errors import DataQualityWarning, MeasurementFormatError
from nestdesign.io import measurement_path, read_response
from nestdesign.io._raw import row_ranges
from nestdesign.report.plots.raw import bode_raw
from nestdesign.response import FrequencyResponse

NAME = "inspect"
HELP = "report format, points, band, dropped rows and quality of measurement files"
DESCRIPTION = (
    "For each file: detected format, number of points, band, rows dropped by the reader and "
    "why, quality-column statistics, magnitude and phase range. Both files of a TFSR785 pair "
    "(NAME.dat + NAME.par, as a shell glob gives them) are reported once."
)

_FORMAT_NAMES = {
    "sr785-srmeasure": "SR785 SRmeasure single file",
    "sr785-tfsr785": "SR785 TFSR785 .dat + .par pair",
    "csv": "generic delimited text",
}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("files", nargs="+", metavar="FILE", help="measurement files")
    p.add_argument("--format", default=None, help="skip sniffing: srmeasure, tfsr785 or csv")
    p.add_argument("--channel", default=None,
                   help="which response of a file that holds several (generic ':<tag>' columns)")
    p.add_argument("--plot", metavar="OUT.png", default=None,
                   help="write a Bode plot of the raw data of all readable files")


def _fmt_hz(f: float) -> str:
    for scale, unit in ((1e6, "MHz"), (1e3, "kHz"), (1.0, "Hz"), (1e-3, "mHz")):
        if f >= scale:
            return f"{f / scale:.6g} {unit}"
    return f"{f * 1e6:.6g} uHz"


def _stats(name: str, a: np.ndarray) -> str:
    return (f"{name}: min {np.min(a):.4g}, median {np.median(a):.4g}, max {np.max(a):.4g}")


def report(resp: FrequencyResponse) -> list[str]:
    """Lines describing one response (as printed by ``nestdesign inspect``)."""
    m = resp.metadata
    fmt = m.get("format", "?")
    lines = [f"  format:    {fmt} ({_FORMAT_NAMES.get(fmt, 'registered reader')})"]
    if m.get("parameter_file"):
        lines.append(f"  par file:  {m['parameter_file']}")
    rows = m.get("rows_in_file")
    lines.append(f"  points:    {resp.n_points}" + (f" ({rows} rows in file)" if rows else ""))
    lo, hi = resp.band_hz
    lines.append(f"  band:      {_fmt_hz(lo)} - {_fmt_hz(hi)}")
    dropped = m.get("dropped") or []
    if not dropped:
        lines.append("  dropped:   none")
    for d in dropped:
        lines.append(f"  dropped:   {d['count']} row(s) (data rows {row_ranges(d['rows'])}): {d['reason']}")
    q = []
    if resp.coherence is not None:
        q.append(_stats("coherence", resp.coherence))
    if resp.variance is not None:
        q.append(_stats("variance", resp.variance))
    for k, c in enumerate(resp.normalized_variance_channels, start=1):
        q.append(_stats(f"SR785 normalized variance ch{k} (SNR indicator, 1 = high)", c))
    if resp.normalized_variance is not None and len(resp.normalized_variance_channels) != 1:
        q.append(_stats("normalized variance (sum)", resp.normalized_variance))
    sig = resp.relative_sigma()
    if sig is not None:
        q.append(_stats("relative sigma", sig))
    if not q:
        q.append("none in file" + (" (swept sine records no coherence)" if fmt.startswith("sr785") else ""))
    for s in q:
        lines.append(f"  quality:   {s}")
    avg = "unknown" if resp.averages is None else str(resp.averages)
    if resp.averages is not None and fmt.startswith("sr785"):
        avg += " (integration cycles)"
    lines.append(f"  averages:  {avg}")
    mag = resp.mag_db
    ph = resp.phase_deg
    lines.append(f"  magnitude: {np.min(mag):.4g} .. {np.max(mag):.4g} dB")
    lines.append(f"  phase:     {np.min(ph):.4g} .. {np.max(ph):.4g} deg (unwrapped)")
    return lines


def run(args: argparse.Namespace) -> int:
    figure_format(args.plot)  # refuse a bad figure name before any work

    seen: set[str] = set()
    ok: list[FrequencyResponse] = []
    failed = 0
    for path in args.files:
        key = str(Path(measurement_path(path)).resolve())
        if key in seen:
            continue
        seen.add(key)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                resp = read_response(path, args.format, channel=args.channel)
            except MeasurementFormatError as exc:
                sys.stderr.write(f"error: {exc}\n")
                failed += 1
                continue
        for w in caught:  # row drops are in the report; anything else is shown
            if not (issubclass(w.category, DataQualityWarning) and "dropped" in str(w.message)):
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        shown = resp.source.path if resp.source else path
        print(shown)
        print("\n".join(report(resp)))
        ok.append(resp)
    if args.plot:
        if not ok:
            sys.stderr.write(f"error: {args.plot}: no readable file to plot\n")
            return 2
        import matplotlib.pyplot as plt  # deferred: import cost

        fig = bode_raw(ok)
        buf = io.BytesIO()
        fig.savefig(buf, format=figure_format(args.plot), dpi=110)
        plt.close(fig)
        atomic_write_bytes(args.plot, buf.getvalue())
        print(f"plot: {args.plot}")
    return 2 if failed else 0
