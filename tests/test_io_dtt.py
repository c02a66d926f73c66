"""DTT (diaggui) readers: XML transfer-function results and the headerless ASCII export.

Fixtures are written here in diaggui's layout (LIGO_LW, base64 little-endian (f, Y) streams);
the real LIGO H1 DARM swept sine in ../shared/realdata/dtt is checked against ``dttxml``.
"""

from __future__ import annotations

import base64
import os
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nestdesign import FrequencyResponse, MeasurementFormatError, read_response
from nestdesign.io import RawFile, read_raw

from _fixtures import REALDATA

# ../shared/realdata beside the repository; NESTDESIGN_REALDATA overrides it (git worktrees)
DTT = Path(os.environ.get("NESTDESIGN_REALDATA", REALDATA)) / "dtt"
DARM = DTT / "mccullerlp_dttxml_2020-01-03_H1_DARM_OLGTF_LF_SS_5to1100Hz_15min.xml"
FFT = DTT / "mccullerlp_dttxml_test_DTT_20_f_pts.xml"

F = np.geomspace(1.0, 1000.0, 30)[::-1]  # swept downwards, as diaggui often does
H_IN1 = 1.0 / (1.0 + 0.2j * F / 100.0 - (F / 100.0) ** 2)  # IN1 / EXC: a Q=5 resonance
H_IN2 = 2.0 * np.exp(-1j * F * 1e-3)  # IN2 / EXC
COH = np.linspace(0.6, 0.99, F.size)


def _b64(a, dt):
    return base64.b64encode(np.asarray(a).astype("<" + dt).tobytes()).decode()


def _result(idx, sub, chan_a, chans_b, stream, typ, n, averages=7):
    bs = "".join(f'<Param Name="ChannelB[{j}]" Type="string">{c}</Param>' for j, c in enumerate(chans_b))
    return (f'<LIGO_LW Name="Result[{idx}]" Type="TransferFunction">'
            f'<Param Name="Subtype" Type="int">{sub}</Param>'
            f'<Param Name="f0" Type="double">0</Param><Param Name="df" Type="double">0</Param>'
            f'<Param Name="Averages" Type="int">{averages}</Param>'
            f'<Param Name="N" Type="int">{n}</Param><Param Name="M" Type="int">{len(chans_b)}</Param>'
            f'<Param Name="ChannelA" Type="string">{chan_a}</Param>{bs}'
            f'<Array Type="{typ}"><Dim>{n * (len(chans_b) + 1)}</Dim>'
            f'<Stream Encoding="LittleEndian,base64">{stream}</Stream></Array></LIGO_LW>')


def dtt_xml(plot=True, subtype="SweptSine", with_coherence=True) -> bytes:
    n = F.size
    tf = np.concatenate([F.astype(complex), np.ones(n), H_IN1, H_IN2])
    coh = np.concatenate([F, np.ones(n), COH, COH ** 2])
    chans = ["X1:EXC", "X1:IN1", "X1:IN2"]
    body = _result(0, 3, "X1:EXC", chans, _b64(tf, "c8"), "floatComplex", n)
    if with_coherence:
        body += _result(1, 5, "X1:EXC", chans, _b64(coh, "f4"), "float", n)
    plots = ""
    if plot:
        plots = ('<LIGO_LW Name="Plot[0]" Type="Plot">'
                 '<Param Name="TracesGraphType" Type="string">Transfer function</Param>'
                 '<Param Name="TracesActive[0]" Type="boolean">true</Param>'
                 '<Param Name="TracesAChannel[0]" Type="string">X1:EXC</Param>'
                 '<Param Name="TracesBChannel[0]" Type="string">X1:IN2</Param></LIGO_LW>')
    return (f'<?xml version="1.0"?><LIGO_LW Name="Diagnostics Test">'
            f'<LIGO_LW Name="Test" Type="TestParameter"><Param Name="Subtype" Type="string">'
            f'{subtype}</Param><Param Name="Averages" Type="int">7</Param></LIGO_LW>'
            f'{plots}{body}</LIGO_LW>').encode()


def _raw(data, name="m.xml"):
    return RawFile(name, data, {})


def test_xml_fixture_default_pair_is_the_plotted_trace():
    r = read_raw(_raw(dtt_xml()))
    assert r.metadata["format"] == "dtt-xml"
    assert (r.metadata["channel_num"], r.metadata["channel_den"]) == ("X1:IN2", "X1:EXC")
    o = np.argsort(F)
    assert np.allclose(r.f_hz, F[o], rtol=1e-7)
    assert np.allclose(r.h, H_IN2[o].astype(np.complex64), rtol=1e-6)
    assert np.allclose(r.coherence, (COH ** 2)[o].astype(np.float32))
    assert r.averages == 7


def test_xml_channel_selects_pair_by_short_name():
    r = read_raw(_raw(dtt_xml()), channel="IN1/EXC")
    o = np.argsort(F)
    assert np.allclose(r.h, H_IN1[o], rtol=1e-6)
    assert np.allclose(r.coherence, COH[o], rtol=1e-6)


def test_xml_without_plot_and_several_pairs_lists_them():
    with pytest.raises(MeasurementFormatError, match=r"X1:IN1/X1:EXC.*X1:IN2/X1:EXC"):
        read_raw(_raw(dtt_xml(plot=False)))


@pytest.mark.parametrize("chan", ["FOO/EXC", "IN1", "IN1/IN2/EXC", "X1/EXC"])
def test_xml_bad_channel_names_are_format_errors(chan):
    with pytest.raises(MeasurementFormatError, match="m.xml: channel"):
        read_raw(_raw(dtt_xml()), channel=chan)


def test_xml_spectrum_is_refused_by_name():
    xml = dtt_xml().replace(b'Type="TransferFunction"', b'Type="Spectrum"')
    with pytest.raises(MeasurementFormatError, match="DTT XML spectrum, not a transfer function"):
        read_raw(_raw(xml))


# --------------------------------------------------------------------------- real file

real = pytest.mark.skipif(not DARM.is_file(), reason="../shared/realdata/dtt not present")


@real
def test_real_darm_matches_dttxml():
    dttxml = pytest.importorskip("dttxml")
    r = read_response(DARM)
    assert (r.metadata["channel_num"], r.metadata["channel_den"]) == (
        "H1:LSC-DARM1_IN1", "H1:LSC-DARM1_IN2")  # the plotted open-loop gain
    assert r.n_points == 46 and r.averages == 5
    ref = dttxml.DiagAccess(str(DARM)).xfer("H1:LSC-DARM1_IN1", "H1:LSC-DARM1_IN2")
    o = np.argsort(ref.FHz)
    assert np.array_equal(r.f_hz, ref.FHz[o].astype(float))
    assert np.array_equal(r.h, ref.xfer[o].astype(complex))
    assert np.allclose(r.coherence, ref.coh[o])
    assert r.band_hz == pytest.approx((5.619, 1083.7), rel=1e-4)


@real
def test_real_fft_spectrum_is_refused():
    with pytest.raises(MeasurementFormatError, match="DTT XML spectrum.*FFT.*Spectrum"):
        read_response(FFT)


# --------------------------------------------------------------------------- ASCII export

def _ascii(cols, sep="\t"):
    return "\n".join(sep.join(f"{v:.9e}" for v in row) for row in zip(*cols)).encode() + b"\n"


def test_ascii_reim_and_magphase_are_told_apart():
    o = np.argsort(F)
    r = read_raw(_raw(_ascii([F, H_IN1.real, H_IN1.imag]), "tf.txt"))
    assert r.metadata["columns"] == "reim" and np.allclose(r.h, H_IN1[o], rtol=1e-8)
    hd = 2.0 * np.exp(-1j * F * 1e-2) / (1.0 + 1j * F / 300.0)  # a delay: the phase wraps
    r = read_raw(_raw(_ascii([F, np.abs(hd), np.angle(hd, deg=True)], " "), "tf.txt"))
    assert r.metadata["columns"] == "magdeg" and np.allclose(r.h, hd[o], rtol=1e-8)


def test_ascii_ambiguous_columns_are_refused_naming_the_formats():
    lp = 1.0 / (1.0 + 1j * F / 100.0)  # positive real part: re/im and |H|/deg both plausible
    with pytest.raises(MeasurementFormatError, match="dtt-ascii-reim"):
        read_raw(_raw(_ascii([F, lp.real, lp.imag]), "tf.txt"))
    r = read_raw(_raw(_ascii([F, lp.real, lp.imag]), "tf.txt"), "dtt-ascii-reim")
    assert np.allclose(r.h, lp[np.argsort(F)], rtol=1e-8)


def test_ascii_forced_reading_and_too_few_rows():
    data = _ascii([F[:3], H_IN1.real[:3], H_IN1.imag[:3]])
    with pytest.raises(MeasurementFormatError, match="too few"):
        read_raw(_raw(data, "tf.txt"))
    r = read_raw(_raw(data, "tf.txt"), "dtt-ascii-reim")
    assert np.allclose(r.h, H_IN1[:3][::-1], rtol=1e-8)


# --------------------------------------------------------------------------- fuzz

def _check(name, data):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            r = read_raw(RawFile(name, data, {}))
        except MeasurementFormatError as exc:
            assert name in str(exc) and "internal reader error" not in str(exc), str(exc)
            return
    assert isinstance(r, FrequencyResponse) and np.all(np.isfinite(r.h))


_SEEDS = [dtt_xml(), dtt_xml(plot=False), _ascii([F, H_IN1.real, H_IN1.imag])]
if DARM.is_file():
    _SEEDS.append(DARM.read_bytes())


@st.composite
def _mutant(draw):
    data = draw(st.sampled_from(_SEEDS))
    op = draw(st.sampled_from(["truncate", "replace", "nan", "channel", "flip"]))
    if op == "truncate":
        data = data[: draw(st.integers(0, len(data)))]
    elif op == "replace":
        old = draw(st.sampled_from([b"X1:IN2", b'"N"', b"base64", b"Subtype", b"3", b"floatComplex",
                                    b"H1:LSC-DARM1_IN1", b"Result[0]", b"\t", b"e+0"]))
        new = draw(st.sampled_from([b"", b"X9:BAD", b"nan", b"-1", b"999999", b"double", b"<"]))
        data = data.replace(old, new, draw(st.integers(1, 3)))
    elif op == "nan":
        at = draw(st.integers(0, len(data)))
        data = data[:at] + b"nan" + data[at:]
    elif op == "flip" and data:
        at = draw(st.integers(0, len(data) - 1))
        data = data[:at] + bytes([draw(st.integers(0, 255))]) + data[at + 1:]
    return data


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
@given(_mutant(), st.sampled_from([None, "IN1/EXC", "X1:IN2/X1:EXC", "nope", "a/b"]))
def test_fuzzed_dtt_files_only_raise_format_errors(data, channel):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            read_raw(RawFile("f.xml", data, {}), channel=channel)
        except MeasurementFormatError as exc:
            assert "f.xml" in str(exc) and "internal reader error" not in str(exc), str(exc)
    _check("f.xml", data)
