"""Liquid Instruments Moku frequency-response-analyzer CSV exports.

Layout: ``%``-comment header lines (the first names the instrument, e.g. ``% Moku:Lab Frequency
Response Analyzer``; channel settings; acquisition time), the last of them the column header
``% Frequency (Hz), Channel 1 Magnitude (dB), Channel 1 Phase (deg), Channel 2 Magnitude (dB),
Channel 2 Phase (deg)``, then comma-separated rows.  The sweep may run downwards (the Moku
default) or upwards; rows are sorted.  Magnitude units ``dB`` or linear (``VV``, ``V/V``, none),
phase ``deg``, ``rad`` or ``cycles``.  ``channel`` picks 1 or 2 (``"ch2"``, ``"Channel 2"``);
without it the only channel with data is returned, else the channels are listed.
"""

from __future__ import annotations

import re

import numpy as np

from nestdesign.io._raw import RawFile, parse_table
from nestdesign.io.dtt import assemble_response
from nestdesign.response import FrequencyResponse

__all__ = ["sniff_moku", "read_moku"]

_COL = re.compile(r"(?:channel|ch|input|in)\s*(\d)\s*[:\-]?\s*(magnitude|amplitude|phase)"
                  r"\s*(?:\(([^)]*)\)|\[([^\]]*)\])?", re.I)
_PHASE_SCALE = {"deg": np.pi / 180.0, "degrees": np.pi / 180.0, "°": np.pi / 180.0,
                "rad": 1.0, "radians": 1.0, "cycles": 2 * np.pi, "cyc": 2 * np.pi}


def sniff_moku(raw: RawFile) -> bool:
    """A ``%`` comment naming Moku and a frequency-response analyzer in the first lines."""
    if raw.is_binary():
        return False
    head = [ln for ln in raw.text[:4096].splitlines()[:15] if ln.lstrip().startswith("%")]
    text = " ".join(head).lower()
    return "moku" in text and ("frequency response" in text or "bode" in text)


def _header(raw: RawFile) -> tuple[int, list[str]]:
    lines = raw.lines()
    hdr = None
    for i, ln in enumerate(lines):
        s = ln.strip()
        if not s:
            continue
        if not s.startswith("%"):
            break
        if "freq" in s.lower() and "," in s:
            hdr = (i, [c.strip() for c in s.lstrip("%").split(",")])
    if hdr is None:
        raise raw.fail("Moku FRA file without a '% Frequency (Hz), Channel 1 Magnitude ...' "
                       "column header line")
    return hdr


def read_moku(raw: RawFile, *, channel: str | int | None = None) -> FrequencyResponse:
    """Read one channel of a Moku FRA CSV export."""
    hline, cols = _header(raw)
    if not cols or "freq" not in cols[0].lower():
        raise raw.fail(f"line {hline + 1}: first column {cols[0] if cols else ''!r} is not the "
                       "frequency")
    fscale = 1e3 if "khz" in cols[0].lower() else 1e6 if "mhz" in cols[0].lower() else 1.0
    chans: dict[int, dict[str, tuple[int, str]]] = {}
    for j, c in enumerate(cols[1:], start=1):
        m = _COL.search(c)
        if m:
            kind = "phase" if m.group(2).lower() == "phase" else "mag"
            unit = (m.group(3) or m.group(4) or "").strip().lower()
            chans.setdefault(int(m.group(1)), {})[kind] = (j, unit)
    chans = {k: v for k, v in chans.items() if "mag" in v and "phase" in v}
    if not chans:
        raise raw.fail(f"line {hline + 1}: no 'Channel N Magnitude' + 'Channel N Phase' column "
                       f"pair in {cols!r}")
    lines = raw.lines()
    rows = [(i + 1, ln.rstrip().rstrip(",")) for i, ln in enumerate(lines)
            if i > hline and ln.strip() and not ln.lstrip().startswith("%")]
    table = _parse(raw, rows, len(cols))
    has_data = {k: bool(np.any(np.isfinite(table[:, v["mag"][0]])
                               & np.isfinite(table[:, v["phase"][0]]))) for k, v in chans.items()}
    if channel is None:
        live = [k for k, ok in has_data.items() if ok]
        if len(live) != 1:
            raise raw.fail(f"Moku FRA file holds {len(live)} channels with data ({live}); pick one "
                           "with channel 1 or 2 (--channel)")
        ch = live[0]
    else:
        m = re.fullmatch(r"\s*(?:ch(?:annel)?\s*)?(\d)\s*", str(channel), re.I)
        if not m or int(m.group(1)) not in chans:
            raise raw.fail(f"channel {channel!r}: expected one of {sorted(chans)}")
        ch = int(m.group(1))
    (jm, um), (jp, up) = chans[ch]["mag"], chans[ch]["phase"]
    mag, ph = table[:, jm], table[:, jp]
    if up not in _PHASE_SCALE:
        raise raw.fail(f"channel {ch} phase unit {up!r} not understood; expected deg, rad or cycles")
    with np.errstate(all="ignore"):
        amp = 10 ** (mag / 20.0) if "db" in um else mag
        h = amp * np.exp(1j * ph * _PHASE_SCALE[up])
    return assemble_response(raw, table[:, 0] * fscale, h, None, None, {
        "format": "moku-fra", "channel": ch, "columns": cols,
        "instrument": next((ln.lstrip("% ").strip() for ln in lines if ln.strip()), ""),
    })


def _parse(raw: RawFile, rows, ncols: int):
    """Rows to floats; ``nan`` cells (a channel switched off) become NaN, then filtered."""
    clean, nan_mask = [], []
    for n, t in rows:
        cells = [c.strip() for c in t.split(",")]
        nan_mask.append([c.lower() == "nan" for c in cells])
        clean.append((n, ",".join("0" if c.lower() == "nan" else c for c in cells)))
    table = parse_table(clean, raw.name, ncols=ncols, sep=",")
    mask = np.array(nan_mask, dtype=bool)
    if mask.shape == table.shape:
        table[mask] = np.nan
    return table
