"""The reader registry: custom readers, explicit formats, sniffing order."""

from __future__ import annotations

import uuid

import numpy as np
import pytest

from nestdesign import FrequencyResponse, MeasurementFormatError, read_response, register_reader
from nestdesign.io import RawFile, read_raw, readers


def test_builtin_order():
    assert [r.name for r in readers()][:8] == [
        "other-instrument", "dtt-xml", "srmeasure", "tfsr785", "moku", "csv", "dtt-ascii",
        "dtt-ascii-reim"]


def test_register_custom_reader_and_select_by_format(tmp_path):
    name = f"magic-{uuid.uuid4().hex[:8]}"
    magic = f"%{name}\n".encode()

    def sniff(raw: RawFile) -> bool:
        return raw.data.startswith(magic)

    def read(raw: RawFile, *, channel=None) -> FrequencyResponse:
        vals = np.array([float(x) for x in raw.text.split()[1:]])
        return FrequencyResponse(vals[0::2], vals[1::2], source=raw.source(), metadata={"format": name})

    register_reader(name, sniff, read, description="test format")
    p = tmp_path / "m.xyz"
    p.write_bytes(magic + b"1 2\n3 4\n")
    r = read_response(p)
    assert r.metadata["format"] == name
    np.testing.assert_array_equal(r.h, [2, 4])
    assert read_response(p, format=name).n_points == 2
    with pytest.raises(ValueError, match="already registered"):
        register_reader(name, sniff, read)
    with pytest.raises(MeasurementFormatError, match="m.xyz: unrecognised format"):
        read_raw(RawFile("m.xyz", b"hello\nworld\n"))
