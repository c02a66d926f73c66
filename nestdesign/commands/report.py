"""``nestdesign report DESIGN_OR_OUTDIR -o reports/NAME/``: the self-contained HTML design report."""

from __future__ import annotations

import sys
from pathlib import Path

from nestdesign.report import check_out_dir, collect_inputs, write_report
from nestdesign.report.simulation import attach_simulation
from nestdesign.robust.io import attach_robustness

NAME = "report"
HELP = "write the HTML/JSON/PNG design report of a tuner output folder, design.json or spec"
DESCRIPTION = (
    "Assemble stored results into OUT/index.html (self-contained: figures embedded), OUT/summary.json "
    "and OUT/figures/*.png. SOURCE is the output folder of 'nestdesign tune' (tuned.yaml, design.json, "
    "coefficients.json), its design.json, or a spec YAML (analysis only). Nothing is re-tuned; the "
    "spec found is analysed to draw the figures. OUT is replaced as a whole, only on success."
)


def add_arguments(p) -> None:
    p.add_argument(
        "source",
        metavar="DESIGN_OR_OUTDIR",
        help="tuner output folder, its design.json, or a spec YAML",
    )
    p.add_argument(
        "-o", "--out", metavar="OUT", help="report folder (default: reports/<spec name>)"
    )
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY.PATH=VALUE",
        help="override a spec value (YAML-parsed), may be repeated",
    )
    p.add_argument("--no-raw", action="store_true", help="skip the raw-data view")
    p.add_argument("--montecarlo", metavar="montecarlo.json", default=None,
                   help="add the robustness section of a 'nestdesign montecarlo' result")
    p.add_argument("--simulation", metavar="simulation.json", default=None,
                   help="add the simulation section of a 'nestdesign simulate' result (its figures beside it "
                        "are embedded; with --seeds N the metrics as median and 16-84 %%)")


def run(args) -> int:

    inputs = collect_inputs(args.source, overrides=args.overrides, raw=not args.no_raw)
    attach_robustness(inputs, args.source, args.montecarlo)
    if args.simulation is not None:
        attach_simulation(inputs, args.simulation)
    out = Path(args.out) if args.out else Path("reports") / inputs.spec.name
    check_out_dir(args.source, out)
    result = write_report(inputs, out)
    for note in result.notes:
        sys.stderr.write(f"note: {note}\n")
    print(
        f"report: {result.index_html} ({len(result.figures)} figures), summary: {result.summary_json}"
    )
    return 0
