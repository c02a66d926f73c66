"""Jitter synthesis (ASD, orbital lines, thruster events), file reading, hexapod nonlinearity."""

from __future__ import annotations

import numpy as np
import pytest

from nestdesign.errors import SimulationError
from nestdesign.sim.hexapod import HexapodModel, HexapodNonlinearity
from nestdesign.sim.jitter import JitterModel, grace_fo_jitter_asd, read_jitter_file, synthesize_jitter
from nestdesign.lti.spectra import lpsd


def test_asd_anchor_values_of_the_physics_sheet():
    f = np.array([1e-4, 1e-3, 1e-2, 1e-1])
    got = grace_fo_jitter_asd(f) * 1e6
    assert np.allclose(got, [447, 49.4, 4.5, 0.098], rtol=0.02)


def test_broadband_jitter_has_the_model_asd():
    jm = JitterModel().without_events()
    js = synthesize_jitter(jm, 4 * 86400, np.random.default_rng(0))
    assert js.angle_rad[0] == 0.0 and js.update_s == 1.0
    s = lpsd(js.angle_rad - js.angle_rad.mean(), 1.0, n_freq=60, f_min_hz=1e-3, f_max_hz=0.2)
    r = s.psd / grace_fo_jitter_asd(s.f_hz) ** 2
    assert abs(np.mean(r) - 1) < 0.05
    assert np.all(np.abs(r - 1) < 5 * s.relative_sigma())


def test_orbital_lines_and_thrusters():
    jm = JitterModel(asd=None, thruster_rate_per_day=0.0)
    js = synthesize_jitter(jm, 86400, np.random.default_rng(1))
    x = js.angle_rad
    # 10 lines of 100 urad / n: total rms sqrt(sum (A/n)^2 / 2)
    expect = np.sqrt(np.sum((100e-6 / np.arange(1, 11)) ** 2) / 2)
    assert np.std(x) == pytest.approx(expect, rel=0.03)
    jt = JitterModel(asd=None, n_lines=0, thruster_rate_per_day=500.0)
    a = synthesize_jitter(jt, 86400, np.random.default_rng(2)).angle_rad
    b = synthesize_jitter(jt, 86400, np.random.default_rng(2)).angle_rad
    assert np.array_equal(a, b)
    # each event: r t exp(-t/tau), peak r tau / e with r in 1-5 urad/s, tau = 100 s
    assert 1e-6 * 100 / np.e * 0.9 < np.max(np.abs(a)) < 500 * 5e-6 * 100 / np.e
    assert np.count_nonzero(np.abs(np.diff(a)) > 0) > 0.5 * a.size


def test_read_jitter_file(tmp_path):
    p = tmp_path / "att.csv"
    t = np.arange(0, 20, 0.5)
    p.write_text("# recorded\nt_s,h,v\n" + "\n".join(f"{a},{np.sin(a)},{np.cos(a)}" for a in t) + "\n")
    js = read_jitter_file(p, "v")
    assert js.t_s[-1] == 19.0 and js.angle_rad[0] == 0.0
    assert js.angle_rad[3] == pytest.approx(np.cos(3.0) - 1.0)
    with pytest.raises(SimulationError, match="expected columns"):
        read_jitter_file(p, "x")


def test_hexapod_nonlinearity_quantiser_backlash_rate_limit():
    q = HexapodNonlinearity(HexapodModel(0.5, quantum_rad=1.0), 1.0)
    assert [q.step(c) for c in (0.4, 0.6, 2.49, -1.6)] == [0.0, 1.0, 2.0, -2.0]
    b = HexapodNonlinearity(HexapodModel(0.5, backlash_rad=2.0), 1.0)
    assert [b.step(c) for c in (0.5, 1.5, 1.0, 0.0, -1.0)] == [0.0, 0.5, 0.5, 0.5, 0.0]
    r = HexapodNonlinearity(HexapodModel(0.5, rate_limit_rad_s=0.1), 2.0)
    assert [r.step(c) for c in (1.0, 1.0, 0.1)] == pytest.approx([0.2, 0.4, 0.2])
    assert HexapodModel(0.5).is_linear and not HexapodModel(0.5, quantum_rad=1e-6).is_linear
