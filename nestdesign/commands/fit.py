"""``nestdesign fit FILE``: fit a rational + delay plant model to a measured response."""

from __future__ import annotations

import argparse
import io
from dataclasses import replace
from pathlib import Path

from nestdesign.atomic import atomic_write_bytes
from nestdesign.commands._common import figure_format
from nestdesign.errors import FitError
from nestdesign.fit import fit_plant
from nestdesign.fit.weights import SYSTEMATIC_FLOOR
from nestdesign.io import read_response
from nestdesign.report.plots.fit import plot_fit

NAME = "fit"
HELP = "fit a zpk + delay model to a measured frequency response"
DESCRIPTION = (
    "Fit k*prod(s-z)/prod(s-p)*exp(-s*tau) to a measurement (SR785, DTT XML/ASCII, Moku or CSV): order chosen "
    "automatically as the smallest model that reaches the noise floor, delay estimated jointly, "
    "weights from the file's quality figures. Prints poles/zeros in Hz with Q, delay, gain, fit "
    "statistics, the verdict (good / usable with its systematic level / failed) and warnings; "
    "writes the model as plants/NAME.yaml with -o. Exit status 1 when the fit failed (no model "
    "file is written then; the plot is, as a diagnosis)."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE", help="measurement file")
    p.add_argument("--band", nargs=2, type=float, metavar=("FMIN", "FMAX"), default=None,
                   help="fit only this band (Hz)")
    p.add_argument("--order", default="auto", metavar="auto|NZ,NP",
                   help="model order: 'auto' (default) or total zeros,poles e.g. 2,4")
    p.add_argument("--delay", default="auto", metavar="auto|none|SECONDS|LO,HI",
                   help="pure delay: estimate (auto), none, fixed seconds, or bounds LO,HI")
    p.add_argument("--weights", default="auto",
                   choices=["auto", "coherence", "variance", "normalized_variance", "estimated",
                            "uniform"], help="per-point weights (default: from the file)")
    p.add_argument("--floor", type=float, default=SYSTEMATIC_FLOOR, metavar="FRACTION",
                   help="systematic-error floor as a fraction of |H| combined with every sigma "
                        f"(default {SYSTEMATIC_FLOOR:g})")
    p.add_argument("--integrator", action="store_true", help="fix a pole at s = 0")
    p.add_argument("--relative-degree", type=int, default=None, help="force poles - zeros")
    rhp = p.add_mutually_exclusive_group()
    rhp.add_argument("--unstable", dest="stable", action="store_const", const=False,
                     default="auto", help="allow right-half-plane poles (default: only when no "
                     "stable model fits, said in the verdict)")
    rhp.add_argument("--stable", dest="stable", action="store_const", const=True,
                     help="never allow right-half-plane poles")
    p.add_argument("--format", default=None,
                   help="skip sniffing: srmeasure, tfsr785, dtt-xml, dtt-ascii, moku or csv")
    p.add_argument("--channel", default=None, metavar="NUM/DEN|N",
                   help="which response of a multi-response file: DTT XML 'NUM/DEN' channel pair "
                        "(e.g. DARM1_IN1/DARM1_IN2), Moku channel 1 or 2, generic ':<tag>'")
    p.add_argument("--name", default=None, help="model name (default: file stem)")
    p.add_argument("--seed", type=int, default=0, help="recorded in the output")
    p.add_argument("-o", "--output", metavar="NAME.yaml", default=None, help="write the model")
    p.add_argument("--plot", metavar="fit.png", default=None, help="write the fit figure")


def _pair(text: str, what: str, conv):
    parts = [t for t in text.replace(" ", "").split(",") if t]
    if len(parts) != 2:
        raise FitError(f"--{what}: expected two comma-separated values, got {text!r}")
    try:
        return tuple(conv(t) for t in parts)
    except ValueError:
        raise FitError(f"--{what}: expected numbers, got {text!r}") from None


def parse_order(text: str):
    """'auto' or 'NZ,NP'."""
    return "auto" if text == "auto" else _pair(text, "order", int)


def parse_delay(text: str):
    """'auto', 'none', seconds or 'LO,HI'."""
    if text in ("auto", "none"):
        return None if text == "none" else "auto"
    if "," in text:
        return _pair(text, "delay", float)
    try:
        return float(text)
    except ValueError:
        raise FitError(f"--delay: expected auto, none, seconds or LO,HI, got {text!r}") from None


def run(args: argparse.Namespace) -> int:
    figure_format(args.plot)  # refuse a bad figure name before any work
    resp = read_response(args.file, args.format, channel=args.channel)
    name = args.name or Path(resp.source.path if resp.source else args.file).stem
    resp = replace(resp, name=name)
    model = fit_plant(
        resp,
        band_hz=None if args.band is None else tuple(args.band),
        order=parse_order(args.order),
        delay=parse_delay(args.delay),
        weights=args.weights,
        stable=args.stable,
        relative_degree=args.relative_degree,
        fixed_poles=(0.0,) if args.integrator else (),
        floor=args.floor,
        accept_failed=True,
        seed=args.seed,
    )
    print(model)
    failed = model.stats.verdict == "failed"
    st = model.stats
    print(f"  points  {st.n_points}, parameters {st.n_params}, chi2 {st.chi2:.4g} / dof {st.dof}, "
          f"whiteness z {st.whiteness_z:.2f}")
    if args.output and failed:
        print(f"not written: {args.output} (the fit failed; see the verdict)")
    elif args.output:
        print(f"wrote {model.save(args.output)}")
    if args.plot:
        import matplotlib.pyplot as plt  # deferred: import cost


        fig = plot_fit(resp.band(*args.band) if args.band else resp, model)
        buf = io.BytesIO()
        fig.savefig(buf, format=figure_format(args.plot), dpi=110)
        plt.close(fig)
        atomic_write_bytes(args.plot, buf.getvalue())
        print(f"plot: {args.plot}")
    return 1 if failed else 0
