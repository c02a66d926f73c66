"""Provenance of outputs: file digests, UTC time stamps and the record every output file carries."""

from __future__ import annotations

import datetime as _dt
import hashlib
import platform
from importlib import metadata
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from nestdesign._version import __version__

__all__ = ["sha256_of", "now_utc", "package_versions", "provenance_record", "plain"]


def sha256_of(path: str | Path) -> str:
    """Return the hex sha256 digest of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 16), b""):
            h.update(chunk)
    return h.hexdigest()


def now_utc() -> str:
    """The current UTC time as ISO 8601 to the second."""
    return _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat()


def package_versions(packages: tuple[str, ...]) -> dict[str, str | None]:
    """Versions of nestdesign, Python and the named installed distributions (None when absent).

    Parameters
    ----------
    packages : tuple of str
        Distribution names (``"numpy"``, ``"casadi"``, ...).

    Returns
    -------
    dict
        ``{"nestdesign": ..., "python": ..., name: version or None, ...}`` in that order.
    """
    out: dict[str, str | None] = {"nestdesign": __version__, "python": platform.python_version()}
    for name in packages:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def provenance_record(source: Any, settings: Mapping[str, Any], seed: int | None) -> dict[str, Any]:
    """Provenance block shared by fitted outputs."""
    rec: dict[str, Any] = {"tool": "nestdesign", "version": __version__, "date": now_utc()}
    if source is not None:
        rec["source"] = source.to_dict() if hasattr(source, "to_dict") else source
    rec["settings"] = plain(dict(settings))
    if seed is not None:
        rec["seed"] = int(seed)
    return rec


def plain(obj: Any) -> Any:
    """``obj`` with numpy scalars/arrays and complex numbers turned into plain Python (for YAML/JSON)."""
    if isinstance(obj, dict):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return plain(obj.tolist())
    if isinstance(obj, (np.floating,)):
        return float(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, complex):
        return [obj.real, obj.imag]
    return obj
