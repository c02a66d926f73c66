"""The two-way bridge to python-control and scipy, with python-control's own margin functions
(stability_margins, disk_margins) as independent oracles on the shipped loops."""

import warnings
from pathlib import Path

import control as ct
import numpy as np
import pytest
import scipy.signal as sg

from nestdesign.analysis.loops import NestedSystem
from nestdesign.analysis.margins import compute_margins
from nestdesign.errors import AnalysisError, NestDesignWarning, SpecError
from nestdesign.export import Design, compensator_block, controllers
from nestdesign.lti.c2d import discretize
from nestdesign.lti.discrete import DiscreteController
from nestdesign.lti.stability import pade_zpk
from nestdesign.lti.zpk import Zpk
from nestdesign.plant import PlantModel
from nestdesign.spec import load_spec
from nestdesign.spec.compensators import block_zpk

ROOT = Path(__file__).parent.parent
DATA = Path(__file__).parent / "data"
W = 2 * np.pi
S = ct.tf("s")


def _plant():
    return PlantModel(zeros=[-W * 300.0], poles=[complex(-W * 5, W * 39.7), complex(-W * 5, -W * 39.7), 0j],
                      k=-3.0e4, delay_s=99.6e-3, name="hexapod-like")


def test_plant_to_control_delay_options():
    m = _plant()
    f = np.geomspace(0.1, 100, 50)
    with pytest.warns(NestDesignWarning, match=r"delay_s = 0.0996 s dropped"):
        tf = m.to_control()
    np.testing.assert_allclose(tf(1j * W * f) * np.exp(-1j * W * f * m.delay_s), m.response(f), rtol=1e-9)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m.to_control(delay="drop")
    with pytest.raises(SpecError, match="no exact python-control form"):
        m.to_control(delay="error")
    with pytest.raises(SpecError, match="delay='sometimes'"):
        m.to_control(delay="sometimes")
    # order 20 of a 99.6 ms delay: phase error < 0.5 deg while 2 pi f tau < ~36 (f < 50 Hz)
    low = f[f < 30]
    ratio = m.to_control(pade_order=20)(1j * W * low) / m.response(low)
    assert np.max(np.abs(np.abs(ratio) - 1)) < 1e-9  # Padé is all-pass
    assert np.max(np.abs(np.degrees(np.angle(ratio)))) < 0.5
    # auto order on a short delay: < 0.5 deg up to 10x the largest root (300 Hz -> 3 kHz)
    short = PlantModel(m.zeros, m.poles, m.k, 2e-5)
    fh = np.geomspace(1, 3000, 40)
    ratio = short.to_control(delay="pade")(1j * W * fh) / short.response(fh)
    assert np.max(np.abs(np.degrees(np.angle(ratio)))) < 0.5
    # no delay: nothing to warn about
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        PlantModel(zeros=[], poles=[-1.0], k=1.0).to_control()


def test_plant_round_trip_through_python_control():
    m = _plant()
    back = PlantModel.from_control(m.to_control(delay="drop"), delay_s=m.delay_s, name="x")
    f = np.geomspace(0.01, 1e3, 80)
    np.testing.assert_allclose(back.response(f), m.response(f), rtol=1e-10)
    assert back.delay_s == m.delay_s and back.name == "x"
    assert "python-control" in back.provenance["source"]


def test_zpk_from_control_tf_and_ss_and_refusals():
    sys = 5 * (S + 3) / ((S + 1) * (S**2 + 2 * S + 100))
    f = np.geomspace(0.01, 100, 40)
    for form in (sys, ct.ss(sys)):
        z = Zpk.from_control(form)
        np.testing.assert_allclose(z.response(f), sys(1j * W * f), rtol=1e-10)
    assert Zpk.from_control(sys, delay_s=0.1).delay_s == 0.1
    with pytest.raises(ValueError, match="discrete system"):
        Zpk.from_control(ct.c2d(sys, 0.01))
    with pytest.raises(ValueError, match="SISO"):
        Zpk.from_control(ct.ss(np.eye(2) * -1.0, np.eye(2), np.eye(2), 0))
    with pytest.raises(SpecError, match="expected a continuous one"):
        PlantModel.from_control(ct.c2d(sys, 0.01))


def test_compensator_block_from_python_control_is_the_same_filter():
    sys = 3 * (S + 20) * (S**2 + 3 * S + 400) / (S * (S + 200) * (S**2 + 30 * S + 90000))
    b = compensator_block(sys)
    assert b["type"] == "zpk" and 0.0 in b["poles_hz"]
    z = block_zpk("zpk", {k: v for k, v in b.items() if k != "type"})  # the spec's own map
    f = np.geomspace(0.01, 1e3, 60)
    np.testing.assert_allclose(z.response(f), sys(1j * W * f), rtol=1e-12)
    assert compensator_block(z) == compensator_block(Zpk(z.zeros, z.poles, z.k))
    with pytest.raises(SpecError, match="right"):
        compensator_block(Zpk([complex(1, 5), complex(1, -5)], [-1.0, -2.0], 1.0))
    with pytest.raises(SpecError, match="no delay"):
        compensator_block(Zpk([], [-1.0], 1.0, 0.01))


def test_discrete_controller_to_scipy_and_to_control():
    dc = discretize(Zpk([-W * 20.0], [0.0, -W * 600.0], 700.0 * W * 600.0), 19531.25, "tustin_prewarp",
                    prewarp_hz=110.0).with_delay(3)
    f = np.geomspace(0.1, 9000, 70)
    sos, fs = dc.to_scipy()
    assert fs == 19531.25
    np.testing.assert_allclose(sg.sosfreqz(sos, worN=f, fs=fs)[1], dc.response(f), rtol=1e-10)
    tf = dc.to_control()
    assert tf.dt == 1 / 19531.25
    np.testing.assert_allclose(tf(np.exp(1j * W * f / fs)), dc.response(f), rtol=1e-9)
    back = DiscreteController.from_control(tf)
    assert back.delay_samples == 3
    np.testing.assert_allclose(back.response(f), dc.response(f), rtol=1e-9)
    with pytest.raises(AnalysisError, match="continuous"):
        DiscreteController.from_control(1 / S)
    # a design's controllers in one call
    cs = controllers(DATA / "design_example.json")
    assert set(cs) == {"h.dws", "v.dws", "h.aocs", "v.aocs"}


def test_compute_margins_accepts_python_control_lti_frd_and_arrays():
    L = 700 * (S + W * 20) / S**2 * (W * 600) / (S + W * 600)
    m = compute_margins(L)
    gm, pm, _, _, wgc, _ = ct.stability_margins(L)
    assert m.ugf_hz == pytest.approx(wgc / W, rel=1e-9)
    assert m.phase_margin_deg == pytest.approx(pm, abs=1e-8)
    assert m.integrators == 2 and m.stable and m.stability_method == "both"
    f = np.geomspace(0.1, 1e5, 3000)
    m_arr = compute_margins(f, L(1j * W * f), integrators=2)
    m_frd = compute_margins(ct.frd(L, W * f), integrators=2)
    assert m_arr.phase_margin_deg == pytest.approx(m_frd.phase_margin_deg, abs=1e-12)
    assert m_frd.phase_margin_deg == pytest.approx(pm, abs=1e-3)
    Ld = ct.c2d(L, 1 / 19531.25, "tustin")
    md = compute_margins(Ld)
    gmd, pmd, *_ = ct.stability_margins(Ld)
    assert md.phase_margin_deg == pytest.approx(pmd, abs=1e-6)
    # the Tustin zero at z = -1 makes |L| vanish at Nyquist: python-control reports no gain
    # margin (inf), nestdesign the phase crossover just below Nyquist with a huge margin
    assert np.isinf(gmd) and md.gain_margin_db > 200
    with pytest.raises(AnalysisError, match="without L"):
        compute_margins(L, f)
    with pytest.raises(AnalysisError, match="expected"):
        compute_margins(f)


def _oracle_margins(frd):
    gm, pm, _, _, wgc, _ = ct.stability_margins(frd)
    return wgc / W, pm, 20 * np.log10(gm)


def test_shipped_loops_against_python_control_oracles():
    """Every loop of specs/grace-fo-nested.yaml: nestdesign's margins of the same open loop equal
    python-control's stability_margins (FRD interpolation) and disk_margins."""
    spec = load_spec(ROOT / "specs" / "grace-fo-nested.yaml")
    system = NestedSystem(spec, {})
    for lname in spec.loop_names():
        z = system.rational_open_loop(lname)
        if z is not None:  # rational model (DWS): a python-control TF with a Padé delay
            zz = Zpk(z.zeros, z.poles, z.k) * pade_zpk(z.delay_s, 6) if z.delay_s else z
            L = zz.to_control()
            m = compute_margins(L)
            om = np.geomspace(W * m.f_min_hz, W * m.f_max_hz, 2000)
            frd = ct.frd(L, om)
            dm, _, _ = ct.disk_margins(L, om)
            assert m.disk_margin == pytest.approx(dm, rel=1e-3), lname
            assert m.stable and m.stability_method == "both"
        else:  # the loop's own response on its grid, as an FRD
            f = np.geomspace(1e-4, 0.49 * spec.loop(lname).fs_hz, 3000)
            Lf = system.loop_response(lname, f, view="continuous").L
            frd = ct.frd(Lf, W * f)
            m = compute_margins(frd, integrators="auto")
        ugf, pm, gm_db = _oracle_margins(frd)
        assert m.ugf_hz == pytest.approx(ugf, rel=1e-4), lname
        assert m.phase_margin_deg == pytest.approx(pm, abs=0.02), lname
        assert m.gain_margin_db == pytest.approx(gm_db, abs=0.02), lname


def test_design_controllers_leave_as_scipy_and_python_control():
    d = Design.load(DATA / "design_example.json")
    for name, dc in controllers(d).items():
        sos, fs = dc.to_scipy()
        f = np.geomspace(fs * 1e-4, fs * 0.4, 30)
        np.testing.assert_allclose(sg.sosfreqz(sos, worN=f, fs=fs)[1], dc.response(f), rtol=1e-9)
        assert dc.to_control().dt == 1 / fs


def test_readme_round_trip_block_runs_and_is_exact():
    import re

    text = (ROOT / "README.md").read_text()
    section = text.split("## python-control round trip", 1)[1].split("\n## ", 1)[0]
    (block,) = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    lines = [ln for ln in block.strip().splitlines() if ln.strip()]
    assert len(lines) == 5
    ns: dict = {}
    import os

    cwd = os.getcwd()
    try:
        os.chdir(ROOT)
        exec(block, ns)  # noqa: S102 - the README's own code
    finally:
        os.chdir(cwd)
    f = np.geomspace(1, 5000, 100)
    np.testing.assert_allclose(ns["P2"].response(f), ns["P"].response(f), rtol=1e-10)
    assert isinstance(ns["C"], DiscreteController) and ns["P_ct"].dt == 0
