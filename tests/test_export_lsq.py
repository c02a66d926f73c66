"""Least-squares discretisation (method "lsq"): fidelity to the continuous design up to fs/20,
checked with scipy's own evaluators, and the sampled-data margins of the tuned loops."""

import json
from pathlib import Path

import numpy as np
import pytest
import scipy.signal as sg

from nestdesign.analysis.core import analyze_loop
from nestdesign.analysis.loops import NestedSystem
from nestdesign.cli import main
from nestdesign.errors import ExportError
from nestdesign.export import Design, coefficients_from_design
from nestdesign.lti.c2d import discretize
from nestdesign.lti.zpk import Zpk
from nestdesign.spec import load_spec

ROOT = Path(__file__).parent.parent
DATA = Path(__file__).parent / "data"
EXAMPLE = DATA / "design_example.json"
TUNED = DATA / "design_tuned_nested.json"  # nestdesign tune specs/grace-fo-nested-tune.yaml, seed 0
TUNE_SPEC = ROOT / "specs" / "grace-fo-nested-tune.yaml"


def _scipy_deviation(lc, zpk):
    """Largest dB / deg deviation of the SOS from the continuous zpk up to fs/20 (scipy only)."""
    fs = lc.fs_hz
    f = np.geomspace(fs * 1e-5, fs / 20, 500)
    h_d = sg.sosfreqz(lc.sos, worN=f, fs=fs)[1]
    h_c = sg.freqs_zpk(zpk.zeros, zpk.poles, zpk.k, worN=2 * np.pi * f)[1]
    r = h_d / h_c
    return np.max(np.abs(20 * np.log10(np.abs(r)))), np.max(np.abs(np.degrees(np.angle(r))))


@pytest.fixture(scope="module")
def tuned_lsq():
    return coefficients_from_design(TUNED, method="lsq")


@pytest.mark.parametrize("path", [EXAMPLE, TUNED], ids=["example", "tuned"])
def test_lsq_within_a_tenth_db_and_one_degree_to_fs_over_20(path):
    d = Design.load(path)
    cs = coefficients_from_design(path, method="lsq")
    for name, lc in cs.loops.items():
        db, deg = _scipy_deviation(lc, d.compensators[name].zpk)
        assert db < 0.1 and deg < 1.0, (name, db, deg)
        assert lc.method == "lsq" and np.all(np.abs(lc.poles_z) <= 1.0)
        # integrators stay exactly at z = 1: 1 + a1 + a2 == 0 in a row
        n_int = int(np.sum(d.compensators[name].zpk.poles == 0))
        at_one = [2 if (r[4], r[5]) == (-2.0, 1.0) else 1 for r in lc.sos if (1.0 + r[4]) + r[5] == 0.0]
        assert sum(at_one) == n_int == int(np.sum(lc.poles_z == 1.0))


def test_tustin_prewarp_misses_the_target_on_tuned_h_dws(tuned_lsq):
    """Why lsq exists: Tustin's warping of the roll-off costs 0.12 dB at fs/20 on the tuned loop."""
    d = Design.load(TUNED)
    tp = coefficients_from_design(TUNED)
    db_tp, _ = _scipy_deviation(tp.loops["h.dws"], d.compensators["h.dws"].zpk)
    db_lsq, _ = _scipy_deviation(tuned_lsq.loops["h.dws"], d.compensators["h.dws"].zpk)
    assert db_tp == pytest.approx(0.1214, abs=2e-3)
    assert db_lsq < 0.1 < db_tp


def test_sampled_data_margins_still_pass_on_the_tuned_loops(tuned_lsq):
    d = Design.load(TUNED)
    spec = load_spec(TUNE_SPEC)
    params = dict(d.tuning["params"])
    system = NestedSystem(spec, params)
    for lname, controller in tuned_lsq.loops.items():
        system.controllers.use_discrete_compensator(lname, controller)
    reference = NestedSystem(spec, params)
    for lname in spec.loop_names():
        a = analyze_loop(system, lname, raw=False, continuous=False)
        ref = analyze_loop(reference, lname, raw=False, continuous=False)
        assert a.view == "sampled"
        assert all(g.met for g in a.goals), (lname, [(g.goal, g.value) for g in a.goals if not g.met])
        # the crossover and the phase margin stay where the tuner verified them
        assert a.margins.ugf_hz == pytest.approx(ref.margins.ugf_hz, rel=1e-4)
        assert a.margins.phase_margin_deg == pytest.approx(ref.margins.phase_margin_deg, abs=0.05)


def test_lsq_options_and_errors():
    z = Zpk([], [0.0, -2 * np.pi * 600.0], 2 * np.pi * 600.0 * 700.0)
    fs = 19531.25
    narrow = discretize(z, fs, "lsq", prewarp_hz=110.0, f_max_fraction=0.02)
    wide = discretize(z, fs, "lsq", prewarp_hz=110.0, f_max_fraction=0.1)
    # each is the better fit on its own band
    assert narrow.deviation(fs * 0.01)[0] <= wide.deviation(fs * 0.01)[0] + 1e-6
    assert wide.deviation(fs * 0.05)[0] < narrow.deviation(fs * 0.05)[0]
    with pytest.raises(ExportError, match="f_max_fraction"):
        discretize(z, fs, "lsq", prewarp_hz=110.0, f_max_fraction=1.5)
    with pytest.raises(ExportError, match="only used by method='lsq'"):
        discretize(z, fs, "tustin", f_max_fraction=0.1)
    with pytest.raises(ExportError, match="needs prewarp_hz"):
        discretize(z, fs, "lsq")


def test_cli_method_lsq(tmp_path, capsys):
    assert main(["export", str(TUNED), "--method", "lsq", "-o", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "h.dws: fs 19531.25 Hz, lsq" in out
    doc = json.loads((tmp_path / "coefficients.json").read_text())
    for e in doc["loops"].values():
        assert e["method"] == "lsq" and e["deviation_to_fs_over_20"]["max_dev_db"] < 0.1
