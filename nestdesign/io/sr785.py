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
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from nestdesign.io._raw import Drops, RawFile, check_header_line, check_point_count, parse_table, warn_low_quality
from nestdesign.io.sr785_header import _fields, _kind, _quoted, _setup, _Setup, _unit_kind
from nestdesign.io.sr785_write import format_sr785_number, format_srmeasure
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
    # the header's point count against the sweep rows (the N+1 wrap row does not count)
    check_point_count(raw.name, setup.points, n - int(not keep[-1]), "sweep rows")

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
            check_header_line(raw.name, no, s)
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
    par_lines = par.lines()
    for no, ln in enumerate(par_lines, start=1):
        check_header_line(par.name, no, ln)
    fields = _fields(par_lines)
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
