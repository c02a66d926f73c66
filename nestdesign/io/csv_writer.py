"""The plain CSV of a :class:`~nestdesign.response.FrequencyResponse` (layout in
:mod:`nestdesign.response`), read back by the generic reader."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from nestdesign.atomic import atomic_write_text
from nestdesign.response import CSV_SCHEMA, CSV_SCHEMA_VERSION, FrequencyResponse

__all__ = ["write_csv"]


def write_csv(resp: FrequencyResponse, path: str | Path) -> Path:
    """Write ``resp`` as the documented plain CSV, atomically.

    Parameters
    ----------
    resp : FrequencyResponse
        The response to write (quality columns, averages, source and metadata included).
    path : str or Path
        Output file; replaced as a whole.

    Returns
    -------
    Path
        ``path``.  :func:`nestdesign.io.read_response` reads it back exactly.
    """
    path = Path(path)
    cols = [("freq_hz", resp.f_hz), ("re", resp.h.real), ("im", resp.h.imag)]
    if resp.coherence is not None:
        cols.append(("coherence", resp.coherence))
    if resp.variance is not None:
        cols.append(("variance", resp.variance))
    if resp.normalized_variance is not None:
        cols.append(("normalized_variance", resp.normalized_variance))
    for k, c in enumerate(resp.normalized_variance_channels, start=1):
        cols.append((f"normalized_variance_{k}", c))
    lines = [f"# {CSV_SCHEMA}: {CSV_SCHEMA_VERSION}"]
    if resp.name:
        lines.append(f"# name: {resp.name}")
    if resp.averages is not None:
        lines.append(f"# averages: {resp.averages}")
    if resp.source is not None:
        lines.append(f"# source_path: {resp.source.path}")
        lines.append(f"# source_sha256: {resp.source.sha256}")
    for key, value in resp.metadata.items():
        lines.append(f"# meta.{key}: {json.dumps(value, default=str)}")
    lines.append(",".join(c[0] for c in cols))
    data = np.column_stack([c[1] for c in cols])
    lines.extend(",".join(f"{v:.17e}" for v in row) for row in data)

    atomic_write_text(path, "\n".join(lines) + "\n")
    return path
