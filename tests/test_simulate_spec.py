"""axis_config_from_spec: a spec with literal plant blocks maps onto the paper's simulation."""

from __future__ import annotations

from nestdesign.sim.from_spec import axis_config_from_spec

from pathlib import Path

import numpy as np
import pytest

from nestdesign.errors import SimulationError
from nestdesign.sim.core import AxisSimConfig, paper_axis_config, simulate
from nestdesign.spec import load_spec, load_spec_dict

FS = 80e6 / 2**15
FO = 80e6 / 2**25


def _spec(hexapod_poles=None):
    wb = 838.0
    hexa = hexapod_poles or [0.205628]  # 1 / (2 pi 0.774 s)
    dws = {
        "fs_hz": FS,
        "computation_delay_samples": 1.5,
        "plant": [{"type": "zpk", "poles_hz": [{"f_hz": wb, "q": 1 / (2 * 0.52)}], "k": (2 * np.pi * wb) ** 2,
                   "delay_s": 274e-6}],
        "compensator": [{"type": "gain", "k": 703.5}, {"type": "integrator"}],
        "discretization": {"method": "tustin"},
    }
    aocs = {
        "fs_hz": FO,
        "plant": [
            {"type": "matrix", "name": "m2", "inverse": True},
            {"type": "zpk", "poles_hz": hexa, "k": 2 * np.pi * hexa[0], "delay_s": 0.1},
            {"type": "matrix", "name": "m2"},
            {"type": "closed_loop", "loop": "dws"},
            {"type": "decimator", "kind": "cic", "order": 4, "fs_hz": FO},
        ],
        "compensator": [{"type": "gain", "k": 0.4456}, {"type": "integrator"}],
        "discretization": {"method": "tustin"},
        "goals": {"ugf_hz": {"target": 0.067, "tolerance": 0.01}},
    }
    return load_spec_dict({
        "schema": "nestdesign-spec",
        "schema_version": 1,
        "axes": {"h": {"dws": dws, "aocs": aocs}},
        "matrices": {"m2": {"value": [[-0.4997]]}},
        "requirements": {"pointing": {
            "mask": {"level_rad_rthz": 1e-7, "band_hz": [2e-3, 0.1]},
            "sources": {
                "dws_noise": {"asd": {"model": "dws_noise", "level": 3e-9, "f_corner_hz": 0.02}, "through": ["T.dws"]},
                "ass_noise": {"asd": {"model": "ass_noise", "level": 3e-9, "f_corner_hz": 1.0}, "through": ["T.dws"]},
            },
        }},
        "simulation": {"duration_s": 3600, "hexapod": {"quantum_rad": 2.5e-6, "backlash_rad": 1e-5,
                                                         "rate_limit_rad_s": 1e-2}},
    })


def test_from_spec_matches_the_paper_config():
    spec = _spec()
    cfg = axis_config_from_spec(spec, "h")
    ref = paper_axis_config("h", fs_dws_hz=FS)
    assert cfg.decimation == ref.decimation == 1024
    assert cfg.computation_delay_samples == 1
    # 274 us + half a sample of computation delay moved onto the plant input
    assert cfg.ass_closed_loop.delay_s == pytest.approx(274e-6 + 0.5 / FS)
    assert cfg.m_fsm_from_hex == pytest.approx(-0.4997) and cfg.g_meas == pytest.approx(1.0)
    assert cfg.hexapod.tau_m_s == pytest.approx(0.774, rel=1e-5) and cfg.hexapod.delay_s == 0.1
    assert cfg.hexapod.quantum_rad == 2.5e-6 and cfg.cic_order == 4
    assert np.allclose(cfg.dws_controller_sos, ref.dws_controller_sos)
    assert np.allclose(cfg.aocs_controller_sos, ref.aocs_controller_sos)
    f = np.array([1e-3, 0.1, 10.0])
    assert np.allclose(cfg.dws_noise_asd(f), ref.dws_noise_asd(f))
    assert cfg.aocs_ugf_hz == pytest.approx(0.067, rel=1e-3)
    r = simulate(spec, duration_s=1800, config="both", seed=1)
    m = r.to_json_dict()["axes"]["h"]
    assert m["pointing_std_nested_rad"] > 0 and m["saa_peak_rad"] < 100e-6
    assert r.provenance["spec_sha256"] == spec.resolved_sha256


def test_from_spec_rejects_a_hexapod_that_is_not_a_lag():
    with pytest.raises(SimulationError, match="first-order lag"):
        axis_config_from_spec(_spec([0.2, 0.3]), "h")
    with pytest.raises(SimulationError, match="no axis"):
        axis_config_from_spec(_spec(), "v")


SHIPPED = Path(__file__).resolve().parents[1] / "specs" / "grace-fo-nested.yaml"


def test_shipped_spec_builds_when_its_plants_exist():
    cfgs = {a: axis_config_from_spec(str(SHIPPED), a, inner_rate_hz=FS) for a in ("h", "v")}
    for a, c in cfgs.items():
        assert c.decimation == 1024
        assert abs(c.g_meas - 1.0) < 0.05


def test_linear_simulation_matches_the_analysis_pointing_budget():
    """Issue 7 item 4: simulated pointing ASD (nonlinearity off) vs nestdesign.analysis' budget."""
    from nestdesign.analysis import pointing_budget
    from nestdesign.analysis.loops import NestedSystem
    from nestdesign.spec import load_spec
    from nestdesign.lti.spectra import lpsd

    from nestdesign.sim.from_spec import jitter_from_spec

    spec = load_spec(SHIPPED)
    # like for like: the budget's jitter source is the broadband ASD only (no orbital lines or
    # thruster events, which add ~6 % at 50 mHz through S_dws)
    jm = jitter_from_spec(spec).without_events()
    r = simulate(spec, duration_s="6h", config="nested", seed=2, nonlinear=False, jitter=jm)
    run = r.runs["nested"]["h"]
    s = lpsd(run.pointing_rad - run.pointing_rad.mean(), run.fs_hz, n_freq=60)
    pb = pointing_budget(NestedSystem(spec), "h")
    sel = (s.f_hz > 5e-3) & (s.f_hz < 0.1) & (s.n_averages >= 10)
    assert sel.sum() > 15
    pred = np.exp(np.interp(np.log(s.f_hz[sel]), np.log(pb.f_hz), np.log(pb.total)))
    ratio = s.psd[sel] / pred**2
    assert np.max(np.abs(ratio - 1) / s.relative_sigma()[sel]) < 5
    assert abs(np.mean(ratio) - 1) < 0.06


def test_exported_coefficients_replace_the_controllers(tmp_path):
    from nestdesign.export import CoefficientSet, LoopCoefficients, render_json

    cfg = {"h": paper_axis_config("h", fs_dws_hz=FS)}
    slow = cfg["h"].aocs_controller_sos.copy()
    slow[0, :3] *= 0.5  # half the AOCS gain
    cs = CoefficientSet({"h.aocs": LoopCoefficients("h.aocs", cfg["h"].fs_aocs_hz, "tustin", None, slow)}, {})
    p = tmp_path / "coefficients.json"
    p.write_text(render_json(cs))
    a = simulate(cfg, duration_s=3 * 3600, config="nested", seed=1, coefficients=str(p), nonlinear=False)
    b = simulate(cfg, duration_s=3 * 3600, config="nested", seed=1, nonlinear=False)
    assert a.provenance["axes"]["h"]["aocs_controller_sos"] == slow.tolist()
    # half the integrator gain: the SAA is suppressed less
    assert np.std(a.runs["nested"]["h"].saa_rad) > 1.2 * np.std(b.runs["nested"]["h"].saa_rad)
    bad = CoefficientSet({"h.dws": LoopCoefficients("h.dws", 10_000.0, "tustin", None, cfg["h"].dws_controller_sos)}, {})
    with pytest.raises(SimulationError, match="fs_hz"):
        simulate(cfg, duration_s=600, coefficients=bad)


@pytest.mark.slow
def test_shipped_spec_24h_done_when():
    """Issue 7 done-when on the shipped spec: 24 h, both configurations, the spec's 19.53 kHz."""
    r = simulate(str(SHIPPED), duration_s="24h", config="both", seed=0)
    for ax, m in r.to_json_dict()["axes"].items():
        assert m["pointing_improvement_db"] > 0, ax
        assert m["ttl_suppression_below_6mhz"] >= 10, ax
        assert m["ttl_suppression_below_0p45mhz"] >= 100, ax
        assert 5e-6 < m["saa_peak_rad"] < 80e-6, ax


def test_analyze_json_has_the_fsm_only_budget_beside_the_nested_one():
    """Issue 15.7: pointing.<axis>.fsm_only.rms_rad; FSM-only means the AOCS factors are open."""
    import warnings

    from nestdesign.analysis.core import analyze
    from nestdesign.lti.spectra import band_limited_rms
    from nestdesign.analysis.requirements import asd_function
    from nestdesign.spec import load_spec

    spec = load_spec(Path(__file__).resolve().parents[1] / "specs" / "grace-fo-nested.yaml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = analyze(spec, raw=False)
    d = res.to_dict()["pointing"]
    for ax in ("h", "v"):
        fo = res.pointing_fsm_only[ax]
        assert d[ax]["fsm_only"]["rms_rad"] == pytest.approx(fo.rms_rad, rel=1e-12)
        # dws_offset goes through [S.aocs, T.dws, dws_offset]: FSM-only it is the coupling times the source
        # ASD, to |T.dws - 1| (< 1e-3 below 0.1 Hz, physics sheet 3.3)
        src = spec.requirements.pointing.sources["dws_offset"]
        k = spec.simulation.dws_offset_coupling
        np.testing.assert_allclose(fo.contributions["dws_offset"], k * asd_function(src.asd, spec.base_dir())(fo.f_hz),
                                   rtol=1e-3)
        assert fo.rms_rad == pytest.approx(band_limited_rms(fo.f_hz, fo.total, *fo.rms_band_hz, method="powerlaw"), rel=1e-12)
        gain = 20 * np.log10(fo.rms_rad / res.pointing[ax].rms_rad)
        assert d[ax]["nested_vs_fsm_only_db"] == pytest.approx(gain, rel=1e-9)


def test_lab_spec_sets_the_measurement_chain_per_axis():
    from nestdesign.sim.from_spec import configs_from_spec

    path = Path(__file__).resolve().parents[1] / "specs" / "grace-fo-nested-lab.yaml"
    cfgs = configs_from_spec(path)
    k = load_spec(path).simulation.dws_offset_coupling  # per-axis dict in the lab spec
    assert set(k) == {"h", "v"} and k["h"] != k["v"]
    assert cfgs["h"].dws_offset_coupling == k["h"] and cfgs["v"].dws_offset_coupling == k["v"]
    f = np.array([3e-3, 0.1])
    np.testing.assert_allclose(cfgs["h"].environment_asd(f), 6e-8 * np.sqrt(1 + (3e-3 / f) ** 2), rtol=1e-12)
    assert cfgs["v"].qpr2_gain_error == 0.01 and not cfgs["v"].jitter_hexapod.is_linear
    with pytest.raises(Exception, match="dws_offset_coupling"):
        load_spec_dict({**_minimal_two_axis_dict(), "simulation": {"dws_offset_coupling": {"h": -1.0}}})


def _minimal_two_axis_dict():
    import yaml

    return yaml.safe_load((Path(__file__).resolve().parents[1] / "specs" / "single-loop.yaml").read_text())


@pytest.mark.parametrize("name", ["grace-fo-nested-lab.yaml", "grace-fo-nested.yaml"])
def test_budget_agrees_with_the_simulation_within_10_percent(name):
    """Issue 15.7: the analysis budget (every simulation source with its PSD and its path) vs the
    simulated out-of-loop pointing std, both configurations and axes, on the simulation's own band
    per axis (3 mHz .. its AOCS UGF).  24 h, seed 0; over seeds 0-4 the medians differ from the
    budget by < 3 % (docs/usage/simulate.md)."""
    from nestdesign.analysis.core import fsm_only_budgets, pointing_budget
    from nestdesign.analysis.loops import NestedSystem

    path = Path(__file__).resolve().parents[1] / "specs" / name
    spec = load_spec(path)
    res = simulate(path, duration_s="24h", config="both", seed=0)
    system = NestedSystem(spec)
    fso = fsm_only_budgets(spec)
    for ax in ("h", "v"):
        m = res.metrics[ax]
        lo, hi = m.band_hz
        nested = pointing_budget(system, ax).band_rms(lo, hi)
        fsm_only = fso[ax].band_rms(lo, hi)
        assert nested == pytest.approx(m.pointing_std_nested_rad, rel=0.10), ax
        assert fsm_only == pytest.approx(m.pointing_std_fsm_only_rad, rel=0.10), ax
        # and the nested-vs-FSM-only gain to 1 dB
        assert 20 * np.log10(fsm_only / nested) == pytest.approx(m.pointing_improvement_db, abs=1.0), ax
