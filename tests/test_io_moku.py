"""Moku frequency-response-analyzer CSV: fixtures in the instrument's layout (``%`` comments,
two channels, the sweep running downwards), channel choice, refusals and fuzzing."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nestdesign import FrequencyResponse, MeasurementFormatError
from nestdesign.io import RawFile, read_raw

F = np.geomspace(10.0, 1e6, 40)[::-1]  # Moku sweeps from the top down by default
H1 = 3.0 / (1.0 + 1j * F / 1e4)
H2 = 0.5 * np.exp(-2j * np.pi * F * 2e-7) / (1.0 + 0.1j * F / 1e5 - (F / 1e5) ** 2)


def moku_csv(ch2=True, phase_unit="deg", mag_unit="dB", nan_ch2=False) -> bytes:
    def ph(h):
        a = np.angle(h)
        return np.rad2deg(a) if phase_unit == "deg" else a / (2 * np.pi) if phase_unit == "cycles" else a

    def mg(h):
        return 20 * np.log10(np.abs(h)) if mag_unit == "dB" else np.abs(h)

    head = [
        "% Moku:Lab Frequency Response Analyzer",
        "% Ch 1 - Amplitude 1.000 V, Offset 0.000 V",
        "% Ch 2 - Amplitude 1.000 V, Offset 0.000 V",
        "% Sweep 1.000 MHz to 10.000 Hz, 40 points, logarithmic",
        "% Acquired 2021-03-04 T 10:11:12 +1100",
    ]
    cols = ["Frequency (Hz)", f"Channel 1 Magnitude ({mag_unit})", f"Channel 1 Phase ({phase_unit})"]
    data = [F, mg(H1), ph(H1)]
    if ch2:
        cols += [f"Channel 2 Magnitude ({mag_unit})", f"Channel 2 Phase ({phase_unit})"]
        data += [np.full(F.size, np.nan), np.full(F.size, np.nan)] if nan_ch2 else [mg(H2), ph(H2)]
    head.append("% " + ", ".join(cols))
    rows = [", ".join("nan" if not np.isfinite(v) else f"{v:.10e}" for v in r) for r in zip(*data)]
    return ("\n".join(head + rows) + "\n").encode()


def _read(data, channel=None, name="fra.csv"):
    return read_raw(RawFile(name, data, {}), channel=channel)


@pytest.mark.parametrize("unit", ["deg", "cycles", "rad"])
def test_both_channels_read_and_sorted(unit):
    o = np.argsort(F)
    r1 = _read(moku_csv(phase_unit=unit), 1)
    r2 = _read(moku_csv(phase_unit=unit), "ch2")
    assert r1.metadata["format"] == "moku-fra" and r2.metadata["channel"] == 2
    assert np.allclose(r1.f_hz, F[o], rtol=1e-10)
    assert np.allclose(r1.h, H1[o], rtol=1e-8)
    assert np.allclose(r2.h, H2[o], rtol=1e-8)


def test_linear_magnitude_column():
    r = _read(moku_csv(mag_unit="VV"), "Channel 1")
    assert np.allclose(r.h, H1[np.argsort(F)], rtol=1e-8)


def test_two_live_channels_need_a_choice():
    with pytest.raises(MeasurementFormatError, match="fra.csv: .*2 channels.*--channel"):
        _read(moku_csv())


def test_the_only_live_channel_is_the_default():
    r = _read(moku_csv(nan_ch2=True))
    assert r.metadata["channel"] == 1 and np.allclose(r.h, H1[np.argsort(F)], rtol=1e-8)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(MeasurementFormatError, match="no valid data points"):
            _read(moku_csv(nan_ch2=True), 2)


@pytest.mark.parametrize("chan", [3, "ch9", "left", "1/2"])
def test_bad_channel(chan):
    with pytest.raises(MeasurementFormatError, match=r"fra.csv: channel"):
        _read(moku_csv(), chan)


def test_missing_column_header_is_refused():
    data = b"\n".join(ln for ln in moku_csv().split(b"\n") if b"Frequency (Hz)" not in ln)
    with pytest.raises(MeasurementFormatError, match="column header"):
        _read(data, 1)


_SEEDS = [moku_csv(), moku_csv(nan_ch2=True), moku_csv(phase_unit="cycles", mag_unit="VV")]


@st.composite
def _mutant(draw):
    data = draw(st.sampled_from(_SEEDS))
    op = draw(st.sampled_from(["truncate", "replace", "nan", "flip", "dupline"]))
    if op == "truncate":
        data = data[: draw(st.integers(0, len(data)))]
    elif op == "replace":
        old = draw(st.sampled_from([b"Channel 2", b"Channel 1", b"(dB)", b"(deg)", b"Frequency",
                                    b", ", b"e+0", b"%"]))
        new = draw(st.sampled_from([b"", b"Channel 7", b"nan", b"inf", b"(furlongs)", b",,", b"-"]))
        data = data.replace(old, new, draw(st.integers(1, 4)))
    elif op == "nan":
        at = draw(st.integers(0, len(data)))
        data = data[:at] + draw(st.sampled_from([b"nan", b"NaN, ", b"1e999"])) + data[at:]
    elif op == "flip" and data:
        at = draw(st.integers(0, len(data) - 1))
        data = data[:at] + bytes([draw(st.integers(0, 255))]) + data[at + 1:]
    else:
        lines = data.split(b"\n")
        i = draw(st.integers(0, len(lines) - 1))
        lines.insert(i, lines[i])
        data = b"\n".join(lines)
    return data


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
@given(_mutant(), st.sampled_from([None, 1, 2, "ch2", "x"]))
def test_fuzzed_moku_files_only_raise_format_errors(data, channel):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            r = _read(data, channel, "f.csv")
        except MeasurementFormatError as exc:
            assert "f.csv" in str(exc) and "internal reader error" not in str(exc), str(exc)
            return
    assert isinstance(r, FrequencyResponse) and np.all(np.isfinite(r.h))
    assert np.all(np.diff(r.f_hz) > 0)
