"""Coupled axes (issue 15.3): both axes through the full 2x2 Matrix2 and its AOCS-side inverse."""

from __future__ import annotations

import numpy as np
import pytest

from nestdesign.models import lab
from nestdesign.sim.core import SimCache, simulate, simulate_axis, simulate_coupled
from nestdesign.sim.coupled import AxisCoupling
from nestdesign.sim.config import paper_axis_config
from nestdesign.sim.jitter import JitterModel, JitterSeries, synthesize_jitter

FS_LOW = 80e6 / 2**15


@pytest.fixture(scope="module")
def setup():
    cfgs = {a: paper_axis_config(a, fs_dws_hz=FS_LOW, noise=False) for a in ("h", "v")}
    jit = {a: synthesize_jitter(JitterModel(), 2500.0, np.random.default_rng(i)) for i, a in enumerate("hv")}
    return cfgs, jit


def test_diagonal_coupling_equals_the_per_axis_engine(setup):
    cfgs, jit = setup
    dec = AxisCoupling(("h", "v"), np.eye(2), np.diag([cfgs["h"].g_meas, cfgs["v"].g_meas]))
    cache = SimCache()
    out = simulate_coupled(cfgs, dec, jit, 2400.0, nested=True, noise="off", cache=cache)
    for ax in ("h", "v"):
        ref = simulate_axis(cfgs[ax], jit[ax], 2400.0, nested=True, noise="off", cache=cache)
        scale = np.max(np.abs(jit[ax].angle_rad))
        for name in ("pointing", "phi_m", "saa", "hexapod", "hexapod_target"):
            assert np.max(np.abs(getattr(out[ax], name) - getattr(ref, name))) <= 1e-12 * scale, (ax, name)


def test_exact_inverse_matrix_cancels_the_cross_coupling(setup):
    """With B = M^-1 the AOCS sees G C = I: jitter on h alone moves the v FSM by M_vh alpha_h but
    leaves the v attitude at rest, and h behaves as a decoupled loop of measurement gain 1; the
    diagonal approximation instead keeps g = B_hh M_hh = 0.9989 and ignores the v FSM motion."""
    cfgs, jit = setup
    cfgs = {a: c.linear() for a, c in cfgs.items()}
    M = lab.M_FSM_FROM_HEX
    cpl = AxisCoupling.from_matrices(("h", "v"), M, np.linalg.inv(M))
    np.testing.assert_allclose(cpl.G @ cpl.C, np.eye(2), atol=1e-14)
    only_h = {"h": jit["h"], "v": JitterSeries(jit["v"].t_s, np.zeros_like(jit["v"].angle_rad), jit["v"].update_s, "zero")}
    out = simulate_coupled(cfgs, cpl, only_h, 2400.0, nested=True, noise="off")
    a_h = np.max(np.abs(out["h"].saa))
    assert np.max(np.abs(out["v"].saa)) < 1e-4 * a_h
    # v FSM (normalised units) follows C_vh alpha_h at low frequency
    fsm_v = out["v"].phi_m
    np.testing.assert_allclose(fsm_v[200:], cpl.C[1, 0] * out["h"].saa[200:], atol=2e-3 * a_h)
    # h equals a decoupled run with g_meas = 1 ...
    from dataclasses import replace

    ref = simulate_axis(replace(cfgs["h"], aocs_gain=1.0 / cfgs["h"].m_fsm_from_hex), jit["h"], 2400.0,
                        nested=True, noise="off")
    assert np.max(np.abs(out["h"].saa - ref.saa)) < 2e-3 * a_h
    # ... and differs from the diagonal approximation by the off-diagonal product's share
    dec = simulate_coupled(cfgs, cpl.decoupled(), only_h, 2400.0, nested=True, noise="off")
    g_dec = cpl.decoupled().G[0, 0]
    assert g_dec == pytest.approx(1.0 - np.linalg.inv(M)[0, 1] * M[1, 0], rel=1e-12)
    assert np.max(np.abs(dec["v"].phi_m)) == 0.0
    diff = np.max(np.abs(dec["h"].saa - out["h"].saa))
    assert 1e-5 * a_h < diff < 0.05 * a_h


def test_simulate_paper_runs_coupled_by_default_and_decoupled_on_request():
    a = simulate("paper", duration_s=1200, config="nested", seed=2, inner_rate_hz=FS_LOW, noise="off", nonlinear=False)
    b = simulate("paper", duration_s=1200, config="nested", seed=2, inner_rate_hz=FS_LOW, noise="off", nonlinear=False,
                 decoupled=True)
    assert a.provenance["coupled"] is True and b.provenance["coupled"] is False
    x, y = a.runs["nested"]["v"].saa_rad, b.runs["nested"]["v"].saa_rad
    assert np.array_equal(a.runs["nested"]["v"].jitter_rad, b.runs["nested"]["v"].jitter_rad)
    assert 0 < np.max(np.abs(x - y)) < 0.2 * np.max(np.abs(y))


def test_measurement_chain_qpr2_environment_and_imperfect_jitter_hexapod():
    """Issue 15.4: QPR2 = (1 + g) eps + n + offset with one noise draw for every configuration;
    the lab environment enters the DWS path (written onto the pointing by T); HXP2 quantises."""
    from dataclasses import replace

    from nestdesign.sim.core import hxp2_angles
    from nestdesign.sim.hexapod import HexapodModel

    env = 50e-9
    cfg = replace(paper_axis_config("h", fs_dws_hz=FS_LOW, noise=False), qpr2_gain_error=0.02,
                  qpr2_offset_rad=1e-7, qpr2_noise_asd=lambda f: np.full(np.shape(f), 5e-9),
                  environment_asd=lambda f: np.full(np.shape(f), env),
                  jitter_hexapod=HexapodModel(0.774, 0.1, 1e-6, 0.0, None))
    r = simulate({"h": cfg}, duration_s=7200, config="both", seed=5)
    a, b = r.runs["fsm-only"]["h"], r.runs["nested"]["h"]
    np.testing.assert_allclose(a.qpr2_rad - b.qpr2_rad, 1.02 * (a.pointing_rad - b.pointing_rad), atol=1e-18)
    assert abs(np.mean(a.qpr2_rad - 1.02 * a.pointing_rad) - 1e-7) < 2e-9
    # the environment floor: T_dws ~ 1 far below the DWS UGF, so the pointing ASD ~ env at 0.1-0.5 Hz
    s = r.spectra["nested"]["pointing.h"]
    sel = (s.f_hz > 0.1) & (s.f_hz < 0.5)
    assert np.median(s.asd[sel]) == pytest.approx(np.hypot(env * 1.02, 5e-9), rel=0.15)
    # HXP2 moves to the quantiser grid
    jit = synthesize_jitter(JitterModel(), 300.0, np.random.default_rng(0))
    q = hxp2_angles(cfg, jit) / 1e-6
    assert np.allclose(q, np.round(q), atol=1e-9) and not np.allclose(q * 1e-6, jit.angle_rad)


def test_measured_attitude_is_matrix2_times_the_fsm_angles_and_tracks_the_bench(setup):
    """The paper's attitude estimate B gamma: exactly B @ (M_jj phi_m,j), and (B = M^-1, noise off) the
    true bench attitude to the DWS loop's tracking error."""
    from nestdesign.sim.core import measured_attitude

    cfgs, jit = setup
    cpl = AxisCoupling.from_matrices(("h", "v"), lab.M_FSM_FROM_HEX, lab.M_HEX_FROM_FSM)
    out = simulate_coupled(cfgs, cpl, jit, 2400.0, nested=False, noise="off")
    att = measured_attitude(cfgs, out, cpl)
    gamma = np.vstack([out[a].phi_m * cfgs[a].m_fsm_from_hex for a in ("h", "v")])
    ref = np.linalg.inv(np.asarray(lab.M_FSM_FROM_HEX, float)) @ gamma
    for i, a in enumerate(("h", "v")):
        np.testing.assert_allclose(att[a], ref[i], rtol=0, atol=1e-15 * np.max(np.abs(ref[i])))
        # FSM-only: the bench follows the jitter; the estimate recovers it (|S_dws| ~ 1e-2 at 1 Hz)
        err = np.max(np.abs(att[a] - out[a].saa)) / np.max(np.abs(out[a].saa))
        assert err < 2e-3, (a, err)
    # without a coupling the diagonal: gamma_j / M_jj = phi_m,j
    dec = measured_attitude(cfgs, out, None)
    for a in ("h", "v"):
        np.testing.assert_array_equal(dec[a], out[a].phi_m)


def test_ttl_uses_the_measured_or_the_bench_attitude():
    """requirements.ttl.attitude: ``measured`` (the paper: Matrix2 x FSM angles) or ``bench`` (true)."""
    from nestdesign.sim.core import TtlCoefficients

    for which, field in (("measured", "attitude_meas_rad"), ("bench", "saa_rad")):
        ttl = TtlCoefficients(attitude=which)
        r = simulate("paper", duration_s=1200, config="nested", seed=2, inner_rate_hz=FS_LOW, ttl=ttl)
        for ax in ("h", "v"):
            run = r.runs["nested"][ax]
            np.testing.assert_array_equal(run.lps_part_m, ttl.part(ax, getattr(run, field)))
        assert r.provenance["ttl"]["attitude"] == which
    with pytest.raises(ValueError, match="measured"):
        TtlCoefficients(attitude=True)
