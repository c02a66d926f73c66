"""Shared plumbing of the readers: the raw input, numeric tables, and recorded row drops.

Readers see a :class:`RawFile` (name, bytes, how to find companion files), never an open file,
so the same code reads files on disk and in-memory variants (the fuzz tests use the latter).
"""

from __future__ import annotations

import hashlib
import re
import stat
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np
from numpy.typing import NDArray

from nestdesign.errors import DataQualityWarning, MeasurementFormatError
from nestdesign.response import Source

__all__ = ["RawFile", "parse_table", "Drops", "parse_freq_hz", "row_ranges", "warn_low_quality", "MAX_BYTES",
           "is_number", "check_header_line", "check_point_count", "MAX_NUMBER_CHARS", "MAX_HEADER_LINE_CHARS"]

#: Refuse anything larger than this: a swept-sine export of a few thousand rows is < 1 MB.
MAX_BYTES = 16 * 1024 * 1024
#: A number field longer than this is refused (a double needs at most ~25 characters).
MAX_NUMBER_CHARS = 64
#: Header lines longer than this are refused (keeps every header scan bounded).
MAX_HEADER_LINE_CHARS = 4096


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
        try:
            st = p.stat()
        except FileNotFoundError:
            raise MeasurementFormatError(f"{path}: file not found") from None
        except OSError as exc:
            raise MeasurementFormatError(f"{path}: cannot be read ({exc.strerror or exc})") from exc
        if stat.S_ISDIR(st.st_mode):
            raise MeasurementFormatError(f"{path}: is a directory, expected a measurement file")
        if not stat.S_ISREG(st.st_mode):  # a FIFO would block, /dev/zero never ends
            kind = ("a FIFO" if stat.S_ISFIFO(st.st_mode) else "a device" if stat.S_ISCHR(st.st_mode)
                    or stat.S_ISBLK(st.st_mode) else "a socket" if stat.S_ISSOCK(st.st_mode) else "special")
            raise MeasurementFormatError(f"{path}: is {kind} file, expected a regular measurement file")
        if st.st_size > MAX_BYTES:
            raise MeasurementFormatError(
                f"{path}: file is {st.st_size} bytes, larger than any swept-sine export "
                f"(at most {MAX_BYTES} bytes accepted)"
            )
        try:
            with open(p, "rb") as fh:
                data = fh.read(MAX_BYTES + 1)  # bounded even if the file grows meanwhile
        except OSError as exc:
            raise MeasurementFormatError(f"{path}: cannot be read ({exc.strerror or exc})") from exc
        if len(data) > MAX_BYTES:
            raise MeasurementFormatError(f"{path}: file grew past {MAX_BYTES} bytes while being read")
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


# unambiguous (each character has one way to match): linear time even on 40,000-digit fields
_NUM_RE = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
_FREQ_RE = re.compile(r"([+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)\s*([a-zA-Zµ]*)")


def is_number(tok: str) -> bool:
    """True for a plain decimal number token of at most :data:`MAX_NUMBER_CHARS` characters."""
    return len(tok) <= MAX_NUMBER_CHARS and _NUM_RE.fullmatch(tok) is not None


def check_header_line(name: str, lineno: int, line: str) -> None:
    """Refuse a header line longer than :data:`MAX_HEADER_LINE_CHARS` (bounded header scans)."""
    if len(line) > MAX_HEADER_LINE_CHARS:
        raise MeasurementFormatError(
            f"{name}: line {lineno}: header line of {len(line)} characters "
            f"(at most {MAX_HEADER_LINE_CHARS} expected)"
        )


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
            if not is_number(tok):
                what = (f"a {len(tok)}-character field (numbers have at most {MAX_NUMBER_CHARS})"
                        if len(tok) > MAX_NUMBER_CHARS else "not a finite number")
                raise MeasurementFormatError(
                    f"{name}: line {lineno}: {tok[:40]!r} is {what}"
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
    t = text.strip()
    if len(t) > MAX_NUMBER_CHARS:
        return None
    m = _FREQ_RE.fullmatch(t)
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


def check_point_count(name: str, stated: int | None, found: int, what: str = "data rows") -> None:
    """Warn (DataQualityWarning) when the header's point count differs from the rows read."""
    if stated is not None and stated != found:
        warnings.warn(
            f"{name}: the header states {stated} frequency points but the file has {found} {what}"
            f" ({'missing' if found < stated else 'extra'} rows: truncated or corrupted file?)",
            DataQualityWarning,
            stacklevel=4,
        )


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
