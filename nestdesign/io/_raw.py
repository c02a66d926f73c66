"""Shared plumbing of the readers: the raw input, numeric tables, and recorded row drops.

Readers see a :class:`RawFile` (name, bytes, how to find companion files), never an open file,
so the same code reads files on disk and in-memory variants (the fuzz tests use the latter).
"""

from __future__ import annotations

import hashlib
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np
from numpy.typing import NDArray

from nestdesign.errors import DataQualityWarning, MeasurementFormatError
from nestdesign.response import Source

__all__ = ["RawFile", "parse_table", "Drops", "parse_freq_hz", "row_ranges", "warn_low_quality", "MAX_BYTES"]

#: Refuse anything larger than this: a swept-sine export holds at most a few thousand rows.
MAX_BYTES = 64 * 1024 * 1024


@dataclass
class RawFile:
    """One input: its name (path), bytes, and a way to find sibling files.

    Parameters
    ----------
    name : str
        Path (or label) used in every message.
    data : bytes
        The file's bytes.
    siblings : mapping of str to bytes, optional
        In-memory companion files keyed by name; when ``None``, siblings are looked up on disk
        next to ``name``.
    """

    name: str
    data: bytes
    siblings: Mapping[str, bytes] | None = None
    _text: str | None = field(default=None, repr=False)

    @classmethod
    def from_path(cls, path: str | Path) -> "RawFile":
        """Read ``path``; a missing file or directory is a :class:`MeasurementFormatError`."""
        p = Path(path)
        if not p.exists():
            raise MeasurementFormatError(f"{path}: file not found")
        if p.is_dir():
            raise MeasurementFormatError(f"{path}: is a directory, expected a measurement file")
        size = p.stat().st_size
        if size > MAX_BYTES:
            raise MeasurementFormatError(
                f"{path}: file is {size} bytes, larger than any swept-sine export "
                f"({MAX_BYTES} bytes accepted)"
            )
        try:
            data = p.read_bytes()
        except OSError as exc:
            raise MeasurementFormatError(f"{path}: cannot be read ({exc.strerror or exc})") from exc
        return cls(str(path), data)

    @property
    def text(self) -> str:
        """The bytes decoded as latin-1 (SR785 headers carry 0xFB for the square-root sign)."""
        if self._text is None:
            self._text = self.data.decode("latin-1")
        return self._text

    def lines(self) -> list[str]:
        """Text lines without line terminators (CR, LF or CRLF)."""
        return self.text.splitlines()

    def is_binary(self) -> bool:
        """True when the bytes cannot be a text export (NUL bytes present)."""
        return b"\x00" in self.data

    def sibling(self, name: str) -> "RawFile | None":
        """The companion file ``name`` (a path next to this one), or ``None`` if absent."""
        if self.siblings is not None:
            data = self.siblings.get(name)
            return None if data is None else RawFile(name, data, self.siblings)
        p = Path(name)
        if not p.is_file():
            return None
        return RawFile.from_path(p)

    def sha256(self) -> str:
        """Hex sha256 of the bytes."""
        return hashlib.sha256(self.data).hexdigest()

    def source(self, *extra: "RawFile") -> Source:
        """Provenance record (path + sha256, companions as extra paths)."""
        return Source(
            path=self.name,
            sha256=self.sha256(),
            extra_paths=tuple(e.name for e in extra),
            extra_sha256=tuple(e.sha256() for e in extra),
        )

    def fail(self, msg: str) -> MeasurementFormatError:
        """Build (not raise) an error whose message starts with this file's name."""
        return MeasurementFormatError(f"{self.name}: {msg}")


_NUM_RE = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")


def parse_table(
    rows: list[tuple[int, str]],
    name: str,
    *,
    ncols: int | tuple[int, ...],
    sep: str | None = None,
) -> NDArray[np.float64]:
    """Parse numeric rows into an ``(n, ncols)`` float array.

    Parameters
    ----------
    rows : list of (line_number, text)
        Data lines, 1-based line numbers for messages.
    name : str
        File name for messages.
    ncols : int or tuple of int
        Accepted column count(s); every row must have the same count.
    sep : str, optional
        Delimiter; ``None`` splits on runs of whitespace.

    Raises
    ------
    MeasurementFormatError
        On a non-numeric, non-finite or missing value, or a row with the wrong column count.
    """
    accepted = (ncols,) if isinstance(ncols, int) else tuple(ncols)
    if not rows:
        raise MeasurementFormatError(f"{name}: no data rows")
    out: list[list[float]] = []
    width = None
    for lineno, text in rows:
        toks = text.split() if sep is None else [t.strip() for t in text.split(sep)]
        if sep is not None and toks and toks[-1] == "":
            toks = toks[:-1]  # tolerate one trailing delimiter
        if width is None:
            if len(toks) not in accepted:
                want = " or ".join(str(a) for a in accepted)
                raise MeasurementFormatError(
                    f"{name}: line {lineno}: expected {want} columns, found {len(toks)}"
                )
            width = len(toks)
        elif len(toks) != width:
            raise MeasurementFormatError(
                f"{name}: line {lineno}: expected {width} columns like the first data row, "
                f"found {len(toks)}"
            )
        vals = []
        for tok in toks:
            if not _NUM_RE.match(tok):
                raise MeasurementFormatError(
                    f"{name}: line {lineno}: {tok[:40]!r} is not a finite number"
                )
            v = float(tok)
            if not np.isfinite(v):
                raise MeasurementFormatError(
                    f"{name}: line {lineno}: {tok[:40]!r} overflows a float (non-finite)"
                )
            vals.append(v)
        out.append(vals)
    return np.array(out, dtype=float)


def row_ranges(rows: list[int]) -> str:
    """'1-97, 101' style summary of sorted 1-based row numbers."""
    parts: list[str] = []
    start = prev = None
    for r in rows:
        if start is None:
            start = prev = r
        elif r == prev + 1:
            prev = r
        else:
            parts.append(f"{start}-{prev}" if prev != start else f"{start}")
            start = prev = r
    if start is not None:
        parts.append(f"{start}-{prev}" if prev != start else f"{start}")
    return ", ".join(parts)


class Drops:
    """Collects dropped data rows (1-based data-row numbers) with their reasons.

    ``records()`` gives the list stored as ``metadata["dropped"]``: one dict per reason with
    ``reason``, ``count`` and ``rows``.  ``warn()`` emits one :class:`DataQualityWarning` per reason.
    """

    def __init__(self, name: str) -> None:
        self.name = name
        self._items: list[dict] = []

    def add(self, reason: str, rows: list[int]) -> None:
        """Record that the data rows ``rows`` (1-based) were dropped for ``reason``."""
        if rows:
            self._items.append({"reason": reason, "count": len(rows), "rows": sorted(rows)})

    def records(self) -> list[dict]:
        """Plain-data form for ``metadata["dropped"]``."""
        return [dict(d) for d in self._items]

    def warn(self) -> None:
        """One warning per reason, naming the count, the rows and why."""
        for d in self._items:
            warnings.warn(
                f"{self.name}: dropped {d['count']} row(s) (data rows {row_ranges(d['rows'])}): "
                f"{d['reason']}",
                DataQualityWarning,
                stacklevel=4,
            )


_FREQ_UNITS = {"uhz": 1e-6, "µhz": 1e-6, "mhz": 1e-3, "hz": 1.0, "khz": 1e3}


def parse_freq_hz(text: str) -> float | None:
    """Parse '102400.000000', '.1Hz', '1kHz', '10 mHz', '2 MHz' to Hz; ``None`` if not a frequency.

    Note the case: ``mHz`` is milli-hertz, ``MHz`` mega-hertz.
    """
    m = re.match(r"^\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*([a-zA-Zµ]*)\s*$", text)
    if not m:
        return None
    value = float(m.group(1))
    unit = m.group(2)
    if unit == "":
        scale = 1.0
    elif unit == "MHz":
        scale = 1e6
    else:
        scale = _FREQ_UNITS.get(unit.lower())
        if scale is None:
            return None
    v = value * scale
    return v if np.isfinite(v) else None


def warn_low_quality(name: str, label: str, values: NDArray, f_hz: NDArray, threshold: float) -> None:
    """Warn (DataQualityWarning) when some points of a 'higher is better' figure fall below ``threshold``.

    The message names how many points, the worst value and where it is.
    """
    v = np.asarray(values, dtype=float)
    low = v < threshold
    if np.any(low):
        k = int(np.argmin(v))
        warnings.warn(
            f"{name}: {int(low.sum())} of {v.size} points have {label} < {threshold:g} "
            f"(lowest {v[k]:.4g} at {float(np.asarray(f_hz)[k]):.6g} Hz)",
            DataQualityWarning,
            stacklevel=4,
        )
