"""Simulated swept-sine measurement (issue 15.5): the SR785 file it writes, read back and analysed
as a raw loop, reproduces the analysed UGF / PM of each shipped loop within 0.5 % / 0.5 deg."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from nestdesign.analysis.core import analyze
from nestdesign.analysis.margins import compute_margins
from nestdesign.errors import SimulationError
from nestdesign.io import read_response
from nestdesign.sim.core import configs_for
from nestdesign.sim.measure import SweptSine, measure_loop, write_measurement
from nestdesign.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "specs" / "grace-fo-nested.yaml"


@pytest.fixture(scope="module")
def shipped():
    spec = load_spec(SPEC)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = analyze(spec, raw=False)
    return configs_for(spec), res


SWEEPS = {
    "dws": SweptSine(20.0, 600.0, 30),
    "aocs": SweptSine(0.03, 0.15, 9, settle_cycles=5, integration_cycles=8),
}


@pytest.mark.parametrize("lname", ["h.dws", "v.dws", "h.aocs", "v.aocs"])
def test_measured_file_reproduces_the_analysed_loop(shipped, lname, tmp_path):
    cfgs, res = shipped
    ax, _, kind = lname.partition(".")
    m = measure_loop(cfgs[ax], kind, SWEEPS[kind])
    path = write_measurement(m, tmp_path / f"measure_{lname}.txt")
    r = read_response(path)  # the SR785 reader takes it as an instrument file
    np.testing.assert_allclose(r.f_hz, m.f_hz, rtol=1e-6)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        got = compute_margins(r.f_hz, r.h)
    ref = res.loops[lname].margins
    assert got.ugf_hz == pytest.approx(ref.ugf_hz, rel=5e-3)
    assert abs(got.phase_margin_deg - ref.phase_margin_deg) < 0.5


def test_measure_rejects_bad_settings(shipped):
    cfgs, _ = shipped
    with pytest.raises(SimulationError, match="Nyquist"):
        measure_loop(cfgs["h"], "aocs", SweptSine(0.01, 2.0, 5))
    with pytest.raises(SimulationError, match="loop kind"):
        measure_loop(cfgs["h"], "ass", SweptSine(1.0, 2.0, 5))
    with pytest.raises(SimulationError, match="start < stop"):
        SweptSine(2.0, 1.0)
