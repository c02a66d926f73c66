"""Strict JSON output: numpy scalars/arrays, complex numbers and paths serialised, non-finite
floats written as ``null``, files replaced atomically; and the checked reading of a nestdesign JSON
document (an object, optionally of a given ``schema``)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from nestdesign.atomic import atomic_write_text
from nestdesign.errors import NestDesignError

__all__ = ["dumps_json", "write_json", "read_json_object"]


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


def read_json_object(path: str | Path, what: str, schema: str | None = None) -> dict[str, Any]:
    """Read a JSON file that must hold an object (of ``schema`` when given).

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What the file should be, for the error (``"the output of nestdesign montecarlo"``).
    schema : str, optional
        The required value of its ``schema`` key.

    Returns
    -------
    dict

    Raises
    ------
    NestDesignError
        Naming the file: not JSON, not an object, or another schema.
    """
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise NestDesignError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno}); expected {what}") from None
    if not isinstance(doc, dict):
        raise NestDesignError(f"{path}: found a JSON {type(doc).__name__}, expected an object ({what})")
    if schema is not None and doc.get("schema") != schema:
        raise NestDesignError(f"{path}: schema: found {doc.get('schema')!r}, expected {schema!r} ({what})")
    return doc
