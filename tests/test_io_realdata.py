"""The real SR785 exports in ../shared/realdata (skipped when absent; never copied into the repo)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from nestdesign import DataQualityWarning, read_response

from _fixtures import REALDATA

SR = REALDATA / "sr785"
pytestmark = pytest.mark.skipif(not SR.is_dir(), reason="../shared/realdata not present")


def _read(name):
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        r = read_response(SR / name)
    return r, [str(x.message) for x in w if issubclass(x.category, DataQualityWarning)]


def test_ninoc0_srmeasure():
    r, w = _read("ninoc0_zero_data.txt")
    assert r.metadata["format"] == "sr785-srmeasure"
    assert r.n_points == 100 and w == []
    assert r.band_hz == pytest.approx((10.0, 102400.0))
    assert r.averages == 10
    # first row: +1.0000000e+001 -3.9345161e+001 +3.6642144e+000
    assert r.mag_db[0] == pytest.approx(-39.345161, abs=1e-6)
    assert np.angle(r.h[0], deg=True) == pytest.approx(3.6642144, abs=1e-6)


@pytest.mark.parametrize("ext", [".dat", ".par"])
def test_cm_ol_pair_wrap_row_dropped(ext):
    r, w = _read("gautamvenugopalan_labutils_CM_OL" + ext)
    assert r.n_points == 100
    assert r.band_hz == pytest.approx((30.0, 1.0e5))
    assert r.metadata["dropped"][0]["rows"] == [101]
    assert len(w) == 1 and "wrap" in w[0]


def test_mcin2_five_columns_column_format_wins():
    r, w = _read("gautamvenugopalan_labutils_MCin2_30Apr2014.dat")
    assert r.n_points == 100 and r.band_hz == pytest.approx((0.1, 1000.0))
    assert r.metadata["columns_from"] == "column format line"
    assert len(r.normalized_variance_channels) == 2
    assert r.normalized_variance_channels[0][0] == pytest.approx(0.99999046)
    assert r.averages == 20
    # dB/deg columns despite the stale "Linear Magnitude" view lines
    assert r.mag_db[0] == pytest.approx(-0.30828202, abs=1e-7)
    assert len(w) == 1


def test_pdhbox_sentinels_and_held_bins():
    r, w = _read("gautamvenugopalan_labutils_pdhBoxOLTF.dat")
    by = {d["reason"].split(" ")[0]: d for d in r.metadata["dropped"]}
    assert by["wrap"]["rows"] == [501]
    assert by["sentinel"]["count"] == 97 and by["sentinel"]["rows"] == list(range(1, 98))
    assert by["held"]["rows"] == list(range(98, 105))
    assert r.n_points == 501 - 1 - 97 - 7
    assert r.f_hz[0] == pytest.approx(39.58437) and r.f_hz[-1] == pytest.approx(102400.0)
    assert np.all(r.mag_db > -1e3)
    assert len(w) == 3
