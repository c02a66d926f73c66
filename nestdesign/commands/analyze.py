"""``nestdesign analyze SPEC``: margins per loop (model and raw data), goals, pointing budget."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from nestdesign.analysis.core import analyze
from nestdesign.atomic import atomic_directory, atomic_write_text, check_output_folder
from nestdesign.commands._common import add_spec_arguments, fmt, load_spec_from_args, write_json
from nestdesign.errors import OutputError
from nestdesign.report import fsm_only_budgets
from nestdesign.report.plots import write_analysis_figures

NAME = "analyze"
HELP = "margins, goals and pointing budget of every loop of a spec"


def add_arguments(p) -> None:
    add_spec_arguments(p)
    p.add_argument("--json", metavar="OUT.json", help="write the analysis as JSON")
    p.add_argument("--export-responses", metavar="DIR",
                   help="write each loop's open-loop response as CSV (f_hz,re,im)")
    p.add_argument("--plot", metavar="DIR", help="write Bode/Nyquist/sensitivity figures (PNG)")
    p.add_argument("--no-raw", action="store_true", help="skip the raw-data view")


def print_tables(result, out=None) -> None:
    """Rich tables: one row per loop (model and raw side by side), goals, pointing budget."""
    from rich.console import Console  # deferred: import cost
    from rich.markup import escape  # deferred: import cost
    from rich.table import Table  # deferred: import cost

    console = Console(file=out or sys.stdout, width=160)
    t = Table(title=f"Loops of {result.spec_name}", show_lines=False)
    for col in ("loop", "view", "UGF [Hz]", "PM [deg]", "GM [dB]", "mod. margin", "delay margin [s]",
                "stable", "raw UGF [Hz]", "raw PM [deg]", "ΔPM disc. [deg]", "goals"):
        t.add_column(escape(col))
    for name, la in result.loops.items():
        m, r = la.margins, la.margins_raw
        failed = [g for g in la.goals if not g.met]
        goals = f"✓ {len(la.goals)}/{len(la.goals)}" if not failed else (
            f"✗ {len(la.goals) - len(failed)}/{len(la.goals)}: "
            + ", ".join(f"{g.goal}={fmt(g.value)} (limit {fmt(g.limit) if not isinstance(g.limit, tuple) else g.limit})"
                        for g in failed))
        disc = la.discretization()
        t.add_row(name, la.view, fmt(m.ugf_hz, ".5g"), fmt(m.phase_margin_deg, ".4g"), fmt(m.gain_margin_db, ".3g"),
                  fmt(m.modulus_margin, ".3g"), fmt(m.delay_margin_s, ".3g"), fmt(m.stable),
                  fmt(r.ugf_hz if r else None, ".5g"), fmt(r.phase_margin_deg if r else None, ".4g"),
                  fmt(disc["delta_pm_deg"] if disc else None, "+.2g"), goals)
    console.print(t)
    if result.pointing:
        p = Table(title="Pointing-error budget")
        for col in ("axis", "band [Hz]", "worst margin to mask [dB]", "at [Hz]", "rms [rad]", "rms band [Hz]",
                    "meets mask"):
            p.add_column(escape(col))
        for axis, pb in result.pointing.items():
            p.add_row(axis, f"{pb.band_hz[0]:.3g}-{pb.band_hz[1]:.3g}", f"{pb.worst_margin_db:+.2f}",
                      f"{pb.worst_margin_hz:.3g}", fmt(pb.rms_rad, ".3e"),
                      "-" if pb.rms_band_hz is None else f"{pb.rms_band_hz[0]:.3g}-{pb.rms_band_hz[1]:.3g}",
                      "✓" if pb.meets_mask else "✗")
        console.print(p)
    for w in result.warnings:
        console.print(f"warning: {w}", style="yellow")


def export_responses(result, directory: str | Path) -> list[Path]:
    """Write ``<loop>.csv`` (designated view) and ``<loop>.raw.csv`` (raw data) with f_hz,re,im."""
    out = []
    d = Path(directory)
    for name, la in result.loops.items():
        for suffix, f, L in ((".csv", la.f_hz, la.L), (".raw.csv", la.raw_f_hz, la.raw_L)):
            if f is None:
                continue
            rows = "\n".join(f"{a:.17e},{b.real:.17e},{b.imag:.17e}" for a, b in zip(f, np.asarray(L), strict=True))
            header = f"# open loop L = C*P of {name} ({la.view if suffix == '.csv' else 'raw'} view)\nf_hz,re,im\n"
            out.append(atomic_write_text(d / f"{name}{suffix}", header + rows + "\n"))
    return out


def run(args) -> int:

    folders = [d for d in (args.export_responses, args.plot) if d]
    if len(folders) == 2 and Path(folders[0]).resolve() == Path(folders[1]).resolve():
        raise OutputError(f"--export-responses and --plot name the same folder {folders[0]}; give two folders")
    for d in folders:
        check_output_folder(d)  # refuse a file or a user's folder before any work
    if args.json and Path(args.json).is_dir():
        raise OutputError(f"--json {args.json}: is a folder; expected a file name")
    spec = load_spec_from_args(args)
    result = analyze(spec, raw=not args.no_raw)
    print_tables(result)
    if args.json:
        write_json(args.json, result.to_dict())
    if args.export_responses:
        with atomic_directory(args.export_responses) as tmp:
            export_responses(result, tmp)
    if args.plot:
        with atomic_directory(args.plot) as tmp:
            write_analysis_figures(result, tmp, spec=spec, fsm_only=fsm_only_budgets(spec))
    return 0 if result.all_goals_met else 1  # a failed goal is a failed result (docs/usage)
