"""Measurement readers: ``read_response(path)`` sniffs the header and dispatches to a reader.

Registered formats, tried in this order when ``format`` is not given:

``other-instrument``
    refuses files of unsupported instruments found beside SR785 exports (Agilent 4395A
    ``.dat``/``.par`` pairs, ``Data format: Freq, Real Part(), Imaginary Part()``), naming them;
``srmeasure``
    SR785 single file with a ``# SR785 Measurement`` header (:mod:`nestdesign.io.sr785`);
    FFT-group files (spectra) are refused with the group, measurements and units found;
``tfsr785``
    SR785 ``NAME.dat`` + ``NAME.par`` pair (either file may be given);
``dtt-xml``
    LIGO DTT (diaggui) XML transfer-function results with coherence and averages
    (:mod:`nestdesign.io.dtt`; ``channel="NUM/DEN"``); spectra are refused by name;
``moku``
    Moku frequency-response-analyzer CSV, either channel (:mod:`nestdesign.io.moku`);
``csv``
    generic delimited text with a header row naming the columns (:mod:`nestdesign.io.generic`);
    also what :meth:`nestdesign.io.write_csv` writes;
``dtt-ascii``
    headerless ``freq re im`` / ``freq mag phase`` (DTT ASCII export); ``dtt-ascii-reim`` and
    ``dtt-ascii-magdeg`` force the reading.

Every failure is a :class:`~nestdesign.errors.MeasurementFormatError` whose message starts with
the file name.  Python-control FRD objects and numpy arrays need no reader: use
:meth:`nestdesign.FrequencyResponse.from_frd` or the constructor.
"""

from __future__ import annotations

from nestdesign.io._raw import RawFile
from nestdesign.io.csv_writer import write_csv
from nestdesign.io.matrix import ResponseMatrix, read_response_matrix
from nestdesign.io.registry import (
    Reader,
    measurement_path,
    read_raw,
    read_response,
    readers,
    register_reader,
)

__all__ = [
    "read_response",
    "read_raw",
    "read_response_matrix",
    "ResponseMatrix",
    "register_reader",
    "readers",
    "Reader",
    "RawFile",
    "measurement_path",
    "write_csv",
]
