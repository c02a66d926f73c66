"""The reader registry: sniff a file's header and dispatch to the reader of its instrument family."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from nestdesign.errors import MeasurementFormatError
from nestdesign.io import dtt, generic, moku, refuse, sr785
from nestdesign.io._raw import RawFile
from nestdesign.response import FrequencyResponse

__all__ = ["Reader", "register_reader", "readers", "read_raw", "read_response", "measurement_path"]


@dataclass(frozen=True)
class Reader:
    """A registered reader: ``sniff(raw) -> bool`` and ``read(raw, *, channel) -> response``."""

    name: str
    sniff: Callable[[RawFile], bool]
    read: Callable[..., FrequencyResponse]
    description: str = ""


_READERS: list[Reader] = []


def _never(raw: RawFile) -> bool:
    """Sniffer of readers selected by format name only."""
    return False
_ALIASES = {"dtt": "dtt-xml", "diaggui": "dtt-xml", "generic": "csv", "sr785-srmeasure": "srmeasure", "sr785-tfsr785": "tfsr785"}


def register_reader(
    name: str,
    sniff: Callable[[RawFile], bool],
    read: Callable[..., FrequencyResponse],
    *,
    description: str = "",
    first: bool = False,
) -> Reader:
    """Add a reader to the registry.

    Parameters
    ----------
    name : str
        Format name (what ``read_response(..., format=name)`` selects); must be new.
    sniff : callable
        ``sniff(raw: RawFile) -> bool``; must not raise on arbitrary bytes.
    read : callable
        ``read(raw: RawFile, *, channel=None) -> FrequencyResponse``; raises
        :class:`~nestdesign.errors.MeasurementFormatError` naming ``raw.name``.
    description : str, optional
        One line for ``nestdesign inspect`` and error messages.
    first : bool, optional
        Sniff this reader before the built-in ones (default: after them).

    Returns
    -------
    Reader
        The registered entry.
    """
    if any(r.name == name for r in _READERS) or name in _ALIASES:
        raise ValueError(f"register_reader: a reader named {name!r} is already registered")
    reader = Reader(name, sniff, read, description)
    if first:
        _READERS.insert(0, reader)
    else:
        _READERS.append(reader)
    return reader


def readers() -> tuple[Reader, ...]:
    """The registered readers in sniffing order."""
    return tuple(_READERS)


register_reader(
    "other-instrument", refuse.sniff_other_instrument, refuse.refuse_other_instrument,
    description="unsupported instrument (refused)",
)
register_reader("dtt-xml", dtt.sniff_dtt_xml, dtt.read_dtt_xml,
                description="LIGO DTT (diaggui) XML transfer-function results")
register_reader("srmeasure", sr785.sniff_srmeasure, sr785.read_srmeasure,
                description="SR785 SRmeasure single file")
register_reader("tfsr785", sr785.sniff_tfsr785, sr785.read_tfsr785,
                description="SR785 TFSR785 .dat + .par pair")
register_reader("moku", moku.sniff_moku, moku.read_moku,
                description="Moku frequency-response-analyzer CSV")
register_reader("csv", generic.sniff_generic, generic.read_generic,
                description="generic delimited text with a header row")
register_reader("dtt-ascii", dtt.sniff_dtt_ascii, dtt.read_dtt_ascii,
                description="DTT ASCII export, headerless freq re im / freq mag phase")
register_reader("dtt-ascii-reim", _never, dtt.read_dtt_ascii_reim,
                description="DTT ASCII export read as freq re im (by format name only)")
register_reader("dtt-ascii-magdeg", _never, dtt.read_dtt_ascii_magdeg,
                description="DTT ASCII export read as freq |H| deg (by format name only)")


def _choose(raw: RawFile, format: str | None) -> Reader:
    if format is not None:
        key = _ALIASES.get(str(format).lower(), str(format).lower())
        for r in _READERS:
            if r.name == key:
                return r
        known = ", ".join(r.name for r in _READERS)
        raise MeasurementFormatError(f"{raw.name}: unknown format {format!r}; known: {known}")
    for r in _READERS:
        if r.sniff(raw):
            return r
    first = next((ln.strip() for ln in raw.text[:4096].splitlines() if ln.strip()), "")
    if raw.is_binary():
        what = "binary content (NUL bytes)"
    elif first and all(c in "0123456789+-.eE \t," for c in first):
        names = sr785.pair_names(raw.name)
        par = f" (looked for {names[1]})" if names else ""
        what = (f"headerless numeric data that is neither an SR785 .dat with its parameter file"
                f"{par} nor a 3-column DTT ASCII export")
    else:
        what = f"unrecognised format (first line {first[:60]!r})"
    raise MeasurementFormatError(
        f"{raw.name}: {what}; supported: SR785 SRmeasure ('# SR785 Measurement' header), SR785 "
        "TFSR785 .dat + .par pair, DTT (diaggui) XML, DTT ASCII (headerless freq re im / "
        "freq mag phase), Moku FRA CSV ('% Moku' header), delimited text whose header row names "
        "'freq_hz' and 're'/'im' or magnitude/phase columns"
    )


def read_raw(raw: RawFile, format: str | None = None, *, channel: str | int | None = None) -> FrequencyResponse:
    """Read an in-memory :class:`RawFile` (see :func:`read_response`)."""
    if not raw.data.strip():
        raise MeasurementFormatError(f"{raw.name}: empty file")
    reader = _choose(raw, format)
    try:
        resp = reader.read(raw, channel=channel)
    except MeasurementFormatError as exc:
        if raw.name in str(exc):
            raise
        raise MeasurementFormatError(f"{raw.name}: {exc}") from exc
    except (ValueError, TypeError, IndexError, KeyError, OverflowError, ZeroDivisionError) as exc:
        # a safety net, not a path: the fuzz tests fail if any input reaches it
        raise MeasurementFormatError(
            f"{raw.name}: internal reader error in {reader.name} ({type(exc).__name__}: {exc})"
        ) from exc
    return resp


def read_response(
    path: str | Path, format: str | None = None, *, channel: str | int | None = None
) -> FrequencyResponse:
    """Read one measured frequency response from a file.

    Parameters
    ----------
    path : str or Path
        The measurement file.  For a TFSR785 pair either the ``.dat`` or the ``.par`` may be
        given; ``source.path`` of the result is the data file either way.
    format : str, optional
        Skip sniffing and use this reader: ``"srmeasure"``, ``"tfsr785"``, ``"csv"`` (alias
        ``"generic"``) or a name given to :func:`register_reader`.
    channel : str or int, optional
        For files that hold several responses (generic files with ``:<tag>`` column suffixes):
        which one to return.  Readers of single-response files refuse a channel.

    Returns
    -------
    FrequencyResponse
        With ``metadata["format"]``, header fields, and ``metadata["dropped"]`` (rows removed
        by the reader and why; each drop also emits a ``DataQualityWarning``).

    Raises
    ------
    MeasurementFormatError
        Whatever is wrong (missing file, unsupported instrument, FFT spectrum, malformed rows);
        the message starts with the path.
    """
    return read_raw(RawFile.from_path(path), format, channel=channel)


def measurement_path(path: str | Path) -> str:
    """The data-file path a given file stands for (the ``.dat`` of a TFSR785 ``.par``).

    Lets callers that receive both files of a pair (a shell glob) treat them as one
    measurement.  Files that are not a TFSR785 parameter file map to themselves.
    """
    p = str(path)
    names = sr785.pair_names(p)
    if names is not None and p == names[1] and Path(names[0]).is_file():
        try:
            raw = RawFile.from_path(p)
        except MeasurementFormatError:
            return p
        if sr785.is_sr785_par(raw):
            return names[0]
    return p
