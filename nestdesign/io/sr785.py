"""Stanford Research SR785 swept-sine exports: the "SRmeasure" single file and the "TFSR785" pair.

SRmeasure (``# SR785 Measurement`` header, one file)
    ``#`` header lines (setup, ``Measurement Group`` / ``Measurements`` / ``View`` / ``Unit``,
    inputs, source; a blank line may sit inside the header), then ``freq disp0 disp1`` rows.
    The two data columns follow the display Views and Units: ``Log Magnitude`` / ``Linear
    Magnitude`` / ``Magnitude Squared`` (dB when the unit says dB, else linear), ``Real Part``,
    ``Imaginary Part``, ``Phase`` / ``Unwrapped Phase`` (deg or rad per the unit).  Displays with
    different frequency axes are stacked after ``# Channel 2 Data``; they are merged when the two
    axes agree.

TFSR785 (``NAME.dat`` + ``NAME.par``, or ``NAME.txt`` + ``NAME_param.txt``)
    The data file has no header: 3 columns (freq, dB, deg) or 5 (plus the Normalized Variance of
    channel 1 and 2).  The ``.par`` holds the setup.  A ``#Column format = [...]`` line wins over
    the View/Unit lines, which describe the display state left after the download, not the
    columns.  The pair can be read from either file; the response's ``source.path`` is always
    the data file.

Quality and averages
    Swept sine records no coherence.  The TFSR785 Normalized-Variance columns are kept verbatim
    per channel in ``normalized_variance_channels``.  They are **not** copied into
    ``normalized_variance`` (a relative variance, sigma = sqrt(nv)): the SR785 manual (Display
    Setup menu, "Measurement (Swept Sine)", p. 4-34) defines the figure as a signal-to-noise
    indicator -- "values near 1 indicate that the final signal to noise ratio is high, while
    values near zero indicate that the final signal to noise ratio is poor" -- and the real
    MCin2 file shows 0.9999 on a clean flat response.  Summing the channels into a relative
    variance would give every point a 141 % error.  ``metadata["normalized_variance_meaning"]``
    says so.  ``averages`` is taken from ``Integration cycles`` (the
    number of excitation cycles integrated per point) -- an acceptable stand-in for the number
    of averages of a swept-sine point, not an FFT average count.

Cleaning (every drop warns with a :class:`~nestdesign.errors.DataQualityWarning` and is listed in
``metadata["dropped"]`` as ``{"reason", "count", "rows"}`` with 1-based data-row numbers)
    * the N+1 "wrap" row: a last row one step past the stop frequency whose data copy row 1;
    * sentinel rows: ``-2.5252232e+007`` dB (any magnitude below -1e6 dB), bins never measured;
    * held bins: runs of ``HELD_MIN_RUN`` or more consecutive rows whose response values are
      bit-identical (a real measurement at 8 significant digits never repeats); the whole run
      is dropped because none of its rows can be told to be the genuine one.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from nestdesign.io._raw import Drops, RawFile, parse_freq_hz, parse_table, warn_low_quality
from nestdesign.response import FrequencyResponse

__all__ = [
    "read_srmeasure",
    "read_tfsr785",
    "sniff_srmeasure",
    "sniff_tfsr785",
    "pair_names",
    "is_sr785_par",
    "format_sr785_number",
    "format_srmeasure",
    "SENTINEL_DB",
    "HELD_MIN_RUN",
]

#: The value the SR785 writes for bins it never measured.
SENTINEL_DB = -2.5252232e7
#: Magnitudes below this many dB are treated as sentinels.
SENTINEL_THRESHOLD_DB = -1e6
#: What the SR785 swept-sine Normalized Variance columns are (recorded in the metadata).
NV_MEANING = (
    "SR785 swept-sine Normalized Variance per channel: a signal-to-noise indicator, near 1 = high "
    "SNR, near 0 = poor (SR785 manual p. 4-34); not a relative variance"
)
#: Normalized-variance values below this (poor SNR per the SR785 manual) are warned about.
LOW_NV = 0.5
#: Minimum run length of bit-identical consecutive rows treated as held bins.
HELD_MIN_RUN = 3

_MAG_KINDS = ("mag_db", "mag", "mag_sq", "mag_sq_db")
_PHASE_KINDS = ("phase_deg", "phase_rad")


# ---------------------------------------------------------------------------------- header
def _fields(lines: Sequence[str]) -> dict[str, str]:
    """``key: value`` / ``key = value`` header fields (leading ``#`` stripped); first one wins."""
    out: dict[str, str] = {}
    for line in lines:
        s = line.lstrip("#").strip()
        m = re.match(r"^([^:=]+?)\s*[:=]\s?(.*)$", s)
        if m and m.group(1) not in out:
            out[m.group(1).strip()] = m.group(2).strip().replace("\u00fb", "\u221a")
    return out


def _quoted(value: str | None) -> list[str]:
    return [] if value is None else re.findall(r'"([^"]*)"', value)


def _kind(view: str, unit: str) -> str | None:
    v = view.strip().lower()
    u = unit.strip().lower()
    if v in ("log magnitude", "linear magnitude"):
        return "mag_db" if "db" in u else "mag"
    if v == "magnitude squared":
        return "mag_sq_db" if "db" in u else "mag_sq"
    if v == "real part":
        return "re"
    if v in ("imaginary part", "imag part"):
        return "im"
    if v in ("phase", "unwrapped phase"):
        return "phase_rad" if "rad" in u else "phase_deg"
    return None


def _unit_kind(unit: str) -> str | None:
    """Column kind from a unit alone (the SRmeasure ``# [Freq(Hz) Display 0(dB) ...]`` line)."""
    u = unit.strip().lower()
    if u == "db":
        return "mag_db"
    if u in ("deg", "degrees", "\u00b0"):
        return "phase_deg"
    if u in ("rad", "radians"):
        return "phase_rad"
    return None


@dataclass
class _Setup:
    """What the header says about the sweep."""

    start_hz: float | None = None
    stop_hz: float | None = None
    points: int | None = None
    averages: int | None = None


def _setup(fields: dict[str, str]) -> _Setup:
    st = _Setup()
    for key, val in fields.items():
        k = key.lower()
        if k.startswith("start frequency"):
            st.start_hz = _freq_with_key_unit(key, val)
        elif k.startswith("stop frequency"):
            st.stop_hz = _freq_with_key_unit(key, val)
        elif k.startswith("number of frequency points"):
            st.points = _positive_int(val)
        elif k.startswith("integration cycles"):
            st.averages = _positive_int(val)
    return st


def _freq_with_key_unit(key: str, val: str) -> float | None:
    m = re.search(r"\(([^)]*)\)", key)
    if m and not re.search(r"[a-zA-Z]", val):
        return parse_freq_hz(val + m.group(1))
    return parse_freq_hz(val)


def _positive_int(val: str) -> int | None:
    m = re.match(r"^\s*\+?(\d{1,9})(?:\.0*)?\b", val)
    if not m:
        return None
    n = int(m.group(1))
    return n if n >= 1 else None


def _check_group(raw: RawFile, fields: dict[str, str], where: str) -> None:
    """Refuse anything but a swept-sine frequency response, naming what was found."""
    groups = _quoted(fields.get("Measurement Group"))
    meas = _quoted(fields.get("Measurements"))
    units = _quoted(fields.get("Unit"))
    if groups and any(g.strip().lower() != "swept sine" for g in groups):
        found = " ".join(f'"{g}"' for g in groups)
        kind = (
            "a spectrum measurement, not a transfer function"
            if any(g.strip().upper() == "FFT" for g in groups)
            else "not a swept-sine measurement"
        )
        raise raw.fail(
            f"SR785 Measurement Group {found} in {where} (measurements "
            f"{', '.join(meas) or '?'}; units {', '.join(u.strip() or '-' for u in units) or '?'}): "
            f"{kind}; only swept-sine frequency responses are supported"
        )


# ---------------------------------------------------------------------------------- data
def _response(
    raw: RawFile,
    table: NDArray[np.float64],
    kinds: list[str],
    setup: _Setup,
    metadata: dict,
    extra: Sequence[RawFile] = (),
) -> FrequencyResponse:
    """Clean the rows, build h from the column kinds, attach quality, metadata and source."""
    drops = Drops(raw.name)
    n = table.shape[0]
    f = table[:, 0]
    resp_cols = [i for i, k in enumerate(kinds) if k in _MAG_KINDS + _PHASE_KINDS + ("re", "im")]
    data_cols = list(range(1, table.shape[1]))
    keep = np.ones(n, dtype=bool)

    # 1. the N+1 wrap row
    if n >= 3 and np.array_equal(table[-1, data_cols], table[0, data_cols]) and f[-1] > f[-2]:
        _drop_wrap(f, setup, keep, drops)

    # 2. sentinels (never-measured bins)
    sent = np.zeros(n, dtype=bool)
    for i, k in enumerate(kinds):
        if k in ("mag_db", "mag_sq_db"):
            sent |= table[:, i] < SENTINEL_THRESHOLD_DB
        elif i > 0:
            sent |= table[:, i] == SENTINEL_DB
    sent &= keep
    keep &= ~sent
    drops.add(f"sentinel {format_sr785_number(SENTINEL_DB)} dB rows (bins never measured)",
              [int(i) + 1 for i in np.flatnonzero(sent)])
    # 3. held bins: runs of identical response values among the kept rows
    idx = np.flatnonzero(keep)
    held: list[int] = []
    start = 0
    for j in range(1, idx.size + 1):
        if j < idx.size and np.array_equal(table[idx[j], resp_cols], table[idx[start], resp_cols]):
            continue
        if j - start >= HELD_MIN_RUN:
            held.extend(int(i) for i in idx[start:j])
        start = j
    if held:
        keep[held] = False
        drops.add(
            f"held bins: runs of >= {HELD_MIN_RUN} consecutive rows with bit-identical values "
            "(not measured)",
            [i + 1 for i in held],
        )
    if not keep.any():
        raise raw.fail(f"no measured rows left after dropping {n} unusable row(s)")
    t = table[keep]
    metadata["dropped"] = drops.records()
    metadata["rows_in_file"] = int(n)
    if t.shape[0] > 1 and np.all(np.diff(t[:, 0]) < 0):
        t = t[::-1]
        metadata["sweep_direction"] = "down"
    h = _complex(raw, t, kinds)
    nv = [t[:, i] for i, k in enumerate(kinds) if k == "nv"]
    if nv:
        metadata["normalized_variance_meaning"] = NV_MEANING
    drops.warn()
    for k, c in enumerate(nv, start=1):
        warn_low_quality(raw.name, f"SR785 normalized variance ch{k} (SNR indicator)", c, t[:, 0], LOW_NV)
    return FrequencyResponse(
        f_hz=t[:, 0],
        h=h,
        normalized_variance_channels=tuple(nv),
        averages=setup.averages,
        metadata=metadata,
        source=raw.source(*extra),
    )


def _drop_wrap(f: NDArray[np.float64], setup: _Setup, keep: NDArray[np.bool_], drops: Drops) -> None:
    """Drop the last row when it lies one sweep step past the stop (its data already match row 1)."""
    n = f.size
    with np.errstate(all="ignore"):
        past_stop = setup.stop_hz is not None and f[-1] > setup.stop_hz * (1 + 1e-6)
        extra_row = setup.points is not None and n == setup.points + 1
        d1, d2 = f[-1] - f[-2], f[-2] - f[-3]
        lin_step = d2 > 0 and abs(d1 - d2) <= 1e-4 * d2
        log_step = False
        if f[-3] > 0 and d2 > 0:
            l1, l2 = np.log(f[-1] / f[-2]), np.log(f[-2] / f[-3])
            log_step = bool(abs(l1 - l2) <= 0.01 * l2)
    no_header = setup.stop_hz is None and setup.points is None
    if past_stop or extra_row or (no_header and (log_step or lin_step)):
        keep[-1] = False
        drops.add("wrap row: one frequency step past the stop frequency, data copied from row 1", [n])


def _complex(raw: RawFile, t: NDArray[np.float64], kinds: list[str]) -> NDArray[np.complex128]:
    col = {k: t[:, i] for i, k in enumerate(kinds)}
    with np.errstate(over="ignore", invalid="ignore"):
        if "re" in col and "im" in col:
            return col["re"] + 1j * col["im"]
        if "mag_db" in col:
            mag = 10.0 ** (col["mag_db"] / 20.0)
        elif "mag_sq_db" in col:
            mag = 10.0 ** (col["mag_sq_db"] / 20.0)
        elif "mag_sq" in col:
            if np.any(col["mag_sq"] < 0):
                raise raw.fail("negative value in a Magnitude Squared column")
            mag = np.sqrt(col["mag_sq"])
        else:
            mag = col["mag"]
        ph = col["phase_rad"] if "phase_rad" in col else np.deg2rad(col["phase_deg"])
        return mag * np.exp(1j * ph)


def _check_pair(raw: RawFile, kinds: list[str], views: list[str]) -> None:
    got = set(kinds)
    mags = got & set(_MAG_KINDS)
    phases = got & set(_PHASE_KINDS)
    ok = ({"re", "im"} <= got) or (len(mags) == 1 and len(phases) == 1)
    if not ok or len(set(k for k in kinds if k not in ("freq", "nv"))) != 2:
        shown = ", ".join(f'"{v}"' for v in views) or ", ".join(kinds[1:])
        raise raw.fail(
            f"data columns ({shown}) do not form a complex response; expected magnitude + phase "
            "or real + imaginary part"
        )


# ---------------------------------------------------------------------------------- SRmeasure
def sniff_srmeasure(raw: RawFile) -> bool:
    """True for the SRmeasure layout (first non-blank line starts ``# SR785 Measurement``)."""
    for line in raw.text[:4096].splitlines():
        if line.strip():
            return line.strip().lstrip("#").strip().startswith("SR785 Measurement")
    return False


def read_srmeasure(raw: RawFile, *, channel: object = None) -> FrequencyResponse:
    """Read an SRmeasure single-file export (see the module docstring)."""
    if channel is not None:
        raise raw.fail(f"an SRmeasure file holds one response; channel={channel!r} does not apply")
    if raw.is_binary():
        raise raw.fail("binary content (NUL bytes), not an SR785 text export")
    lines = raw.lines()
    header: list[str] = []
    blocks: list[list[tuple[int, str]]] = [[]]
    in_data = False
    for no, line in enumerate(lines, start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            if in_data and re.match(r"^#\s*Channel\s*2\s*Data", s, re.I):
                blocks.append([])
            elif not in_data:
                header.append(s)
            continue
        in_data = True
        blocks[-1].append((no, s))
    fields = _fields(header)
    _check_group(raw, fields, "the header")
    meas = _quoted(fields.get("Measurements"))
    bad = [m for m in meas if m.strip().lower() != "frequency response"]
    if bad:
        raise raw.fail(
            f"SR785 measurements {', '.join(repr(m) for m in meas)}: only \"Frequency Response\" "
            "displays can be read as a transfer function"
        )
    views = _quoted(fields.get("View"))
    units = _quoted(fields.get("Unit"))
    col_units = []
    for line in header:
        m = re.match(r"^#\s*\[\s*Freq", line)
        if m:
            col_units = re.findall(r"Display\s*\d\s*\(([^)]*)\)", line)
    kinds = _display_kinds(raw, views, units, col_units)
    if len(blocks) == 2:
        table = _merge_stacked(raw, blocks)
    else:
        table = parse_table(blocks[0], raw.name, ncols=3)
    _check_pair(raw, kinds, views)
    setup = _setup(fields)
    metadata = {
        "format": "sr785-srmeasure",
        "header": fields,
        "columns": kinds,
        "views": views,
        "units": [u.replace("\u00fb", "\u221a") for u in units],
        "points_in_header": setup.points,
        "start_hz": setup.start_hz,
        "stop_hz": setup.stop_hz,
    }
    return _response(raw, table, kinds, setup, metadata)


def _display_kinds(raw: RawFile, views: list[str], units: list[str], col_units: list[str]) -> list[str]:
    kinds = ["freq"]
    for d in range(2):
        k = None
        if d < len(views):
            k = _kind(views[d], units[d] if d < len(units) else (col_units[d] if d < len(col_units) else ""))
            if k is None:
                raise raw.fail(
                    f'SR785 display {d} view "{views[d]}" cannot be read as part of a complex '
                    "response (expected a magnitude, phase, real or imaginary view)"
                )
        elif d < len(col_units):
            k = _unit_kind(col_units[d])
        if k is None:
            raise raw.fail(
                f"cannot tell what display {d} holds: no View line and no unit in the "
                "'# [Freq(Hz) Display 0(..) Display 1(..)]' line"
            )
        kinds.append(k)
    return kinds


def _merge_stacked(raw: RawFile, blocks: list[list[tuple[int, str]]]) -> NDArray[np.float64]:
    a = parse_table(blocks[0], raw.name, ncols=2)
    b = parse_table(blocks[1], raw.name, ncols=2)
    if a.shape != b.shape or not np.array_equal(a[:, 0], b[:, 0]):
        raise raw.fail(
            f"the two displays were stacked with different frequency axes ({a.shape[0]} and "
            f"{b.shape[0]} points); they cannot be combined into one response"
        )
    return np.column_stack([a[:, 0], a[:, 1], b[:, 1]])


# ---------------------------------------------------------------------------------- TFSR785
def pair_names(name: str) -> tuple[str, str] | None:
    """(data file, parameter file) names of a TFSR785 pair that ``name`` belongs to, or ``None``."""
    low = name.lower()
    if low.endswith("_param.txt"):
        return name[: -len("_param.txt")] + ".txt", name
    if low.endswith(".par"):
        return name[:-4] + (".DAT" if name.endswith(".PAR") else ".dat"), name
    if low.endswith(".dat"):
        return name, name[:-4] + (".PAR" if name.endswith(".DAT") else ".par")
    if low.endswith(".txt"):
        return name, name[:-4] + "_param.txt"
    return None


def is_sr785_par(raw: RawFile) -> bool:
    head = "\n".join(raw.text[:2048].splitlines()[:6])
    return "#SR785 parameter file" in head or "#SR785 Transfer function measurement" in head


def sniff_tfsr785(raw: RawFile) -> bool:
    """True when ``raw`` is the data or parameter file of a TFSR785 pair (the ``.par`` decides)."""
    names = pair_names(raw.name)
    if names is None:
        return False
    if raw.name == names[1]:
        return is_sr785_par(raw)
    par = raw.sibling(names[1])
    return par is not None and is_sr785_par(par)


_COLUMN_TOKENS = {
    "freq": "freq",
    "mag(db)": "mag_db",
    "mag": "mag",
    "phase(deg)": "phase_deg",
    "phase(rad)": "phase_rad",
    "real": "re",
    "imag": "im",
    "normvar1": "nv",
    "normvar2": "nv",
}


def read_tfsr785(raw: RawFile, *, channel: object = None) -> FrequencyResponse:
    """Read a TFSR785 ``.dat`` + ``.par`` pair from either file (see the module docstring)."""
    if channel is not None:
        raise raw.fail(f"a TFSR785 pair holds one response; channel={channel!r} does not apply")
    names = pair_names(raw.name)
    if names is None:
        raise raw.fail("not a TFSR785 file name (expected NAME.dat/NAME.par or NAME.txt/NAME_param.txt)")
    if raw.name == names[1]:
        par, dat = raw, raw.sibling(names[0])
        if dat is None:
            raise raw.fail(f"SR785 parameter file without its data file {names[0]}")
    else:
        dat, par = raw, raw.sibling(names[1])
        if par is None:
            raise raw.fail(f"no parameter file {names[1]} beside this headerless data file")
    for r in (dat, par):
        if r.is_binary():
            raise r.fail("binary content (NUL bytes), not an SR785 text export")
    fields = _fields(par.lines())
    _check_group(par, fields, par.name)
    rows = [
        (no, s)
        for no, s in ((i, ln.strip()) for i, ln in enumerate(dat.lines(), start=1))
        if s and not s.startswith("#")
    ]
    table = parse_table(rows, dat.name, ncols=(3, 5))
    kinds, assumed = _tf_kinds(par, fields, table.shape[1])
    _check_pair(dat, kinds, [])
    setup = _setup(fields)
    metadata = {
        "format": "sr785-tfsr785",
        "header": fields,
        "parameter_file": par.name,
        "columns": kinds,
        "columns_from": assumed,
        "points_in_header": setup.points,
        "start_hz": setup.start_hz,
        "stop_hz": setup.stop_hz,
    }
    return _response(dat, table, kinds, setup, metadata, extra=(par,))


def _tf_kinds(par: RawFile, fields: dict[str, str], ncols: int) -> tuple[list[str], str]:
    fmt = None
    for key, val in fields.items():
        if key.lower().startswith("column format"):
            fmt = val
            break
    if fmt is not None:
        toks = re.findall(r"[^\s\[\]]+", fmt)
        kinds = []
        for t in toks:
            k = _COLUMN_TOKENS.get(t.lower())
            if k is None:
                raise par.fail(f"unknown column {t!r} in the '#Column format' line")
            kinds.append(k)
        if len(kinds) != ncols or kinds[0] != "freq":
            raise par.fail(
                f"'#Column format' names {len(kinds)} columns ({' '.join(toks)}) but the data "
                f"file has {ncols}"
            )
        return kinds, "column format line"
    views = _quoted(fields.get("View"))
    units = _quoted(fields.get("Unit"))
    meas = _quoted(fields.get("Measurements"))
    kinds = ["freq"]
    if len(views) >= 2 and all(m.strip().lower() == "frequency response" for m in meas or ["?"]):
        for d in range(2):
            k = _kind(views[d], units[d] if d < len(units) else "")
            if k is None:
                raise par.fail(f'display {d} view "{views[d]}" is not part of a complex response')
            kinds.append(k)
        source = "view/unit lines"
    else:
        kinds += ["mag_db", "phase_deg"]  # TFSR785 downloads dB and degrees
        source = "TFSR785 default (freq, dB, deg)"
    kinds += ["nv"] * (ncols - 3)
    return kinds, source


# ---------------------------------------------------------------------------------- writer
def format_sr785_number(x: float) -> str:
    """Format like the instrument: sign, 8 significant digits, signed 3-digit exponent.

    >>> format_sr785_number(10.0)
    '+1.0000000e+001'
    """
    mant, exp = f"{float(x):+.7e}".split("e")
    e = int(exp)
    return f"{mant}e{'-' if e < 0 else '+'}{abs(e):03d}"


def format_srmeasure(
    f_hz: Sequence[float],
    h: Sequence[complex],
    *,
    integration_cycles: int = 10,
    settling_cycles: int = 15,
    excitation_mv: float = 10.0,
    timestamp: str = "Jan 01 2026 - 00:00:00",
    comments: Sequence[str] = (),
) -> str:
    """Text of an SRmeasure-style file (log sweep, dB + deg displays) for ``h`` on ``f_hz``.

    ``comments`` are extra ``#`` lines placed after the first header line (e.g. a SYNTHETIC
    notice).  Encode the result as latin-1 (the unit line uses the instrument's 0xFB for the
    square-root sign where one appears).
    """
    f = np.asarray(f_hz, dtype=float)
    hh = np.asarray(h, dtype=complex)
    db = 20.0 * np.log10(np.abs(hh))
    deg = np.rad2deg(np.angle(hh))
    lines = [f"# SR785 Measurement - Timestamp: {timestamp}"]
    lines += [f"# {c}" for c in comments]
    lines += [
        "#---------- Measurement Setup ------------",
        f"# Start frequency (Hz) = {f[0]:.6f}",
        f"# Stop frequency (Hz) = {f[-1]:.6f}",
        f"# Number of frequency points = {f.size}",
        f"# Excitation amplitude (mV) = {excitation_mv:.6f}",
        f"# Settling cycles = {settling_cycles}",
        f"# Integration cycles = {integration_cycles}",
        "#---------- Measurement Parameters ----------",
        '# Measurement Group:  "Swept Sine" "Swept Sine"',
        '# Measurements:  "Frequency Response" "Frequency Response"',
        '# View:  "Log Magnitude" "Phase"',
        '# Unit:  "dB" "deg"',
        "#---------- Input Parameters ----------",
        "# Input Source: Analog",
        "# Input Mode: Single ended, Single ended",
        "# Input Grounding: Float, Float",
        "# Input Coupling: DC, DC",
        "# Input Range: -30.0dBVpk, -30.0dBVpk",
        "# Auto Range: On, On",
        "# Auto Range Mode: Up Only, Up Only",
        "# Anti-Aliasing Filter: On, On",
        "# Auto Offset Monitor: On",
        "#---------- Source Parameters ----------",
        "# Source Type: Sine",
        "# Source On: 1",
        "",
        f"# Source Amplitude: {excitation_mv:.1f}mV",
        "#---------- Measurement Data ----------",
        "# [Freq(Hz) Display 0(dB) Display 1(deg) ]",
    ]
    lines += [
        f"{format_sr785_number(a)}    {format_sr785_number(b)}    {format_sr785_number(c)}"
        for a, b, c in zip(f, db, deg)
    ]
    return "\n".join(lines) + "\n"
