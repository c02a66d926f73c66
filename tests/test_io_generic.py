"""Generic delimited reader: header names, delimiters, comments, channels, save_csv round trip."""

from __future__ import annotations

from nestdesign.io import write_csv

import numpy as np
import pytest

from nestdesign import FrequencyResponse, MeasurementFormatError, read_response
from nestdesign.io import RawFile, read_raw

from _fixtures import DATA, fixtures

F = fixtures.grid()
H = fixtures.model(F)


def test_comma_re_im_with_coherence_and_averages():
    r = read_response(DATA / "gen_reim.csv")
    assert r.metadata["format"] == "csv"
    np.testing.assert_allclose(r.h, H, rtol=1e-14)
    np.testing.assert_allclose(r.coherence, np.linspace(0.99, 0.9, fixtures.N))
    assert r.averages == 12 and r.name == "lag"
    assert r.metadata["operator"] == "test"
    # Bendat & Piersol relative error from coherence and averages
    g2 = r.coherence
    np.testing.assert_allclose(r.relative_sigma(), np.sqrt((1 - g2) / (2 * 12 * g2)))


def test_tab_db_deg_alias_and_ignored_column():
    r = read_response(DATA / "gen_dbdeg.tsv")
    np.testing.assert_allclose(r.h, H, rtol=1e-12)
    assert r.metadata["ignored_columns"] == ["extra"]
    assert r.averages is None


def test_whitespace_rad_descending_is_reversed():
    r = read_response(DATA / "gen_rad.txt")
    np.testing.assert_allclose(r.f_hz, F, rtol=1e-15)
    np.testing.assert_allclose(r.h, H, rtol=1e-12)
    assert r.metadata["sweep_direction"] == "down" and r.averages == 3


def test_tagged_channels():
    with pytest.raises(MeasurementFormatError, match=r"gen_tagged\.csv: file holds responses \['a', 'b'\]"):
        read_response(DATA / "gen_tagged.csv")
    a = read_response(DATA / "gen_tagged.csv", channel="a")
    b = read_response(DATA / "gen_tagged.csv", channel="b")
    np.testing.assert_allclose(a.h, H, rtol=1e-14)
    np.testing.assert_allclose(b.h, 2 * H, rtol=1e-14)
    with pytest.raises(MeasurementFormatError, match="channel 'c' not found"):
        read_response(DATA / "gen_tagged.csv", channel="c")


def test_save_csv_round_trip(tmp_path):
    nv = np.linspace(1e-4, 4e-4, fixtures.N)
    r0 = FrequencyResponse(
        F, H, normalized_variance=nv, normalized_variance_channels=(nv / 2, nv / 2),
        averages=5, metadata={"axis": "h", "n": [1, 2]}, name="dws_h",
    )
    p = write_csv(r0, tmp_path / "r.csv")
    r1 = read_response(p, format="csv")
    np.testing.assert_array_equal(r1.f_hz, r0.f_hz)
    np.testing.assert_array_equal(r1.h, r0.h)
    np.testing.assert_array_equal(r1.normalized_variance, nv)
    assert len(r1.normalized_variance_channels) == 2
    assert r1.averages == 5 and r1.name == "dws_h"
    assert r1.metadata["axis"] == "h" and r1.metadata["n"] == [1, 2]
    assert read_response(p).metadata["format"] == "csv"  # sniffed, not only forced


@pytest.mark.parametrize(
    "text, match",
    [
        ("freq_hz,re\n1,2\n", "do not define a complex response"),
        ("freq_hz,re,im,re\n1,2,3,4\n", "appears twice"),
        ("# averages: many\nfreq_hz,re,im\n1,2,3\n", "averages: many"),
        ("freq_hz,re,im\n1,2\n", "line 2: expected 3 columns"),
        ("freq_hz,re,im\n1,2,nan\n", "not a finite number"),
        ("freq_hz,re,im\n2,1,0\n1,1,0\n3,1,0\n", "strictly increasing"),
        ("freq_hz,re,im\n", "no data rows"),
        ("freq_hz,mag_db,phase_deg\n1,1e300,0\n", "non-finite response"),
    ],
)
def test_malformed_generic_files_name_the_file(text, match):
    with pytest.raises(MeasurementFormatError, match=match) as e:
        read_raw(RawFile("g.csv", text.encode()))
    assert str(e.value).startswith("g.csv: ")


def test_semicolon_and_magnitude_names():
    text = "freq;abs;deg\n" + "\n".join(f"{f:.17g};{abs(h):.17g};{np.angle(h, deg=True):.17g}" for f, h in zip(F, H))
    r = read_raw(RawFile("s.csv", text.encode()))
    np.testing.assert_allclose(r.h, H, rtol=1e-12)


def test_low_coherence_warns():
    from nestdesign import DataQualityWarning

    text = "freq_hz,re,im,coherence\n1,1,0,0.9\n2,1,0,0.3\n3,1,0,0.95\n"
    with pytest.warns(DataQualityWarning, match=r"c\.csv: 1 of 3 points have coherence < 0\.5 \(lowest 0\.3 at 2 Hz\)"):
        read_raw(RawFile("c.csv", text.encode()))
