"""Reading stored robustness results for the report: ``montecarlo.json`` and a tuner's ``robust.json``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from nestdesign.jsonio import read_json_object

__all__ = ["read_montecarlo", "attach_robustness", "ROBUST_FILE"]

#: the robust tuning summary a tuner output folder holds
ROBUST_FILE = "robust.json"


def read_montecarlo(path: str | Path) -> dict[str, Any]:
    """A ``montecarlo.json`` (schema ``nestdesign-montecarlo``), validated by its schema name."""
    return read_json_object(path, "the output of nestdesign montecarlo", "nestdesign-montecarlo")


def attach_robustness(inputs: Any, source: str | Path, montecarlo: str | Path | None) -> None:
    """Put a Monte-Carlo result and, when the tuner output folder ``source`` has one, its
    ``robust.json`` on a report's inputs."""
    if montecarlo is not None:
        inputs.montecarlo = read_montecarlo(montecarlo)
    folder = Path(source) if Path(source).is_dir() else Path(source).parent
    for f in (folder / ROBUST_FILE, folder / "design" / ROBUST_FILE):
        if f.is_file():
            inputs.robust = read_json_object(f, "a robust tuning summary", "nestdesign-robust-tuning")
            break
