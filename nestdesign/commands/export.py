"""``nestdesign export DESIGN.json``: discrete coefficients of every loop, in several formats."""

from __future__ import annotations

import json
import sys

from pathlib import Path

from nestdesign.atomic import atomic_directory, check_output_folder
from nestdesign.commands._common import fmt
from nestdesign.errors import ExportError
from nestdesign.export.coefficients import FORMATS, write_coefficients
from nestdesign.export.fixedpoint import FORMS
from nestdesign.export.formats.foton import FOTON_INPUT_SWITCH, FOTON_OUTPUT_SWITCH
from nestdesign.lti.c2d import METHODS

NAME = "export"
HELP = "discretise a design and write coefficient files (json, csv, C, foton, fixed point)"
DESCRIPTION = (
    "Discretise every compensator of DESIGN.json at its own sample rate and write coefficients.json "
    "plus the requested formats into OUT.  Every file is read back and compared with the design "
    "before it is written; fixed-point limits that are exceeded stop the export (exit 2)."
)


def add_arguments(p) -> None:

    p.add_argument("design", metavar="DESIGN.json", help="design file written by 'nestdesign tune'")
    p.add_argument("-o", "--out", required=True, metavar="OUT", help="output folder")
    p.add_argument("--format", dest="formats", action="append", default=None,
                   metavar="|".join(FORMATS + ("all",)),
                   help="format(s) to write, comma-separated or repeated (default json; json is "
                        "always written; fixed-point options add 'fixed')")
    p.add_argument("--method", choices=METHODS, default=None,
                   help="discretisation method for every loop (default tustin_prewarp at the loop UGF; "
                        "lsq: least-squares fit of the continuous design up to fs/20)")
    p.add_argument("--lsq-f-max-fraction", type=float, default=None, metavar="X",
                   help="lsq: fit band edge as a fraction of Nyquist (default 0.1, i.e. fs/20)")
    p.add_argument("--foton-input", choices=tuple(FOTON_INPUT_SWITCH), default="zero_history",
                   help="foton input switching of the written sections (default zero_history)")
    p.add_argument("--foton-output", choices=tuple(FOTON_OUTPUT_SWITCH), default="ramp",
                   help="foton output switching (default ramp)")
    p.add_argument("--foton-ramp-s", type=float, default=1.0, metavar="T",
                   help="foton output ramp time in seconds (default 1.0)")
    p.add_argument("--foton-timeout-s", type=float, default=0.0, metavar="T",
                   help="foton timeout of the crossing output modes, seconds")
    p.add_argument("--fixed-format", metavar="Qm.n|float32", default=None,
                   help="number format of the fixed tables, e.g. Q2.30 (default), Q2.16, float32")
    p.add_argument("--word-bits", type=int, default=None, metavar="N", help="fixed-point word length")
    p.add_argument("--frac-bits", type=int, default=None, metavar="M", help="fractional bits")
    p.add_argument("--form", choices=FORMS, default="df2t",
                   help="realisation quantised by 'fixed' (biquad = LIGO RCG low-noise form)")
    p.add_argument("--max-dev-db", type=float, default=None, metavar="X",
                   help="fail if a quantised controller deviates by more than X dB")
    p.add_argument("--max-dev-deg", type=float, default=None, metavar="X",
                   help="fail if a quantised controller deviates by more than X degrees")
    p.add_argument("--min-pole-margin", type=float, default=None, metavar="X",
                   help="fail if a quantised pole (other than an integrator) has 1 - |p| < X")


#: a design.json larger than this is not a design (a few kB per loop)
MAX_DESIGN_BYTES = 16 * 1024 * 1024


def check_design_file(path: str) -> None:
    """Refuse, in one line, a DESIGN.json that is not a readable JSON object of bounded size."""
    p = Path(path)
    if not p.is_file():
        raise ExportError(f"{path}: {'not found' if not p.exists() else 'not a regular file'}; "
                          "expected a design.json written by 'nestdesign tune'")
    if p.stat().st_size > MAX_DESIGN_BYTES:
        raise ExportError(f"{path}: {p.stat().st_size} bytes; a design.json is at most {MAX_DESIGN_BYTES} bytes")
    try:
        doc = json.loads(p.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ExportError(f"{path}: not UTF-8 text (byte {exc.start}); expected a design.json") from None
    except (json.JSONDecodeError, RecursionError) as exc:
        raise ExportError(f"{path}: not valid JSON ({getattr(exc, 'msg', 'nested too deeply')})") from None
    if not isinstance(doc, dict):
        raise ExportError(f"{path}: a JSON {type(doc).__name__}, expected an object with schema "
                          "'nestdesign-design'")


def run(args) -> int:

    if (args.word_bits is None) != (args.frac_bits is None):
        raise ExportError("--word-bits and --frac-bits go together")
    if args.fixed_format and args.word_bits is not None:
        raise ExportError("give either --fixed-format or --word-bits/--frac-bits, not both")
    if args.lsq_f_max_fraction is not None and args.method != "lsq":
        raise ExportError("--lsq-f-max-fraction needs --method lsq")
    check_output_folder(args.out)  # refuse a file or a user's folder before any work
    check_design_file(args.design)
    formats = list(args.formats or ["json"])
    fixed_opts = (args.fixed_format, args.word_bits, args.max_dev_db, args.max_dev_deg,
                  args.min_pole_margin)
    if any(v is not None for v in fixed_opts) or args.form != "df2t":
        formats.append("fixed")  # fixed-point options imply the fixed tables
    with atomic_directory(args.out) as tmp:  # replaced as a whole: no stale files of another design
        res = write_coefficients(
            args.design, tmp, formats, method=args.method,
            fixed_format=args.fixed_format, word_bits=args.word_bits, frac_bits=args.frac_bits,
            form=args.form, max_dev_db=args.max_dev_db, max_dev_deg=args.max_dev_deg,
            min_pole_margin=args.min_pole_margin,
            lsq_options=None if args.lsq_f_max_fraction is None else {
                "f_max_fraction": args.lsq_f_max_fraction},
            foton_options={"input_switch": args.foton_input, "output_switch": args.foton_output,
                           "ramp_s": args.foton_ramp_s, "timeout_s": args.foton_timeout_s},
        )
    out_dir = Path(args.out)
    out = sys.stdout
    for name, lc in res.coefficients.loops.items():
        line = (f"{name}: fs {fmt(lc.fs_hz, '.10g')} Hz, {lc.method}"
                + (f" @ {fmt(lc.prewarp_hz, '.5g')} Hz" if lc.prewarp_hz else "")
                + f", {len(lc.sos)} section(s), deviation to fs/20 {fmt(lc.max_dev_db, '.3g')} dB / "
                  f"{fmt(lc.max_dev_deg, '.3g')} deg")
        err = res.foton_rate_error.get(name)
        if err:
            line += f"; foton at {round(lc.fs_hz)} Hz: response error {err:.3g} (integer rate)"
        rep = res.quantisation.get(name)
        if rep is not None:
            line += (f"; {rep.fmt} {rep.form}: {fmt(rep.max_dev_db, '.3g')} dB / "
                     f"{fmt(rep.max_dev_deg, '.3g')} deg, pole margin {fmt(rep.pole_margin, '.3g')}")
        out.write(line + "\n")
    for fm, paths in res.files.items():
        out.write(f"wrote {', '.join(str(out_dir / Path(p).name) for p in paths)} (read back: max rel. diff "
                  f"{res.round_trip.get(fm, 0.0):.1e})\n")
    return 0
