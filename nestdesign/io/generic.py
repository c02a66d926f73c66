"""Generic delimited text: a header row that names its columns, ``# key: value`` comments before it.

Layout::

    # averages: 20                 (optional comment lines, ``# key: value``)
    # name: dws_h
    freq_hz,mag_db,phase_deg,coherence
    1.0,-3.01,-45.0,0.998
    ...

The delimiter is taken from the header row: comma, tab or semicolon when one appears there,
otherwise runs of whitespace.  Column names are case-insensitive:

==========================  ==========================================================
name (aliases)              meaning
==========================  ==========================================================
``freq_hz`` (``freq``,      frequency in Hz (required, > 0, strictly increasing or
``frequency``, ``f``,       strictly decreasing -- a decreasing file is reversed)
``f_hz``, ``hz``)
``re`` (``real``),          real and imaginary part
``im`` (``imag``)
``mag_db`` (``db``)         magnitude in dB (20 log10)
``mag`` (``abs``)           linear magnitude
``phase_deg`` (``deg``)     phase in degrees (wrapped or unwrapped)
``phase_rad`` (``rad``)     phase in radians
``coherence`` (``coh``)     magnitude-squared coherence in [0, 1]
``variance``                absolute variance |dh|^2
``normalized_variance``     relative variance; ``normalized_variance_1``, ``_2``... are
                            kept per channel (the sum is used when no total is given)
==========================  ==========================================================

A response needs ``re`` + ``im`` or one magnitude + one phase column.  Other columns are
ignored and listed in ``metadata["ignored_columns"]``.

Several responses in one file: suffix the response (and optionally quality) columns with
``:<tag>`` (``re:h,im:h,re:v,im:v``) and pick one with ``channel="h"``.

Comment keys: ``averages`` (positive integer, used for the fitter's weights), ``name``;
the keys written by :func:`nestdesign.io.write_csv` (schema line,
``source_path`` / ``source_sha256`` -> ``metadata["original_source"]``, ``meta.<key>`` with a
JSON value -> ``metadata[key]``); any other key is kept as a string in ``metadata``.
"""

from __future__ import annotations

import json
import re

import numpy as np

from nestdesign.io._raw import RawFile, check_header_line, parse_table, warn_low_quality
from nestdesign.response import FrequencyResponse

__all__ = ["read_generic", "sniff_generic", "COLUMN_ALIASES"]

COLUMN_ALIASES = {
    "freq_hz": "freq_hz", "freq": "freq_hz", "frequency": "freq_hz", "f": "freq_hz",
    "f_hz": "freq_hz", "hz": "freq_hz", "frequency_hz": "freq_hz",
    "re": "re", "real": "re", "im": "im", "imag": "im",
    "mag_db": "mag_db", "db": "mag_db", "mag": "mag", "abs": "mag",
    "phase_deg": "phase_deg", "deg": "phase_deg", "phase_rad": "phase_rad", "rad": "phase_rad",
    "coherence": "coherence", "coh": "coherence", "variance": "variance",
    "normalized_variance": "normalized_variance",
}
#: Coherence values below this are warned about (legal but suspect).
LOW_COHERENCE = 0.5
_RESPONSE = ("re", "im", "mag_db", "mag", "phase_deg", "phase_rad")
_SCHEMA = "nestdesign-frequency-response"


def _split_header(raw: RawFile) -> tuple[list[str], int, str, list[tuple[int, str]]]:
    """(comment lines before the header, header line number, header text, data rows)."""
    comments: list[str] = []
    header = None
    hno = 0
    rows: list[tuple[int, str]] = []
    for no, line in enumerate(raw.lines(), start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            if header is None:
                check_header_line(raw.name, no, s)
                comments.append(s)
            continue
        if header is None:
            check_header_line(raw.name, no, s)
            header, hno = s, no
        else:
            rows.append((no, s))
    return comments, hno, header or "", rows


def _delimiter(header: str) -> str | None:
    for d in (",", "\t", ";"):
        if d in header:
            return d
    return None


def _names(header: str, sep: str | None) -> list[str]:
    toks = header.split() if sep is None else [t.strip() for t in header.split(sep)]
    if sep is not None and toks and toks[-1] == "":
        toks = toks[:-1]
    return [t.strip().strip('"').strip("'") for t in toks]


def _canonical(name: str) -> tuple[str | None, str]:
    base, _, tag = name.partition(":")
    b = base.strip().lower()
    m = re.fullmatch(r"normalized_variance_(\d+)", b)
    if m:
        return f"nv_{int(m.group(1))}", tag.strip()
    return COLUMN_ALIASES.get(b), tag.strip()


def sniff_generic(raw: RawFile) -> bool:
    """True when the first non-comment line is a header row naming a frequency column."""
    if raw.is_binary():
        return False
    _, _, header, _ = _split_header(raw)
    if not header:
        return False
    names = _names(header, _delimiter(header))
    return any(_canonical(n)[0] == "freq_hz" for n in names)


def _comment_metadata(raw: RawFile, comments: list[str]) -> tuple[dict, int | None, str]:
    meta: dict = {}
    averages = None
    name = ""
    original: dict = {}
    for c in comments:
        key, colon, val = c[1:].partition(":")  # linear time: no backtracking regex
        key, val = key.strip(), val.strip()
        if not colon or not key:
            continue
        k = key.lower()
        if k == "averages":
            if not re.fullmatch(r"\+?\d{1,9}", val) or int(val) < 1:
                raise raw.fail(f"'# averages: {val[:40]}': expected a positive integer")
            averages = int(val)
        elif k == "name":
            name = val
        elif k == _SCHEMA:
            if val.strip() not in ("1",):
                raise raw.fail(f"{_SCHEMA} version {val[:20]!r} is not supported (expected 1)")
        elif k in ("source_path", "source_sha256"):
            original[k[len("source_"):]] = val
        elif k.startswith("meta."):
            try:
                meta[key[5:]] = json.loads(val)
            except ValueError:
                meta[key[5:]] = val
        else:
            meta[key] = val
    if original:
        meta["original_source"] = original
    return meta, averages, name


def read_generic(raw: RawFile, *, channel: str | None = None) -> FrequencyResponse:
    """Read a generic delimited file (see the module docstring for the accepted names)."""
    if raw.is_binary():
        raise raw.fail("binary content (NUL bytes), not a delimited text file")
    comments, hno, header, rows = _split_header(raw)
    if not header:
        raise raw.fail("no header row naming the columns (e.g. 'freq_hz,re,im')")
    sep = _delimiter(header)
    names = _names(header, sep)
    canon = [_canonical(n) for n in names]
    seen: dict[tuple[str, str], int] = {}
    ignored = []
    for i, (c, tag) in enumerate(canon):
        if c is None:
            ignored.append(names[i])
            continue
        if (c, tag) in seen:
            raise raw.fail(f"line {hno}: column {names[i]!r} appears twice in the header")
        seen[(c, tag)] = i
    if ("freq_hz", "") not in seen:
        raise raw.fail(f"line {hno}: header has no frequency column ('freq_hz'); found {names}")
    tags = sorted({t for (c, t) in seen if c in _RESPONSE})
    if channel is None:
        if len(tags) > 1:
            raise raw.fail(f"file holds responses {tags}; choose one with channel=")
        tag = tags[0] if tags else ""
    else:
        if str(channel) not in tags:
            raise raw.fail(f"channel {channel!r} not found; responses in this file: {tags}")
        tag = str(channel)
    table = parse_table(rows, raw.name, ncols=len(names), sep=sep)

    def col(c: str) -> np.ndarray | None:
        i = seen.get((c, tag), seen.get((c, "")))
        return None if i is None else table[:, i]

    h = _complex(raw, col)
    meta, averages, name = _comment_metadata(raw, comments)
    meta.update({"format": "csv", "columns": names, "rows_in_file": int(table.shape[0])})
    if tag:
        meta["channel"] = tag
    if ignored:
        meta["ignored_columns"] = ignored
    f = table[:, seen[("freq_hz", "")]]
    nv_chans = [c for c in (col(f"nv_{k}") for k in range(1, 100)) if c is not None]
    nv = col("normalized_variance")
    if nv is None and nv_chans:
        nv = np.sum(nv_chans, axis=0)
    arrays = dict(coherence=col("coherence"), variance=col("variance"), normalized_variance=nv)
    order = np.arange(f.size)
    if f.size > 1 and np.all(np.diff(f) < 0):
        order = order[::-1]
        meta["sweep_direction"] = "down"
    if arrays["coherence"] is not None:
        warn_low_quality(raw.name, "coherence", arrays["coherence"], f, LOW_COHERENCE)
    return FrequencyResponse(
        f_hz=f[order],
        h=h[order],
        **{k: (None if v is None else v[order]) for k, v in arrays.items()},
        normalized_variance_channels=tuple(c[order] for c in nv_chans),
        averages=averages,
        metadata=meta,
        source=raw.source(),
        name=name,
    )


def _complex(raw: RawFile, col) -> np.ndarray:
    re_, im_ = col("re"), col("im")
    if re_ is not None and im_ is not None:
        return re_ + 1j * im_
    mag_db, mag = col("mag_db"), col("mag")
    ph_deg, ph_rad = col("phase_deg"), col("phase_rad")
    if (mag_db is None) == (mag is None) or (ph_deg is None) == (ph_rad is None):
        raise raw.fail(
            "columns do not define a complex response: need 're' and 'im', or exactly one of "
            "'mag_db'/'mag' and exactly one of 'phase_deg'/'phase_rad'"
        )
    ph = ph_rad if ph_rad is not None else np.deg2rad(ph_deg)
    with np.errstate(over="ignore", invalid="ignore"):
        m = 10.0 ** (mag_db / 20.0) if mag_db is not None else mag
        return m * np.exp(1j * ph)
