"""SR785 readers on hand-written fixtures of each layout (tests/data/make_fixtures.py)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from nestdesign import DataQualityWarning, MeasurementFormatError, read_response
from nestdesign.io import RawFile, measurement_path, read_raw
from nestdesign.io.sr785_write import format_sr785_number, format_srmeasure

from _fixtures import DATA, fixtures

F = fixtures.grid()
H = fixtures.model(F)
RTOL = 2e-7  # 8 significant digits in the files


def _read(name, **kw):
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        r = read_response(DATA / name, **kw)
    return r, [x for x in w if issubclass(x.category, DataQualityWarning)]


@pytest.mark.parametrize(
    "name", ["srm_dbdeg.txt", "srm_linmag_rad.txt", "srm_reim.txt", "srm_unwrapped.txt", "srm_stacked.txt"]
)
def test_srmeasure_display_units_give_the_model(name):
    r, _ = _read(name)
    assert r.metadata["format"] == "sr785-srmeasure"
    assert r.n_points == fixtures.N
    np.testing.assert_allclose(r.f_hz, F, rtol=RTOL)
    np.testing.assert_allclose(r.h, H, rtol=5 * RTOL, atol=0)
    assert r.averages == 12  # Integration cycles
    assert r.coherence is None


def test_srmeasure_latin1_header_and_wrap_row():
    raw = (DATA / "srm_dbdeg.txt").read_bytes()
    assert b"\xfb" in raw
    with pytest.raises(UnicodeDecodeError):
        raw.decode("utf-8")
    r, w = _read("srm_dbdeg.txt")
    assert r.metadata["rows_in_file"] == fixtures.N + 1
    (d,) = r.metadata["dropped"]
    assert d["count"] == 1 and d["rows"] == [fixtures.N + 1] and "wrap" in d["reason"]
    assert len(w) == 1 and "1 row" in str(w[0].message) and "wrap" in str(w[0].message)
    assert r.metadata["header"]["Input Noise"] == "10 nV/\u221aHz"
    assert r.metadata["stop_hz"] == pytest.approx(1000.0)


def test_srmeasure_fft_group_refused_naming_group_and_unit():
    with pytest.raises(MeasurementFormatError) as e:
        read_response(DATA / "srm_fft.txt")
    msg = str(e.value)
    assert "srm_fft.txt" in msg and '"FFT"' in msg and "Vrms/\u221aHz" in msg and "spectrum" in msg


def test_tfsr785_three_columns_with_wrap_row_from_either_file():
    a, wa = _read("tf3.dat")
    b, _ = _read("tf3.par")
    for r in (a, b):
        assert r.n_points == fixtures.N
        np.testing.assert_allclose(r.h, H, rtol=5 * RTOL)
        assert r.source.path.endswith("tf3.dat")
        assert r.source.extra_paths[0].endswith("tf3.par")
        assert r.metadata["columns_from"] == "view/unit lines"
    assert "wrap" in a.metadata["dropped"][0]["reason"]
    assert len(wa) == 1
    assert measurement_path(DATA / "tf3.par") == str(DATA / "tf3.dat")
    assert measurement_path(DATA / "tf3.dat") == str(DATA / "tf3.dat")


def test_tfsr785_column_format_wins_and_normvar_kept():
    r, w = _read("tf5.dat")
    assert w == []
    assert r.metadata["columns"] == ["freq", "mag_db", "phase_deg", "nv", "nv"]
    assert r.metadata["columns_from"] == "column format line"
    np.testing.assert_allclose(r.h, H, rtol=5 * RTOL)
    nv1, nv2 = r.normalized_variance_channels
    np.testing.assert_allclose(nv1, np.linspace(0.999, 0.990, fixtures.N), rtol=RTOL)
    np.testing.assert_allclose(nv2, np.linspace(0.998, 0.980, fixtures.N), rtol=RTOL)
    # SR785 NV is an SNR indicator (1 = good), so it is not turned into a relative variance
    assert r.normalized_variance is None
    assert "SNR" in r.metadata["normalized_variance_meaning"]
    assert r.averages == 20
    assert r.metadata["start_hz"] == 10.0 and r.metadata["stop_hz"] == 1000.0


def test_tfsr785_sentinels_and_held_bins_dropped_with_counts():
    r, w = _read("tfsent.dat")
    reasons = {d["reason"].split(":")[0].split(" ")[0]: d for d in r.metadata["dropped"]}
    assert reasons["wrap"]["rows"] == [fixtures.N + 1]
    assert reasons["sentinel"]["rows"] == [1, 2, 3, 4, 5]
    assert reasons["held"]["rows"] == [6, 7, 8, 9]
    assert len(w) == 3
    assert any("5 row(s)" in str(x.message) and "sentinel" in str(x.message) for x in w)
    assert r.n_points == fixtures.N - 9
    np.testing.assert_allclose(r.f_hz, F[9:], rtol=RTOL)
    np.testing.assert_allclose(r.h, H[9:], rtol=5 * RTOL)


def test_agilent_pair_refused_from_either_file():
    for name in ("ag.dat", "ag.par"):
        with pytest.raises(MeasurementFormatError, match=r"ag\.(dat|par).*Agilent 4395A"):
            read_response(DATA / name)


def test_headerless_dat_without_par_is_refused(tmp_path):
    p = tmp_path / "lonely.dat"
    p.write_bytes((DATA / "tf3.dat").read_bytes())
    with pytest.raises(MeasurementFormatError, match=r"lonely\.dat: headerless numeric data.*lonely\.par"):
        read_response(p)


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(MeasurementFormatError, match="nope.txt: file not found"):
        read_response(tmp_path / "nope.txt")
    with pytest.raises(MeasurementFormatError, match="is a directory"):
        read_response(tmp_path)


def test_channel_refused_by_single_response_readers():
    with pytest.raises(MeasurementFormatError, match="channel"):
        read_response(DATA / "srm_reim.txt", channel="a")


def test_unknown_format_name():
    with pytest.raises(MeasurementFormatError, match="unknown format 'hp3562'"):
        read_response(DATA / "srm_reim.txt", format="hp3562")


def test_sr785_number_format_and_writer_round_trip():
    assert format_sr785_number(10.0) == "+1.0000000e+001"
    assert format_sr785_number(-2.5252232e7) == "-2.5252232e+007"
    assert format_sr785_number(1.0974988e-3) == "+1.0974988e-003"
    text = format_srmeasure(F, H, integration_cycles=7, comments=["SYNTHETIC test"])
    r = read_raw(RawFile("mem.txt", text.encode("latin-1")))
    np.testing.assert_allclose(r.h, H, rtol=5 * RTOL)
    assert r.averages == 7 and r.metadata["dropped"] == []


def test_down_sweep_reversed():
    text = format_srmeasure(F[::-1], H[::-1])
    r = read_raw(RawFile("down.txt", text.encode()))
    np.testing.assert_allclose(r.f_hz, F, rtol=RTOL)
    assert r.metadata["sweep_direction"] == "down"


def test_bad_row_names_line():
    text = format_srmeasure(F, H).replace(format_sr785_number(F[3]), "+1.0O00000e+001", 1)
    with pytest.raises(MeasurementFormatError, match=r"bad\.txt: line \d+: .*not a finite number"):
        read_raw(RawFile("bad.txt", text.encode()))


def test_display_views_that_are_not_a_response_refused():
    text = format_srmeasure(F, H).replace('"Log Magnitude" "Phase"', '"Log Magnitude" "Nyquist"')
    with pytest.raises(MeasurementFormatError, match='view "Nyquist"'):
        read_raw(RawFile("nyq.txt", text.encode()))
    text = format_srmeasure(F, H).replace('"Log Magnitude" "Phase"', '"Log Magnitude" "Log Magnitude"')
    with pytest.raises(MeasurementFormatError, match="do not form a complex response"):
        read_raw(RawFile("magmag.txt", text.encode()))


def test_units_from_data_header_when_view_lines_missing():
    text = format_srmeasure(F, H)
    text = "\n".join(ln for ln in text.splitlines() if not ln.startswith(("# View", "# Unit"))) + "\n"
    r = read_raw(RawFile("noview.txt", text.encode()))
    assert r.metadata["columns"] == ["freq", "mag_db", "phase_deg"]
    np.testing.assert_allclose(r.h, H, rtol=5 * RTOL)


def test_low_normalized_variance_warns_with_count_and_worst_point():
    par = (DATA / "tf5.par").read_bytes()
    rows = (DATA / "tf5.dat").read_text().splitlines()
    toks = rows[4].split()
    toks[3] = "+2.0000000e-001"
    rows[4] = " ".join(toks)
    raw = RawFile("tf5.dat", ("\n".join(rows) + "\n").encode(), {"tf5.par": par})
    with pytest.warns(DataQualityWarning, match=r"tf5\.dat: 1 of 21 points have SR785 normalized variance ch1.*lowest 0\.2 at 25\.1189 Hz"):
        read_raw(raw)
