"""LIGO DTT (diaggui) exports: LIGO_LW XML results and the headerless ASCII export.

DTT XML (``<LIGO_LW Name="Diagnostics Test">``)
    The test parameters (``Test``: subtype ``SweptSine`` / ``FFT``, ``Averages``, channels) and
    one ``<LIGO_LW Name="Result[i]" Type="TransferFunction">`` per reference channel A: its
    ``Param`` entries ``Subtype``, ``N`` (points), ``M`` (channels B), ``ChannelA``,
    ``ChannelB[j]``, ``Averages``, ``f0``/``df`` (linear grids) and an ``Array`` whose
    ``Stream`` holds the values (``Encoding="LittleEndian,base64"`` binary, or delimited text).
    Subtypes (diaggui's numbering): 0 = transfer function B/A (Y only, linear grid f0 + k df),
    2 = coherence B/A (Y only), 3 = transfer function B/A as (f, Y) single-precision complex,
    5 = coherence B/A as (f, Y), 6/7 = the same in double precision.  The (f, Y) layouts
    store N frequencies first (as complex numbers with zero imaginary part for the transfer
    function), then the M x N values row by row.  ``Reference[i]`` blocks are stored traces of
    earlier measurements and are ignored.

    ``channel="NUM/DEN"`` returns NUM / DEN (DTT's "B/A" with B = NUM, A = DEN); names match
    exactly, or by their part after the ``IFO:`` prefix, or as a unique case-insensitive
    substring.  Without a channel the pair shown by the first active transfer-function trace
    of the saved plot layout is taken (what the user looked at), else the only non-trivial
    pair; otherwise the available pairs are listed.  The coherence of the same pair and the
    number of averages (Bendat & Piersol weights) come along.  Spectrum results (FFT tests
    without a transfer function) are refused by name.

DTT ASCII export (headerless, whitespace- or comma-separated)
    ``freq re im`` or ``freq mag phase`` (linear magnitude, degrees).  A negative second column
    can only be a real part.  Otherwise both readings are possible and the smoother one (scale-
    free roughness of ``log h`` along the grid, :func:`_roughness`) wins when it is at least
    :data:`ASCII_MARGIN` times smoother; else the file is refused with both roughness values
    named (give ``format="dtt-ascii-reim"`` or ``"dtt-ascii-magdeg"``).  Rows may come in any
    frequency order.
"""

from __future__ import annotations

import base64
import binascii
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from nestdesign.io._raw import Drops, RawFile, parse_table, warn_low_quality
from nestdesign.response import FrequencyResponse

__all__ = [
    "sniff_dtt_xml",
    "read_dtt_xml",
    "sniff_dtt_ascii",
    "read_dtt_ascii",
    "read_dtt_ascii_reim",
    "read_dtt_ascii_magdeg",
    "ASCII_MARGIN",
    "assemble_response",
]

#: How much smoother the chosen reading of a headerless ASCII export must be than any other.
ASCII_MARGIN = 3.0
#: Coherence below which a DataQualityWarning names the points.
LOW_COHERENCE = 0.5

_DTYPES = {"floatcomplex": "c8", "doublecomplex": "c16", "float": "f4", "double": "f8",
           "int": "i4"}
_TF_SUBTYPES = {0: "Y", 3: "fY", 6: "fY"}
_COH_SUBTYPES = {2: "Y", 5: "fY", 7: "fY"}


def sniff_dtt_xml(raw: RawFile) -> bool:
    """True for LIGO_LW XML (what diaggui writes)."""
    head = raw.data[:8192]
    return b"<LIGO_LW" in head


@dataclass
class _Result:
    name: str
    kind: str  # "tf" | "coh"
    channel_a: str
    channels_b: list[str]
    f_hz: NDArray
    values: NDArray  # (M, N)
    averages: int | None


def _params(el: ET.Element) -> dict[str, ET.Element]:
    return {p.get("Name", ""): p for p in el if p.tag in ("Param", "Time")}


def _int(p: ET.Element | None) -> int | None:
    if p is None or p.text is None:
        return None
    try:
        return int(float(p.text.strip()))
    except ValueError:
        return None


def _float(p: ET.Element | None) -> float | None:
    if p is None or p.text is None:
        return None
    try:
        return float(p.text.strip())
    except ValueError:
        return None


def _stream(raw: RawFile, name: str, arr: ET.Element) -> NDArray:
    typ = (arr.get("Type") or "").lower()
    dt = _DTYPES.get(typ)
    if dt is None:
        raise raw.fail(f"{name}: array type {arr.get('Type')!r} not understood; expected one of "
                       f"{sorted(_DTYPES)}")
    st = arr.find("Stream")
    if st is None or st.text is None:
        raise raw.fail(f"{name}: array has no Stream")
    enc = (st.get("Encoding") or "").lower()
    if "base64" in enc:
        try:
            buf = base64.b64decode("".join(st.text.split()), validate=True)
        except (binascii.Error, ValueError):
            raise raw.fail(f"{name}: Stream is not valid base64") from None
        order = ">" if "bigendian" in enc else "<"
        size = np.dtype(dt).itemsize
        if len(buf) % size:
            raise raw.fail(f"{name}: Stream holds {len(buf)} bytes, not a multiple of {size}")
        return np.frombuffer(buf, dtype=np.dtype(order + dt)).astype(
            complex if dt.startswith("c") else float)
    delim = st.get("Delimiter") or ","
    toks = [t for t in re.split(rf"[\s{re.escape(delim)}]+", st.text.strip()) if t]
    try:
        vals = np.array([float(t) for t in toks])
    except ValueError:
        raise raw.fail(f"{name}: Stream text is not numeric") from None
    if dt.startswith("c"):
        if vals.size % 2:
            raise raw.fail(f"{name}: complex Stream has an odd number of values")
        return vals[0::2] + 1j * vals[1::2]
    return vals


def _result(raw: RawFile, el: ET.Element) -> _Result | None:
    name = el.get("Name", "?")
    ps = _params(el)
    sub = _int(ps.get("Subtype"))
    layout = _TF_SUBTYPES.get(sub) if sub is not None else None
    kind = "tf"
    if layout is None:
        layout = _COH_SUBTYPES.get(sub) if sub is not None else None
        kind = "coh"
    if layout is None:
        return None  # "transfer function A" (single-channel response) and unknown subtypes
    n, m = _int(ps.get("N")), _int(ps.get("M"))
    if not n or not m or n < 1 or m < 1:
        raise raw.fail(f"{name}: N={n!r}, M={m!r}; expected positive point and channel counts")
    arr = el.find("Array")
    if arr is None:
        raise raw.fail(f"{name}: no Array element")
    data = _stream(raw, name, arr)
    need = n * m + (n if layout == "fY" else 0)
    if data.size < need:
        raise raw.fail(f"{name}: Stream holds {data.size} values, expected {need} "
                       f"(N={n}, M={m}, layout {layout})")
    if layout == "fY":
        f = np.real(data[:n]).astype(float)
        vals = data[n:need].reshape(m, n)
    else:
        f0, df = _float(ps.get("f0")), _float(ps.get("df"))
        if f0 is None or df is None:
            raise raw.fail(f"{name}: linear-grid result without f0/df")
        f = f0 + df * np.arange(n)
        vals = data[:need].reshape(m, n)
    ch_a = (ps["ChannelA"].text or "").strip() if "ChannelA" in ps else ""
    chans_b = []
    for j in range(m):
        p = ps.get(f"ChannelB[{j}]")
        chans_b.append((p.text or "").strip() if p is not None else "")
    return _Result(name, kind, ch_a, chans_b, f, vals, _int(ps.get("Averages")))


def _match(name: str, choices: list[str]) -> list[str]:
    if name in choices:
        return [name]
    short = [c for c in choices if c.split(":", 1)[-1] == name]
    if short:
        return short
    low = name.lower()
    return [c for c in choices if low in c.lower()]


def _plot_default(root: ET.Element) -> tuple[str, str] | None:
    """(num, den) of the first active transfer-function trace of the saved plots."""
    for el in root.iter("LIGO_LW"):
        if el.get("Type") != "Plot":
            continue
        ps = _params(el)
        gt = ps.get("TracesGraphType")
        if gt is None or "transfer" not in (gt.text or "").lower():
            continue
        for i in range(64):
            act = ps.get(f"TracesActive[{i}]")
            if act is None:
                break
            a, b = ps.get(f"TracesAChannel[{i}]"), ps.get(f"TracesBChannel[{i}]")
            if (act.text or "").strip() != "true" or a is None or b is None:
                continue
            a_n, b_n = (a.text or "").strip(), (b.text or "").strip()
            if a_n and b_n and "(REF" not in a_n and "(REF" not in b_n:
                return b_n, a_n
    return None


def read_dtt_xml(raw: RawFile, *, channel: str | int | None = None) -> FrequencyResponse:
    """Read one transfer function (and its coherence) from a diaggui XML file."""
    try:
        root = ET.fromstring(raw.data)
    except ET.ParseError as exc:
        raise raw.fail(f"not well-formed XML ({exc}); expected a DTT (diaggui) LIGO_LW file") from None
    results = [el for el in root.iter("LIGO_LW") if re.match(r"Result\[\d+\]$", el.get("Name", ""))]
    types = sorted({el.get("Type", "?") for el in results})
    test = next((el for el in root.iter("LIGO_LW") if el.get("Type") == "TestParameter"), None)
    tps = _params(test) if test is not None else {}
    subtype = (tps["Subtype"].text or "").strip() if "Subtype" in tps else "?"
    parsed = [r for el in results if el.get("Type") == "TransferFunction"
              for r in [_result(raw, el)] if r is not None]
    tfs = [r for r in parsed if r.kind == "tf"]
    if not tfs:
        what = ", ".join(types) if types else "no Result blocks"
        raise raw.fail(
            f"DTT XML {'spectrum' if 'Spectrum' in types else 'file'}, not a transfer function: "
            f"test subtype {subtype!r}, results of type {what}; supported: DTT transfer-function "
            "(swept-sine or FFT) results, DTT ASCII, SR785, Moku FRA CSV, generic CSV"
        )
    pairs: dict[tuple[str, str], tuple[_Result, int]] = {}
    for r in tfs:
        for j, b in enumerate(r.channels_b):
            if b and b != r.channel_a:
                pairs.setdefault((b, r.channel_a), (r, j))
    listing = ", ".join(f"{b}/{a}" for b, a in pairs)
    if not pairs:
        raise raw.fail("DTT XML transfer functions hold only trivial pairs (a channel over itself)")
    if channel is None:
        want = _plot_default(root)
        key = want if want in pairs else (next(iter(pairs)) if len(pairs) == 1 else None)
        if key is None:
            raise raw.fail(f"DTT XML holds {len(pairs)} transfer functions: pick one with "
                           f"channel 'NUM/DEN' (--channel), one of {listing}")
    else:
        text = str(channel)
        if text.count("/") != 1:
            raise raw.fail(f"channel {channel!r}: expected 'NUM/DEN' (e.g. IN1/IN2); "
                           f"available: {listing}")
        num_s, den_s = (t.strip() for t in text.split("/"))
        nums = _match(num_s, sorted({b for b, _ in pairs}))
        dens = _match(den_s, sorted({a for _, a in pairs}))
        cands = [(b, a) for b in nums for a in dens if (b, a) in pairs]
        if len(cands) != 1:
            why = "matches no" if not cands else f"is ambiguous among {len(cands)}"
            raise raw.fail(f"channel {channel!r} {why} transfer function; available: {listing}")
        key = cands[0]
    res, j = pairs[key]
    f, h = res.f_hz, res.values[j].astype(complex)
    coh = None
    for r in parsed:
        if r.kind == "coh" and r.channel_a == res.channel_a and key[0] in r.channels_b:
            c = r.values[r.channels_b.index(key[0])].real.astype(float)
            if c.size == f.size:
                coh = c
            break
    avg = res.averages if res.averages else _int(tps.get("Averages"))
    return assemble_response(raw, f, h, coh, avg, {
        "format": "dtt-xml", "test_subtype": subtype, "channel_num": key[0],
        "channel_den": key[1], "result": res.name, "pairs": [f"{b}/{a}" for b, a in pairs],
    })


def assemble_response(raw: RawFile, f, h, coh, avg, meta: dict) -> FrequencyResponse:
    """Drop non-finite / zero / repeated points (listed and warned), sort by frequency, build."""
    drops = Drops(raw.name)
    f = np.asarray(f, float)
    h = np.asarray(h, complex)
    rows = np.arange(1, f.size + 1)
    bad = ~np.isfinite(f) | (f <= 0) | ~np.isfinite(h) | (h == 0)
    if coh is not None:
        coh = np.asarray(coh, float)
        bad |= ~np.isfinite(coh)
    drops.add("non-finite, zero or non-positive-frequency values", rows[bad].tolist())
    keep = ~bad
    f, h, rows = f[keep], h[keep], rows[keep]
    coh = None if coh is None else np.clip(coh[keep], 0.0, 1.0)
    order = np.argsort(f, kind="stable")
    f, h, rows = f[order], h[order], rows[order]
    coh = None if coh is None else coh[order]
    if f.size == 0:
        raise raw.fail("no valid data points")
    dup = np.concatenate([[False], np.diff(f) <= 0])
    drops.add("repeated frequency (first occurrence kept)", rows[dup].tolist())
    f, h = f[~dup], h[~dup]
    coh = None if coh is None else coh[~dup]
    if f.size == 0:
        raise raw.fail("no valid data points")
    drops.warn()
    meta = dict(meta, dropped=drops.records())
    if coh is not None:
        warn_low_quality(raw.name, "coherence", coh, f, LOW_COHERENCE)
    if avg is not None and avg < 1:
        avg = None
    return FrequencyResponse(f, h, coherence=coh, averages=avg, metadata=meta,
                             source=raw.source())


# --------------------------------------------------------------------------- ASCII export

def _ascii_rows(raw: RawFile) -> list[tuple[int, str]]:
    return [(i + 1, ln) for i, ln in enumerate(raw.lines()) if ln.strip()]


def _is_numeric_line(line: str) -> bool:
    toks = [t for t in re.split(r"[\s,;]+", line.strip()) if t]
    if len(toks) != 3:
        return False
    try:
        [float(t) for t in toks]
    except ValueError:
        return False
    return True


#: The SR785's number format (sign, 8 digits, signed 3-digit exponent): a headerless file written
#: this way is an SR785 ``.dat`` whose ``.par`` is missing, not a DTT export.
_SR785_NUMBER = re.compile(r"^[+-]\d\.\d{7}e[+-]\d{3}$")


def sniff_dtt_ascii(raw: RawFile) -> bool:
    """Headerless three-column numeric text (the first five non-blank lines all numeric), not
    written in the SR785's number format."""
    if raw.is_binary():
        return False
    rows = _ascii_rows(raw)[:5]
    if not rows or not all(_is_numeric_line(t) for _, t in rows):
        return False
    return not all(_SR785_NUMBER.match(tok) for tok in rows[0][1].split())


def _table(raw: RawFile) -> NDArray:
    rows = [(n, re.sub(r"[,;]", " ", t)) for n, t in _ascii_rows(raw)]
    return np.asarray(parse_table(rows, raw.name, ncols=3), dtype=float)


def _readings(a: NDArray) -> list[str]:
    """Readings the columns allow: re/im always; |H| + degrees only with a positive magnitude."""
    return ["reim", "magdeg"] if np.all(a[:, 1] > 0) else ["reim"]


def _roughness(h: NDArray) -> float:
    """Scale-free roughness: mean |second difference| / mean |first difference| of log h, summed
    over log-magnitude and phase (a smooth curve gives ~ the grid step, noise ~ 1; the mean, not
    a median, so that the few jumps a wrong reading makes at phase wraps count)."""
    lh = np.log(h)
    d1 = np.diff(lh)
    d1 = d1.real + 1j * np.angle(np.exp(1j * d1.imag))
    d2 = np.diff(d1)
    out = 0.0
    for p1, p2 in ((d1.real, d2.real), (d1.imag, d2.imag)):
        out += float(np.mean(np.abs(p2))) / max(float(np.mean(np.abs(p1))), 1e-300)
    return out


def _read_ascii(raw: RawFile, reading: str | None) -> FrequencyResponse:
    a = _table(raw)
    if a.shape[0] < 1:
        raise raw.fail("no data rows")
    order = np.argsort(a[:, 0], kind="stable")
    cands = _readings(a)
    if reading is None:
        if a.shape[0] < 5:
            raise raw.fail(f"only {a.shape[0]} rows: too few to tell 'freq re im' from "
                           "'freq mag phase'; give format='dtt-ascii-reim' or 'dtt-ascii-magdeg'")
        with np.errstate(all="ignore"):
            rough = {k: _roughness(_unsorted(a[order], k)) for k in cands}
        best = min(rough, key=rough.get)
        others = [v for k, v in rough.items() if k != best]
        if others and not min(others) >= ASCII_MARGIN * rough[best]:
            desc = ", ".join(f"{k} {v:.3g}" for k, v in sorted(rough.items(), key=lambda t: t[1]))
            raise raw.fail(
                "headerless 3-column data: cannot tell 'freq re im' from 'freq mag phase' "
                f"(roughness of log h: {desc}); give format='dtt-ascii-reim' "
                "or 'dtt-ascii-magdeg'")
        reading = best
    elif reading not in cands:
        raise raw.fail(f"columns cannot be read as {reading} (non-positive magnitude or zero)")
    with np.errstate(all="ignore"):
        h = _unsorted(a, reading)
    return assemble_response(raw, a[:, 0], h, None, None,
                             {"format": "dtt-ascii", "columns": reading})


def _unsorted(a: NDArray, reading: str) -> NDArray:
    x, y = a[:, 1], a[:, 2]
    if reading == "reim":
        return x + 1j * y
    if reading == "magdeg":
        return x * np.exp(1j * np.deg2rad(y))
    if reading == "magrad":
        return x * np.exp(1j * y)
    return 10 ** (x / 20.0) * np.exp(1j * np.deg2rad(y))


def read_dtt_ascii(raw: RawFile, *, channel: str | int | None = None) -> FrequencyResponse:
    """Headerless ``freq re im`` / ``freq mag phase``; the reading is decided from the data."""
    _no_channel(raw, channel)
    return _read_ascii(raw, None)


def read_dtt_ascii_reim(raw: RawFile, *, channel: str | int | None = None) -> FrequencyResponse:
    """Headerless ``freq re im``."""
    _no_channel(raw, channel)
    return _read_ascii(raw, "reim")


def read_dtt_ascii_magdeg(raw: RawFile, *, channel: str | int | None = None) -> FrequencyResponse:
    """Headerless ``freq mag phase`` (linear magnitude, degrees)."""
    _no_channel(raw, channel)
    return _read_ascii(raw, "magdeg")


def _no_channel(raw: RawFile, channel) -> None:
    if channel is not None:
        raise raw.fail(f"channel {channel!r}: a DTT ASCII export holds one response")
