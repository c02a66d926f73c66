"""``nestdesign fit-matrix F00 F01 F10 F11``: a frequency-flat 2x2 coupling matrix."""

from __future__ import annotations

import argparse

from nestdesign.fit import fit_coupling_matrix
from nestdesign.io import read_response_matrix

NAME = "fit-matrix"
HELP = "estimate a frequency-flat 2x2 coupling matrix from four element measurements"
DESCRIPTION = (
    "Least-squares flat 2x2 matrix (element (i, j) = output i per input j) with 1-sigma, "
    "rotation / gain-mismatch decomposition and the decoupling inverse; warns when the data are "
    "not flat in the band. Files are given in row order: (0,0) (0,1) (1,0) (1,1)."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("files", nargs=4, metavar="FILE", help="elements (0,0) (0,1) (1,0) (1,1)")
    p.add_argument("--band", nargs=2, type=float, metavar=("FMIN", "FMAX"), default=None,
                   help="band in which the coupling is flat (Hz)")
    p.add_argument("--interpolate", action="store_true",
                   help="interpolate elements measured on different grids onto a common one")
    p.add_argument("--name", default="", help="label stored in the output")
    p.add_argument("-o", "--output", metavar="NAME.yaml", default=None, help="write the matrix")


def run(args: argparse.Namespace) -> int:

    keys = [(0, 0), (0, 1), (1, 0), (1, 1)]
    rm = read_response_matrix(dict(zip(keys, args.files, strict=True)), interpolate=args.interpolate)
    cm = fit_coupling_matrix(rm, None if args.band is None else tuple(args.band), name=args.name)
    print(cm)
    if args.output:
        print(f"wrote {cm.save(args.output)}")
    return 0
