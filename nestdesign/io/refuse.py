"""Files that sit beside SR785 exports in lab folders but are not supported: refused by name.

These "readers" sniff another instrument's header and raise a
:class:`~nestdesign.errors.MeasurementFormatError` that says what was found, instead of letting a
later reader misread the columns.
"""

from __future__ import annotations

from nestdesign.io._raw import RawFile
from nestdesign.io.sr785 import pair_names
from nestdesign.response import FrequencyResponse

__all__ = ["sniff_other_instrument", "refuse_other_instrument", "INSTRUMENT_MARKERS"]

#: (text found in the first lines, what it is)
INSTRUMENT_MARKERS = (
    ("Agilent 4395A", "an Agilent 4395A export"),
    ("Data format: Freq, Real Part(), Imaginary Part()", "an Agilent 4395A export"),
)


def _marker(raw: RawFile) -> tuple[str, str, str] | None:
    """(marker, description, file it was found in) from the file or its parameter companion."""
    candidates = [raw]
    names = pair_names(raw.name)
    if names is not None:
        other = names[1] if raw.name == names[0] else names[0]
        try:
            sib = raw.sibling(other)
        except Exception:  # an unreadable companion is not evidence either way
            sib = None
        if sib is not None:
            candidates.append(sib)
    for c in candidates:
        head = "\n".join(c.text[:4096].splitlines()[:12])
        for marker, what in INSTRUMENT_MARKERS:
            if marker in head:
                return marker, what, c.name
    return None


def sniff_other_instrument(raw: RawFile) -> bool:
    """True when the file (or its ``.par`` companion) names an unsupported instrument."""
    return _marker(raw) is not None


def refuse_other_instrument(raw: RawFile, *, channel: object = None) -> FrequencyResponse:
    """Always raises: names the instrument marker that was found."""
    found = _marker(raw)
    marker, what, where = found if found else ("?", "an unsupported instrument export", raw.name)
    raise raw.fail(
        f"{what} (found {marker!r} in {where}); not supported -- supported formats: SR785 "
        "SRmeasure, SR785 TFSR785 .dat/.par, generic delimited text with a header row"
    )
