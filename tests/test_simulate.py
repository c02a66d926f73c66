"""Multirate simulation: engine exactness, per-sample reference, discretisation, frequency-domain consistency."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy import signal

from nestdesign.errors import SimulationError
from nestdesign.sim.hexapod import HexapodModel, HexapodNonlinearity
from nestdesign.sim.jitter import JitterModel, JitterSeries, synthesize_jitter
from nestdesign.sim.discrete import build_closed_dws_loop, cic_decimate, cic_kernel
from nestdesign.sim.noise import white_noise_fullrate
from nestdesign.sim.core import (
    AxisSimConfig,
    aocs_loop_response,
    paper_axis_config,
    parse_duration,
    simulate,
    simulate_axis,
)
from nestdesign.lti.sos import sos_response
from nestdesign.lti.spectra import lpsd
from nestdesign.lti.zpk import Zpk

FS_LOW = 80e6 / 2**15  # 2441.4 Hz, R = 1024 -> the AOCS rate 2.384 Hz


def _white(level):
    return lambda f: np.full(np.shape(f), level)


@pytest.fixture(scope="module")
def jit20():
    return synthesize_jitter(JitterModel(), 1300.0, np.random.default_rng(7))


def test_event_engine_matches_fullrate_engine_with_nonlinearity(jit20):
    cfg = paper_axis_config("h", fs_dws_hz=FS_LOW, dws_offset_coupling=2e-3)
    cfg = cfg.with_noise(_white(3e-9), _white(3e-9))
    assert not cfg.hexapod.is_linear
    a = simulate_axis(cfg, jit20, 1200.0, engine="events", noise="fullrate", rng=np.random.default_rng(5))
    b = simulate_axis(cfg, jit20, 1200.0, engine="fullrate", noise="fullrate", rng=np.random.default_rng(5))
    scale = np.max(np.abs(jit20.angle_rad))
    for name in ("pointing", "phi_m", "saa", "hexapod", "jitter", "hexapod_target"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape
        assert np.max(np.abs(x - y)) <= 1e-12 * scale, name
    # the pointing error itself (nrad) agrees to 1e-10 of its own size
    assert np.max(np.abs(a.pointing - b.pointing)) <= 1e-10 * np.max(np.abs(b.pointing))
    # the nonlinearity acted: targets sit on the 2.5 urad grid and the SAA was reduced
    q = a.hexapod_target / 2.5e-6
    assert np.allclose(q, np.round(q), atol=1e-6)
    assert np.max(np.abs(a.saa)) < 0.5 * np.max(np.abs(a.jitter))


def _per_sample_reference(cfg: AxisSimConfig, jitter: JitterSeries, K: int, nd, na):
    """Sample-by-sample loop built from the blocks (controller, delay, plant), not from S/T."""
    fs, R = cfg.fs_dws_hz, cfg.decimation
    T = 1.0 / fs
    pz = cfg.ass_closed_loop
    d = int(round(pz.delay_s * fs))
    num, den = signal.zpk2tf(pz.zeros, pz.poles, pz.k)
    Ad, Bd, Cd, _, _ = signal.cont2discrete(signal.tf2ss(num, den), T, method="zoh")
    xp = np.zeros(Ad.shape[0])
    cb = signal.sos2tf(cfg.dws_controller_sos)
    cz = np.zeros(max(len(cb[0]), len(cb[1])) - 1)
    ubc = [0.0] * cfg.computation_delay_samples  # computation delay on v
    ubd = [0.0] * d  # plant (inner loop) delay on its input
    h = cic_kernel(R, cfg.cic_order)
    hist = np.zeros(h.size)
    rho_j = math.exp(-1 / (fs * cfg.jitter_hexapod.tau_m_s))
    rho_h = math.exp(-1 / (fs * cfg.hexapod.tau_m_s))
    dh = int(round(cfg.hexapod.delay_s * fs))
    ev = {int(round((i * jitter.update_s + cfg.jitter_hexapod.delay_s) * fs)): jitter.angle_rad[i]
          for i in range(1, jitter.angle_rad.size)}
    th_j = th_h = tgt_j = tgt_h = 0.0
    pending = {}
    ctrl_a = signal.sos2tf(cfg.aocs_controller_sos)
    az = np.zeros(len(ctrl_a[1]) - 1)
    nl = HexapodNonlinearity(cfg.hexapod, R / fs)
    eps_k, saa_hist, saa_k = np.zeros(K), np.zeros(h.size), np.zeros(K)
    eps_hist = np.zeros(h.size)
    for n in range((K - 1) * R + 1):
        if n > 0:  # lag updates with the targets in force at n-1
            th_j = rho_j * th_j + (1 - rho_j) * tgt_j
            th_h = rho_h * th_h + (1 - rho_h) * tgt_h
        tgt_j = ev.get(n, tgt_j)
        tgt_h = pending.pop(n, tgt_h)
        alpha = th_j - th_h
        y = float((Cd @ xp)[0])  # plant output (strictly proper)
        eps = alpha - y
        e = (1 + cfg.dws_offset_coupling) * alpha - y + nd[n]
        v, cz = signal.lfilter(cb[0], cb[1], [e], zi=cz)
        ubc.append(float(v[0]))
        ubd.append(ubc.pop(0) - na[n])
        xp = Ad @ xp + Bd[:, 0] * ubd.pop(0)
        phi = alpha - eps + na[n]
        hist = np.roll(hist, -1); hist[-1] = phi
        eps_hist = np.roll(eps_hist, -1); eps_hist[-1] = eps
        saa_hist = np.roll(saa_hist, -1); saa_hist[-1] = alpha
        if n % R == 0:
            k = n // R
            yk = cfg.g_meas * float(np.dot(h[::-1], hist))
            eps_k[k] = float(np.dot(h[::-1], eps_hist))
            saa_k[k] = float(np.dot(h[::-1], saa_hist))
            c, az = signal.lfilter(ctrl_a[0], ctrl_a[1], [yk], zi=az)
            pending[n + dh] = nl.step(float(c[0]))
    return eps_k, saa_k


def test_fullrate_engine_matches_per_sample_block_diagram():
    fs = 2000.0
    cfg = paper_axis_config("v", fs_dws_hz=fs)
    ass = Zpk([], [-2 * np.pi * 232.0], 2 * np.pi * 232.0, 1.0e-3)  # 2 whole samples of delay
    cfg = replace(cfg, ass_closed_loop=ass, decimation=839, dws_offset_coupling=1e-3,
                  aocs_controller_sos=paper_axis_config("v", fs_dws_hz=fs).aocs_controller_sos)
    jit = synthesize_jitter(JitterModel(), 80.0, np.random.default_rng(3))
    K = 30
    rng = np.random.default_rng(9)
    nd, na = white_noise_fullrate(3e-9, 6e-9, fs, (K - 1) * cfg.decimation + 1, rng)
    eps_ref, saa_ref = _per_sample_reference(cfg, jit, K, nd, na)
    out = simulate_axis(cfg.with_noise(_white(3e-9), _white(6e-9 * abs(cfg.m_fsm_from_hex))), jit,
                        K / cfg.fs_aocs_hz, engine="fullrate", noise="fullrate", rng=np.random.default_rng(9))
    assert out.pointing.size == K
    assert np.max(np.abs(out.saa - saa_ref)) <= 1e-12 * np.max(np.abs(jit.angle_rad))
    assert np.max(np.abs(out.pointing - eps_ref)) <= 1e-9 * np.max(np.abs(eps_ref))


def test_fractional_delay_zoh_plant_matches_continuous_model():
    fs = 10_000.0
    ass = paper_axis_config("h", fs_dws_hz=fs).ass_closed_loop  # 274 us: 2.74 samples
    loop = build_closed_dws_loop(ass, np.array([[0.0, 0.0, 0.0, 1.0, 0.0, 0.0]]) + [[1e-9, 0, 0, 0, 0, 0]], fs, 0)
    # with a negligible controller, L = C P: compare P(z) from the loop factors to the continuous model
    f = np.array([1.0, 10.0, 50.0, 100.0])
    p_disc = loop.open_loop(f) / 1e-9
    hold = np.exp(-1j * np.pi * f / fs) * np.sinc(f / fs)  # ZOH equivalent of the sampled input
    p_cont = ass.response(f) * hold
    assert np.allclose(p_disc, p_cont, rtol=2e-3)
    assert abs(p_disc[0] / p_cont[0] - 1) < 1e-5  # ZOH aliasing terms ~ 1e-6


def test_closed_loop_margins_match_the_paper_loop():
    cfg = paper_axis_config("h", fs_dws_hz=80e6 / 2**12)
    loop = build_closed_dws_loop(cfg.ass_closed_loop, cfg.dws_controller_sos, cfg.fs_dws_hz, 1)
    f = np.linspace(80, 150, 20001)
    mag = np.abs(loop.open_loop(f))
    fc = f[np.argmin(np.abs(mag - 1))]
    assert fc == pytest.approx(112.77, rel=0.01)  # the sheet's 125 us split keeps the UGF
    pm = 180 + np.degrees(np.angle(loop.open_loop(np.array([fc]))[0]))
    assert pm == pytest.approx(65.77, abs=1.5)


def test_cic_decimate_against_direct_convolution():
    rng = np.random.default_rng(0)
    R, N, K = 16, 3, 40
    x = rng.standard_normal((K - 1) * R + 1)
    h = cic_kernel(R, N)
    assert h.sum() == pytest.approx(1.0)
    full = np.convolve(x, h)
    assert np.allclose(cic_decimate(x, h, R, K), full[: (K - 1) * R + 1 : R], rtol=1e-13, atol=1e-15)


def _aocs_prediction(cfg, f, asd_j):
    """Predicted SAA ASD at the output: CIC * 1 Hz ZOH * jitter lag * ASD_J / |1 + L_aocs|."""
    fs, R, N = cfg.fs_dws_hz, cfg.decimation, cfg.cic_order
    x = np.pi * f / fs
    hcic = np.abs(np.sin(R * x) / (R * np.sin(x))) ** N
    jl = np.abs(np.sinc(f * cfg.jitter_update_s)) / np.abs(1 + 2j * np.pi * f * cfg.jitter_hexapod.tau_m_s)
    return hcic * jl * asd_j(f) / np.abs(1 + aocs_loop_response(cfg, f))


def _zcheck(spec, pred, sel, zmax=5.0, mean_tol=0.05):
    r = spec.psd[sel] / pred[sel] ** 2
    z = (r - 1) / spec.relative_sigma()[sel]
    assert np.max(np.abs(z)) < zmax, (np.max(np.abs(z)), spec.f_hz[sel][np.argmax(np.abs(z))])
    assert abs(np.mean(r) - 1) < mean_tol


def test_linear_case_matches_frequency_domain_budget():
    cfg = paper_axis_config("h", fs_dws_hz=FS_LOW, nonlinear=False, noise=False, dws_offset_coupling=1e-3)
    jm = JitterModel().without_events()
    dur = 6 * 3600.0
    js = synthesize_jitter(jm, dur + 5, np.random.default_rng(21))
    out = simulate_axis(cfg, js, dur, nested=True, noise="off")
    fo = out.fs_hz
    s_saa = lpsd(out.saa - out.saa.mean(), fo, n_freq=80)
    s_eps = lpsd(out.pointing - out.pointing.mean(), fo, n_freq=80)
    f = s_saa.f_hz
    pred_saa = _aocs_prediction(cfg, f, jm.asd)
    loop = build_closed_dws_loop(cfg.ass_closed_loop, cfg.dws_controller_sos, cfg.fs_dws_hz, 1, 1e-3)
    pred_eps = pred_saa * np.abs(sos_response(loop.Sa, f, cfg.fs_dws_hz))
    sel = (f > 1e-3) & (f < 0.15) & (s_saa.n_averages >= 10)  # aliasing of the sampled loop neglected
    assert sel.sum() > 25
    _zcheck(s_saa, pred_saa, sel)
    _zcheck(s_eps, pred_eps, sel)
    # the AOCS suppresses the SAA below its UGF (|S_aocs| ~ 0.085 at 6 mHz)
    i6 = np.argmin(np.abs(f - 6e-3))
    fsm_only = simulate_axis(cfg, js, dur, nested=False, noise="off")
    s0 = lpsd(fsm_only.saa - fsm_only.saa.mean(), fo, n_freq=80)
    assert s_saa.asd[i6] / s0.asd[i6] == pytest.approx(0.085, rel=0.25)


def test_noise_synthesis_matches_budget_and_fullrate_noise():
    cfg = paper_axis_config("v", fs_dws_hz=FS_LOW, nonlinear=False)
    loop = build_closed_dws_loop(cfg.ass_closed_loop, cfg.dws_controller_sos, cfg.fs_dws_hz, 1)
    zero = JitterSeries(np.arange(20000.0), np.zeros(20000), 1.0, "zero")
    m = abs(cfg.m_fsm_from_hex)
    for noise, c, dur in (("synth", cfg, 4 * 3600.0), ("fullrate", cfg.with_noise(_white(3e-9), _white(3e-9)), 5400.0)):
        out = simulate_axis(c, zero, dur, nested=False, noise=noise, rng=np.random.default_rng(2))
        s = lpsd(out.pointing, out.fs_hz, n_freq=60)
        f = s.f_hz
        x = np.pi * f / c.fs_dws_hz
        hc = np.abs(np.sin(c.decimation * x) / (c.decimation * np.sin(x))) ** c.cic_order
        pd = c.dws_noise_asd(f) ** 2
        pa = (c.ass_noise_asd(f) / m) ** 2
        pred = hc * np.sqrt(np.abs(sos_response(loop.Tn, f, c.fs_dws_hz)) ** 2 * pd
                            + np.abs(sos_response(loop.SP, f, c.fs_dws_hz)) ** 2 * pa)
        sel = (f > 5e-3) & (f < 0.6) & (s.n_averages >= 10)  # LPSD leakage bias on the 1/f^2 part below
        _zcheck(s, pred, sel)


def test_simulate_both_reproduces_the_papers_qualitative_results():
    r = simulate("paper", duration_s="6h", config="both", seed=3, inner_rate_hz=FS_LOW)
    js = r.to_json_dict()
    assert set(js["axes"]) == {"h", "v"} and js["seed"] == 3 and js["schema"] == "nestdesign-simulation"
    for ax in ("h", "v"):
        m = js["axes"][ax]
        assert m["pointing_std_nested_rad"] < m["pointing_std_fsm_only_rad"]
        assert m["pointing_improvement_db"] > 0
        assert m["ttl_suppression_below_6mhz"] >= 10
        # 6 h leave only a few averages below 0.45 mHz; the paper's >= 100x is checked on 24 h
        # (test_simulate_spec.py::test_shipped_spec_24h_done_when, marked slow)
        assert m["ttl_suppression_below_0p45mhz"] >= 30
        assert 5e-6 < m["saa_peak_rad"] < 80e-6
    assert js["ttl_total"]["ttl_suppression_below_6mhz"] >= 10
    # fsm-only SAA follows the jitter; both configs saw the same jitter
    for ax in ("h", "v"):
        a, b = r.runs["fsm-only"][ax], r.runs["nested"][ax]
        assert np.array_equal(a.jitter_rad, b.jitter_rad)
        assert np.allclose(a.saa_rad, a.jitter_rad, atol=1e-15)
    lps = r.lps_m["nested"]
    ttl = r.provenance["ttl"]
    ah, av = r.runs["nested"]["h"].saa_rad, r.runs["nested"]["v"].saa_rad
    assert np.allclose(lps, ttl["a1_m_per_rad"] * ah + ttl["a2_m_per_rad2"] * ah**2
                       + ttl["b1_m_per_rad"] * av + ttl["b2_m_per_rad2"] * av**2)


def test_seed_determinism_and_errors():
    h = {"h": paper_axis_config("h", fs_dws_hz=FS_LOW)}
    a = simulate(h, duration_s=600, config="nested", seed=4)
    b = simulate(dict(h), duration_s=600, config="nested", seed=4)
    c = simulate(h, duration_s=600, config="nested", seed=5)
    assert np.array_equal(a.runs["nested"]["h"].pointing_rad, b.runs["nested"]["h"].pointing_rad)
    assert not np.array_equal(a.runs["nested"]["h"].pointing_rad, c.runs["nested"]["h"].pointing_rad)
    with pytest.raises(SimulationError, match="config"):
        simulate("paper", duration_s=600, config="nest")
    with pytest.raises(SimulationError, match="duration"):
        parse_duration("3 fortnights")
    assert parse_duration("24h") == 86400 and parse_duration("90min") == 5400 and parse_duration(12) == 12
    with pytest.raises(SimulationError, match="white"):
        simulate_axis(paper_axis_config("h", fs_dws_hz=FS_LOW), synthesize_jitter(JitterModel(), 700, np.random.default_rng(0)),
                      600, noise="fullrate")
    with pytest.raises(SimulationError, match="unstable"):
        cfg = paper_axis_config("h", fs_dws_hz=FS_LOW)
        build_closed_dws_loop(cfg.ass_closed_loop, cfg.dws_controller_sos * [[40, 40, 40, 1, 1, 1]], FS_LOW, 1)
    with pytest.raises(SimulationError, match="tau_m_s"):
        HexapodModel(0.0)


def test_streamed_fullrate_noise_equals_one_shot_filtering():
    from nestdesign.sim.noise import fullrate_noise_outputs

    cfg = paper_axis_config("v", fs_dws_hz=FS_LOW)
    loop = build_closed_dws_loop(cfg.ass_closed_loop, cfg.dws_controller_sos, cfg.fs_dws_hz, 1)
    R, K = cfg.decimation, 23
    nd, na = white_noise_fullrate(3e-9, 5e-9, FS_LOW, (K - 1) * R + 1, np.random.default_rng(8))
    e = signal.sosfilt(loop.Tn, nd) + signal.sosfilt(loop.SP, na)
    h = cic_kernel(R, 4)
    ye, yp = fullrate_noise_outputs(loop, 3e-9, 5e-9, R, 4, K, np.random.default_rng(8), chunk_blocks=3)
    assert np.allclose(ye, cic_decimate(e, h, R, K), rtol=1e-12, atol=1e-24)
    assert np.allclose(yp, cic_decimate(na - e, h, R, K), rtol=1e-12, atol=1e-24)


@pytest.mark.parametrize("engine,noise", [("events", "synth"), ("events", "fullrate"), ("fullrate", "fullrate")])
def test_both_configurations_see_the_identical_noise_sample_path(monkeypatch, engine, noise):
    """Issue 15.2: FSM-only and nested runs of one simulate() call get the same noise draw."""
    import nestdesign.sim.runs as core  # where the axis runner calls the engines

    seen: list[tuple] = []
    real_events, real_full = core.run_events, core.run_fullrate

    def rec_events(*a, **k):
        seen.append((np.array(a[-2]), np.array(a[-1])))
        return real_events(*a, **k)

    def rec_full(*a, **k):
        seen.append((np.array(a[-2]), np.array(a[-1])))
        return real_full(*a, **k)

    monkeypatch.setattr(core, "run_events", rec_events)
    monkeypatch.setattr(core, "run_fullrate", rec_full)
    cfg = paper_axis_config("h", fs_dws_hz=FS_LOW)
    if noise == "fullrate":
        cfg = cfg.with_noise(_white(3e-9), _white(4e-9))
    simulate({"h": cfg}, duration_s=400, config="both", seed=11, engine=engine, noise=noise)
    assert len(seen) == 2
    (a1, a2), (b1, b2) = seen
    for x, y in ((a1, b1), (a2, b2)):
        assert np.std(x) > 0
        assert np.array_equal(x, y)
        assert np.corrcoef(x, y)[0, 1] == pytest.approx(1.0, abs=1e-15)


def test_noise_synthesis_nyquist_bin_has_half_a_bin_of_variance():
    """Issue 15.2: var = sum_k P df with the Nyquist bin counted half (one-sided PSD)."""
    from nestdesign.lti.spectra import gaussian_noise_from_psd

    n, fs, P = 8, 2.0, 3.0
    rng = np.random.default_rng(1)
    draws = np.array([gaussian_noise_from_psd(lambda f: np.full(f.shape, P), n, fs, rng) for _ in range(40000)])
    expected = P * fs / n * (n / 2 - 1 + 0.5)  # 0.4375 P fs; the old code gave 0.5 P fs
    assert np.allclose(draws.mean(axis=1), 0.0, atol=1e-12)  # no DC bin
    assert np.mean(draws**2) == pytest.approx(expected, rel=0.02)
    # the Nyquist bin alone
    only_nyq = np.array([gaussian_noise_from_psd(lambda f: np.where(f == fs / 2, P, 0.0), n, fs, rng)
                         for _ in range(40000)])
    assert np.mean(only_nyq**2) == pytest.approx(P * fs / n / 2, rel=0.03)


def test_seeds_report_median_and_16_84_percent_of_the_single_runs():
    """Issue 15.6: seeds=N gives each headline metric as median and 16-84 % over N realisations."""
    h = {"h": paper_axis_config("h", fs_dws_hz=FS_LOW)}
    r = simulate(h, duration_s=900, config="both", seed=7, seeds=3)
    singles = [simulate(h, duration_s=900, config="both", seed=s).metrics["h"] for s in (7, 8, 9)]
    st = r.to_json_dict()["seeds"]
    assert st["n"] == 3 and st["seeds"] == [7, 8, 9]
    vals = [m.pointing_std_nested_rad for m in singles]
    got = st["axes"]["h"]["pointing_std_nested_rad"]
    assert got["median"] == pytest.approx(np.median(vals), rel=1e-12)
    assert got["p16"] == pytest.approx(np.percentile(vals, 16), rel=1e-12)
    assert got["p84"] == pytest.approx(np.percentile(vals, 84), rel=1e-12)
    assert got["p16"] <= got["median"] <= got["p84"]
    # the returned runs are those of the first seed
    assert r.metrics["h"].pointing_std_nested_rad == pytest.approx(vals[0], rel=1e-12)
    with pytest.raises(SimulationError, match="seeds"):
        simulate(h, duration_s=900, seeds=0)


def test_seed_workers_do_not_change_the_results():
    """run_seeds: the same realisations, in order, whether run in 1 or 2 processes."""
    h = {"h": paper_axis_config("h", fs_dws_hz=FS_LOW)}
    one = simulate(h, duration_s=900, config="both", seed=3, seeds=2, workers=1)
    two = simulate(h, duration_s=900, config="both", seed=3, seeds=2, workers=2)
    assert one.provenance["seed_workers"] == 1 and two.provenance["seed_workers"] == 2
    assert one.to_json_dict()["seeds"] == two.to_json_dict()["seeds"]
    for c in ("fsm-only", "nested"):
        np.testing.assert_array_equal(one.runs[c]["h"].qpr2_rad, two.runs[c]["h"].qpr2_rad)
    with pytest.raises(SimulationError, match="workers"):
        simulate(h, duration_s=900, seeds=2, workers=0)


def test_run_seeds_falls_back_to_one_process_for_unpicklable_arguments():
    from nestdesign.sim.result import run_seeds

    def fn(what, seed, **kw):  # a local function cannot be sent to a worker process
        return (what, seed, kw)

    res, used = run_seeds(fn, "x", [4, 5, 6], {"k": 1}, workers=2)
    assert used == 1 and res == [("x", 4, {"k": 1}), ("x", 5, {"k": 1}), ("x", 6, {"k": 1})]


def test_ttl_crossover_is_where_two_power_laws_meet():
    from types import SimpleNamespace

    from nestdesign.sim.core import ttl_crossover_hz

    def Spectrum(f, asd):  # the function reads f_hz and asd only
        return SimpleNamespace(f_hz=f, asd=asd)

    f = np.geomspace(1e-4, 1.0, 37)
    fo = Spectrum(f, 1e-9 * (f / 1e-3) ** -1.0)
    ne = Spectrum(f, 1e-11 * (f / 1e-3) ** 1.5)  # equal where (f/1e-3)^2.5 = 100: f = 6.31 mHz
    # log-log interpolation is exact for power laws
    assert ttl_crossover_hz(fo, ne, f_min_hz=1e-3) == pytest.approx(1e-3 * 100 ** (1 / 2.5), rel=1e-12)
    assert ttl_crossover_hz(fo, ne, f_min_hz=0.01) is None  # nested stays above: no further crossing
    assert ttl_crossover_hz(fo, Spectrum(f, fo.asd / 10), f_min_hz=1e-3) is None


# today's fit of the shipped v-axis DWS sweep (`python plants/fit_examples.py`): a real RHP zero
# at 35 kHz (beyond Nyquist), a 2.5 kHz pole and 244 us of delay, closed by the spec's integrator
FIT_V_ASS = Zpk(np.array([-120.1042284743885 + 8166.395359381258j, -120.1042284743885 - 8166.395359381258j,
                          222599.86739883956 + 0j]),
                np.array([-1302.0462187214403 + 0j, -2703.5041642363362 + 6864.681940161775j,
                          -2703.5041642363362 - 6864.681940161775j, -234.95178536052234 + 8185.764082519702j,
                          -234.95178536052234 - 8185.764082519702j, -15759.775463626831 + 0j]),
                -5044673954.732861, delay_s=0.00024430462586588395)
FIT_V_SOS = np.array([[0.017371039841218565, 0.017371039841218565, 0.0, 1.0, -1.0, 0.0]])


def test_closed_dws_loop_of_a_refitted_plant_with_the_offset_coupling():
    # the S numerator 1 - c L has a root next to the integrator at z = 1 (|L| = 1/c there); from
    # eigenvalues alone it was good to 3e-7 and the loop's self-check refused it.  Polished, S and T
    # equal the open loop's factored form to 1e-9 (reference computed here independently)
    fs, c = 19531.25, 1e-4
    loop = build_closed_dws_loop(FIT_V_ASS, FIT_V_SOS, fs, 0, c)
    f = np.geomspace(1e-3, 0.45 * fs, 300)
    L = loop.open_loop(f)
    np.testing.assert_allclose(sos_response(loop.Sa, f, fs), (1 - c * L) / (1 + L), rtol=1e-9)
    np.testing.assert_allclose(sos_response(loop.Tn, f, fs), -L / (1 + L), rtol=1e-9)
    assert np.all(np.abs(loop.poles_z) < 1)


def test_polish_feedback_roots_against_50_digit_roots():
    import mpmath

    from nestdesign.lti.stability import DiscreteZpk, closed_loop_poles, polish_feedback_roots

    # an integrator at z = 1, a slow real pole and a resonance; -c k: the roots of 1 - c L
    zeros = np.array([0.9, 0.5 + 0.6j, 0.5 - 0.6j])
    poles = np.array([1.0, 0.999, 0.95 + 0.2j, 0.95 - 0.2j, 0.0])
    for k in (2e-3, -2e-3):  # the closed loop, and the zeros of 1 - L
        approx = closed_loop_poles(DiscreteZpk(zeros, poles, k, 1.0))[0]
        got = polish_feedback_roots(approx, zeros, poles, k)
        mpmath.mp.dps = 50
        d = [mpmath.mpf(1)]
        for r in poles:  # prod(x - p) + k prod(x - z), coefficients in 50 digits
            d = [a - mpmath.mpc(r) * b for a, b in zip(d + [0], [0] + d)]
        n = [mpmath.mpf(k)]
        for r in zeros:
            n = [a - mpmath.mpc(r) * b for a, b in zip(n + [0], [0] + n)]
        n = [0] * (len(d) - len(n)) + n
        ref = np.array([complex(x) for x in mpmath.polyroots([a + b for a, b in zip(d, n)], maxsteps=200, extraprec=200)])
        for r in got:
            assert np.min(np.abs(ref - r)) <= 1e-13 * max(1.0, abs(r))
        assert polish_feedback_roots(ref, zeros, poles, k) == pytest.approx(ref, abs=1e-15)  # exact roots stay
