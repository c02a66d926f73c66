"""Helpers shared by CLI commands: spec loading with --set, JSON output, number formatting."""

from __future__ import annotations

import argparse
import math
from typing import Any

from pathlib import Path

from nestdesign.errors import OutputError
from nestdesign.jsonio import dumps_json, write_json  # noqa: F401  (re-exported for the commands)
from nestdesign.spec.load import load_spec


def add_spec_arguments(p: argparse.ArgumentParser) -> None:
    """``SPEC`` positional and repeatable ``--set key.path=value``."""
    p.add_argument("spec", metavar="SPEC", help="YAML spec file")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
                   help="override a spec value (YAML-parsed), may be repeated")


def nonneg_int(text: str) -> int:
    """argparse type: an integer >= 0 (seeds)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected an integer >= 0") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: expected an integer >= 0")
    return v


#: largest count accepted by count options such as ``--starts`` (bounded work)
MAX_COUNT = 1000


def pos_int(text: str) -> int:
    """argparse type: an integer from 1 to :data:`MAX_COUNT` (counts such as ``--starts``)."""
    v = nonneg_int(text)
    if not 1 <= v <= MAX_COUNT:
        raise argparse.ArgumentTypeError(f"{text!r}: expected an integer >= 1 and <= {MAX_COUNT}")
    return v


#: figure file types the --plot options write
FIGURE_TYPES = ("png", "pdf", "svg")


def figure_format(path: str | None, option: str = "--plot") -> str | None:
    """The figure type of an output file name (``.png``, ``.pdf``, ``.svg``); refuses others and folders."""
    if path is None:
        return None
    p = Path(path)
    if p.is_dir():
        raise OutputError(f"{option} {path}: is a folder; expected a figure file name ({', '.join(FIGURE_TYPES)})")
    kind = p.suffix.lstrip(".").lower()
    if kind not in FIGURE_TYPES:
        raise OutputError(f"{option} {path}: expected a file name ending in .png, .pdf or .svg")
    return kind


def load_spec_from_args(args: argparse.Namespace):
    """Load the spec named by ``args.spec`` with ``args.overrides``."""

    return load_spec(args.spec, overrides=args.overrides)


def fmt(x: Any, spec: str = ".4g", unit: str = "") -> str:
    """Format a number (None/inf shown as such)."""
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "NO"
    if isinstance(x, float) and math.isinf(x):
        return "inf"
    return f"{x:{spec}}{unit}"
