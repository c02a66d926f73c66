"""Helpers shared by CLI commands: spec loading with --set, JSON output, number formatting."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from ..atomic import atomic_write_text


def add_spec_arguments(p: argparse.ArgumentParser) -> None:
    """``SPEC`` positional and repeatable ``--set key.path=value``."""
    p.add_argument("spec", metavar="SPEC", help="YAML spec file")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
                   help="override a spec value (YAML-parsed), may be repeated")


def load_spec_from_args(args: argparse.Namespace):
    """Load the spec named by ``args.spec`` with ``args.overrides``."""
    from ..spec import load_spec

    return load_spec(args.spec, overrides=args.overrides)


def _json_default(o: Any) -> Any:
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, complex):
        return [o.real, o.imag]
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _finite(o: Any) -> Any:
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, dict):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_finite(v) for v in o]
    return o


def dumps_json(doc: Any) -> str:
    """Strict JSON text (non-finite floats become null)."""
    return json.dumps(_finite(json.loads(json.dumps(doc, default=_json_default))), indent=2, allow_nan=False)


def write_json(path: str | Path, doc: Any) -> Path:
    """Write strict JSON atomically."""
    return atomic_write_text(path, dumps_json(doc) + "\n")


def fmt(x: Any, spec: str = ".4g", unit: str = "") -> str:
    """Format a number (None/inf shown as such)."""
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "NO"
    if isinstance(x, float) and math.isinf(x):
        return "inf"
    return f"{x:{spec}}{unit}"
