"""Real SR785 exports (../shared/realdata/sr785, skipped when absent) fit with sensible models."""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np
import pytest

from nestdesign import FitQualityWarning
from nestdesign.fit import fit_plant

# ../shared/realdata beside the repository; NESTDESIGN_REALDATA overrides it (git worktrees)
REAL = Path(os.environ.get("NESTDESIGN_REALDATA",
                           Path(__file__).resolve().parents[1].parent / "shared" / "realdata")) / "sr785"
pytestmark = pytest.mark.skipif(not REAL.is_dir(), reason="real SR785 files not present")


def _read(name):
    from nestdesign.io import read_response

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_response(REAL / name)


def _fit(resp, **kw):
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always", FitQualityWarning)
        m = fit_plant(resp, **kw)
    return m, [w for w in rec if issubclass(w.category, FitQualityWarning)]


def test_mcin2_is_a_flat_inverting_gain():
    m, warned = _fit(_read("gautamvenugopalan_labutils_MCin2_30Apr2014.dat"))
    assert m.poles.size == 0 and m.zeros.size == 0
    assert 20 * np.log10(abs(m.gain)) == pytest.approx(-0.25, abs=0.05)
    assert m.gain < 0  # 180 deg
    assert m.stats.reached_noise_floor and not warned


def test_cm_open_loop_fits_within_a_few_percent_and_is_stable():
    resp = _read("gautamvenugopalan_labutils_CM_OL.dat")
    m, warned = _fit(resp)
    assert m.is_stable
    assert m.stats.rms_rel_error < 0.2
    # a loud fit: the noise floor (estimated) is not reached and that is said with chi2
    if not m.stats.reached_noise_floor:
        assert warned and "chi2/dof" in str(warned[0].message)
    rel = np.abs(m.response(resp.f_hz) / resp.h - 1)
    assert np.median(rel) < 0.05


def test_pdh_box_open_loop_has_an_integrator_and_resonance_above_30khz():
    # below ~700 Hz the file is mains lines and noise; above 60 kHz the phase is noise
    resp = _read("gautamvenugopalan_labutils_pdhBoxOLTF.dat").band(700.0, 6e4)
    m, _ = _fit(resp, accept_failed=True)
    # the data's own scatter is far above what the estimated floor says: not 'good'
    assert m.stats.verdict in ("usable", "failed")
    assert m.is_stable
    f_p = np.abs(m.poles) / (2 * np.pi)
    assert np.any(f_p < 700.0)  # integrating below the band (-20 dB/decade, +90 deg)
    assert np.any((f_p > 25e3) & (f_p < 50e3))
    r = np.log(m.response(resp.f_hz) / resp.h)
    assert np.median(np.abs(r)) < 0.3


DARM = REAL.parent / "dtt" / "mccullerlp_dttxml_2020-01-03_H1_DARM_OLGTF_LF_SS_5to1100Hz_15min.xml"


@pytest.mark.skipif(not DARM.is_file(), reason="real DTT file not present")
def test_darm_dtt_xml_reads_natively_and_never_exits_0_with_a_wrong_model(tmp_path, capsys):
    from nestdesign.cli import main
    from nestdesign.plant import load_plant

    # stable models cannot follow this open-loop gain (its low-frequency part needs RHP poles):
    # with --stable, exit 1, the reason and the remedy said, no model file
    out = tmp_path / "darm.yaml"
    assert main(["fit", str(DARM), "--stable", "-o", str(out)]) == 1
    text = capsys.readouterr()
    assert "verdict failed" in text.out and "--unstable" in text.err and not out.exists()
    # by default the failed stable fit is followed by one allowing RHP poles (as IIRrational
    # does by default): usable with its level, the RHP poles and why they are there said
    for extra in ([], ["--unstable"]):
        assert main(["fit", str(DARM), *extra, "-o", str(out)]) == 0
        text = capsys.readouterr().out
        assert "verdict usable: max systematic |dH/H|" in text or "verdict good" in text
        assert ("allowed because the stable fit failed" in text) == (not extra)
        assert "de-weighted 1 point(s): 410.3 Hz" in text  # the notch no point resolves
        m = load_plant(out)
        assert not m.is_stable
        r = _read_any(DARM)
        rel = np.abs(m.response(r.f_hz) / r.h - 1)
        assert np.median(rel) <= 0.068  # IIRrational 2.9.5 on the same data: 0.068 (BENCHMARKS.md)


def _read_any(path):
    from nestdesign.io import read_response

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_response(path)


def test_forced_relative_degree_survives_simplification():
    # the stable fit of pdhBoxOLTF above 1 kHz puts a pole pair ~4e4 x above the band; folding it
    # into the gain (as the free-degree fit may) would break the forced relative degree
    resp = _read("gautamvenugopalan_labutils_pdhBoxOLTF.dat").band(1000.0, 1.1e5)
    m, _ = _fit(resp, relative_degree=1, stable=True, accept_failed=True)
    assert m.poles.size - m.zeros.size == 1
    assert not any("folded into the gain" in f for f in m.stats.flags)
