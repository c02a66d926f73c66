"""Strict JSON output: numpy scalars/arrays, complex numbers and paths serialised, non-finite
floats written as ``null``, files replaced atomically."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from nestdesign.atomic import atomic_write_text

__all__ = ["dumps_json", "write_json"]


def _json_default(o: Any) -> Any:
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
