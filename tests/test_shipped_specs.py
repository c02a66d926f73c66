"""The shipped GRACE-FO-like specs reproduce the paper's four measured loops (within 1 % / 1 deg)."""

from pathlib import Path

import pytest

from nestdesign.analysis import analyze
from nestdesign.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
PAPER = {  # Wei et al.: UGF [Hz], PM [deg]
    "h.dws": (112.77, 65.77),
    "v.dws": (98.04, 49.13),
    "h.aocs": (0.067, 44.25),
    "v.aocs": (0.062, 54.84),
}


@pytest.fixture(scope="module")
def nested():
    return analyze(load_spec(ROOT / "specs" / "grace-fo-nested.yaml"))


@pytest.mark.parametrize("loop", sorted(PAPER))
def test_nested_spec_reproduces_paper_loops(nested, loop):
    ugf, pm = PAPER[loop]
    la = nested.loops[loop]
    assert la.view == "sampled"
    assert la.margins.stable is True
    assert la.margins.ugf_hz == pytest.approx(ugf, rel=0.01)
    assert la.margins.phase_margin_deg == pytest.approx(pm, abs=1.0)
    assert la.goals_met


@pytest.mark.parametrize("loop", sorted(PAPER))
def test_raw_data_and_fitted_model_agree(nested, loop):
    la = nested.loops[loop]
    raw = la.margins_raw
    assert raw is not None
    assert raw.ugf_hz == pytest.approx(la.margins.ugf_hz, rel=0.005)
    assert raw.phase_margin_deg == pytest.approx(la.margins.phase_margin_deg, abs=0.5)


def test_dws_sensitivity_at_1hz_and_aocs_suppression(nested):
    # physics sheet §8 consistency checks: |S_dws(1 Hz)| ~ 9e-3, |S_aocs| ~ 0.09 at 6 mHz, ~0.007 at 0.45 mHz
    import numpy as np

    from nestdesign.analysis.loops import NestedSystem

    sysm = NestedSystem(load_spec(ROOT / "specs" / "grace-fo-nested.yaml"))
    s1 = abs(sysm.loop_response("h.dws", np.array([1.0])).S[0])
    assert s1 == pytest.approx(8.9e-3, rel=0.05)
    s6 = abs(sysm.loop_response("h.aocs", np.array([6e-3])).S[0])
    s045 = abs(sysm.loop_response("h.aocs", np.array([0.45e-3])).S[0])
    assert s6 == pytest.approx(0.085, rel=0.1)
    assert s045 == pytest.approx(0.0063, rel=0.1)


def test_fsm_only_variant_inherits_without_aocs():
    spec = load_spec(ROOT / "specs" / "grace-fo-fsm-only.yaml")
    assert spec.loop_names() == ["h.dws", "v.dws"]
    assert "matrix2" not in spec.matrices
    nested = load_spec(ROOT / "specs" / "grace-fo-nested.yaml")
    assert spec.loop("h.dws") == nested.loop("h.dws")


def test_tuning_variant_has_tunables_and_goals():
    from nestdesign.analysis.loops import tunable_parameters

    spec = load_spec(ROOT / "specs" / "grace-fo-nested-tune.yaml")
    keys = {p.key for p in tunable_parameters(spec)}
    assert {"h.dws.gain.k", "v.dws.gain.k", "h.aocs.gain.k", "v.aocs.gain.k"} <= keys
    assert spec.loop("h.aocs").goals.ugf_hz.bounds() == (0.055, 0.070)
