"""Reading stored robustness results for the report: ``montecarlo.json`` and a tuner's ``robust.json``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from nestdesign.errors import NestDesignError

__all__ = ["read_montecarlo", "attach_robustness", "ROBUST_FILE"]

#: the robust tuning summary a tuner output folder holds
ROBUST_FILE = "robust.json"


def _read(path: Path, schema: str | None, what: str) -> dict[str, Any]:
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise NestDesignError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno}); expected {what}") from None
    if not isinstance(doc, dict) or (schema is not None and doc.get("schema") != schema):
        found = doc.get("schema") if isinstance(doc, dict) else type(doc).__name__
        raise NestDesignError(f"{path}: schema: found {found!r}, expected {schema!r} ({what})")
    return doc


def read_montecarlo(path: str | Path) -> dict[str, Any]:
    """A ``montecarlo.json`` (schema ``nestdesign-montecarlo``), validated by its schema name."""
    return _read(Path(path), "nestdesign-montecarlo", "the output of nestdesign montecarlo")


def attach_robustness(inputs: Any, source: str | Path, montecarlo: str | Path | None) -> None:
    """Put a Monte-Carlo result and, when the tuner output folder ``source`` has one, its
    ``robust.json`` on a report's inputs."""
    if montecarlo is not None:
        inputs.montecarlo = read_montecarlo(montecarlo)
    folder = Path(source) if Path(source).is_dir() else Path(source).parent
    for f in (folder / ROBUST_FILE, folder / "design" / ROBUST_FILE):
        if f.is_file():
            inputs.robust = _read(f, "nestdesign-robust-tuning", "a robust tuning summary")
            break
