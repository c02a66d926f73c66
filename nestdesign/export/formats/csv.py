"""``coefficients.csv``: one row per section, ``loop,section,fs_hz,method,b0,b1,b2,a0,a1,a2``."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from nestdesign.errors import ExportError
from nestdesign.export.coefficient_set import CoefficientSet

__all__ = ["CSV_SCHEMA", "render_csv", "parse_csv"]

CSV_SCHEMA = "nestdesign-coefficients-csv"


def render_csv(cs: CoefficientSet) -> str:
    """Text of ``coefficients.csv`` (floats in shortest round-trip form)."""
    p = cs.provenance
    lines = [
        f"# {CSV_SCHEMA}: 1",
        f"# nestdesign_version: {p.get('nestdesign_version')}",
        f"# date: {p.get('date')}",
        f"# design_sha256: {p.get('design_sha256')}",
        "# rows [b0 b1 b2 a0 a1 a2] of H(z) = prod (b0 + b1/z + b2/z^2)/(a0 + a1/z + a2/z^2); "
        "controller alone (no delay, no hold)",
        "loop,section,fs_hz,method,b0,b1,b2,a0,a1,a2",
    ]
    for name, lc in cs.loops.items():
        for i, row in enumerate(lc.sos):
            cells = [name, str(i), repr(lc.fs_hz), lc.method] + [repr(float(v)) for v in row]
            lines.append(",".join(cells))
    return "\n".join(lines) + "\n"


def parse_csv(text: str, source: str = "<coefficients.csv>") -> dict[str, tuple[float, NDArray]]:
    """Read ``coefficients.csv`` text: loop -> (fs_hz, sos)."""
    rows: dict[str, list] = {}
    fs: dict[str, float] = {}
    header_seen = False
    for ln, line in enumerate(text.splitlines(), 1):
        if not line.strip() or line.startswith("#"):
            continue
        cells = line.split(",")
        if not header_seen:
            if cells[:4] != ["loop", "section", "fs_hz", "method"] or len(cells) != 10:
                raise ExportError(f"{source}:{ln}: expected the header loop,section,fs_hz,method,b0..a2")
            header_seen = True
            continue
        if len(cells) != 10:
            raise ExportError(f"{source}:{ln}: expected 10 fields, got {len(cells)}")
        try:
            idx, f, vals = int(cells[1]), float(cells[2]), [float(c) for c in cells[4:]]
        except ValueError:
            raise ExportError(f"{source}:{ln}: expected numbers in section, fs_hz and b0..a2") from None
        name = cells[0]
        if idx != len(rows.setdefault(name, [])):
            raise ExportError(f"{source}:{ln}: section {idx} of {name} out of order")
        rows[name].append(vals)
        fs[name] = f
    if not rows:
        raise ExportError(f"{source}: no coefficient rows")
    return {n: (fs[n], np.array(r)) for n, r in rows.items()}
