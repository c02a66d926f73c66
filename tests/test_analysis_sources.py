"""Expected spectra of the simulation's sources (issue 15.7): analysis/sources.py vs independent references."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from nestdesign.analysis.requirements import asd_function
from nestdesign.analysis.sources import LineSet, orbital_lines, path_factor_value, source_spectrum, thruster_psd
from nestdesign.errors import SpecError
from nestdesign.sim.jitter import JitterModel, synthesize_jitter
from nestdesign.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "specs" / "grace-fo-nested-lab.yaml"


def test_thruster_psd_matches_the_welch_psd_of_a_simulated_poisson_train():
    """Campbell's theorem vs the simulator's own thruster events (30 days, ~9000 events)."""
    rate, step, tau = 300.0, (1e-6, 5e-6), 100.0
    jm = JitterModel(asd=None, n_lines=0, thruster_rate_per_day=rate, thruster_rate_step_rad_s=step,
                     thruster_damping_s=tau)
    x = synthesize_jitter(jm, 30 * 86400.0, np.random.default_rng(3)).angle_rad
    f, p = signal.welch(x, fs=1.0, nperseg=8192, detrend="constant")
    expected = thruster_psd(f, rate, step, tau)
    # the flat part below 1/(2 pi tau) and two decades of the f^-4 roll-off, in 8 log bands
    edges = np.geomspace(3e-4, 3e-2, 9)
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        sel = (f >= lo) & (f < hi)
        assert np.mean(p[sel]) == pytest.approx(np.mean(expected[sel]), rel=0.12), (lo, hi)
    # total variance: lambda E[r^2] tau^3 / 4 (integral of (r t e^{-t/tau})^2), independent of the PSD
    er2 = (step[0] ** 2 + step[0] * step[1] + step[1] ** 2) / 3
    assert np.var(x) == pytest.approx(rate / 86400 * er2 * tau**3 / 4, rel=0.1)


def test_thruster_psd_closed_form_values():
    # DC: 2 lambda E[r^2] tau^4; one decade above the corner: 1/(1 + (2 pi f tau)^2)^2
    lam, er2 = 100 / 86400, (2e-6**2 + 2e-6 * 4e-6 + 4e-6**2) / 3
    assert thruster_psd(0.0, 100, (2e-6, 4e-6), 50.0) == pytest.approx(2 * lam * er2 * 50.0**4, rel=1e-14)
    f = 10 / (2 * np.pi * 50.0)
    assert thruster_psd(f, 100, (2e-6, 4e-6), 50.0) / thruster_psd(0.0, 100, (2e-6, 4e-6), 50.0) \
        == pytest.approx(1 / 101**2, rel=1e-12)


def test_orbital_line_powers_are_the_mean_square_of_the_synthesised_lines():
    jm = JitterModel(asd=None, thruster_rate_per_day=0.0, orbital_line_amplitude_rad=100e-6, n_lines=10)
    x = synthesize_jitter(jm, 200 * 86400.0, np.random.default_rng(5)).angle_rad
    ls = orbital_lines(100e-6, jm.orbital_frequency_hz, 10)
    total = ls.power_in(0.0, 1.0)
    assert total == pytest.approx(sum((100e-6 / n) ** 2 / 2 for n in range(1, 11)), rel=1e-14)
    # the series is referenced to its first sample: its variance is the lines' power (200 days: 1.9 % of a
    # line-1 period left over at most)
    assert np.var(x) == pytest.approx(total, rel=0.01)
    # band selection and a gain per line: only n = 3..5 in [0.5, 0.9] mHz
    g = np.arange(1, 11, dtype=float)
    assert ls.power_in(0.5e-3, 0.9e-3, gain=g) == pytest.approx(
        sum((n * 100e-6 / n) ** 2 / 2 for n in (3, 4, 5)), rel=1e-14)
    assert orbital_lines(1e-6, 1e-3, 0).power_in(0, 1) == 0.0


def test_source_spectrum_parts_read_the_simulation_section():
    spec = load_spec(LAB)
    sim = spec.simulation
    f = np.geomspace(1e-4, 1.0, 50)

    def part(name, scale=1.0):
        asd = type(spec.requirements.pointing.sources["jitter"].asd)(model="simulation", part=name, scale=scale)
        return source_spectrum(asd, sim, spec.base_dir())

    np.testing.assert_allclose(part("environment", 2.0)(f), 2.0 * asd_function(sim.readout.environment)(f), rtol=1e-14)
    np.testing.assert_allclose(part("qpr2_noise")(f), asd_function(sim.readout.qpr2_noise)(f), rtol=1e-14)
    j = sim.jitter
    np.testing.assert_allclose(part("thrusters")(f) ** 2, j.scale**2 * thruster_psd(
        f, j.thruster_rate_per_day, j.thruster_rate_step_rad_s, j.thruster_damping_s), rtol=1e-12)
    lines = part("orbital_lines")
    assert isinstance(lines, LineSet) and lines.f_hz.size == j.n_lines
    # plain models go to asd_function unchanged
    src = spec.requirements.pointing.sources["jitter"].asd
    np.testing.assert_allclose(source_spectrum(src, None)(f), asd_function(src)(f), rtol=0)


def test_simulation_parts_and_factors_refuse_what_they_cannot_compute():
    spec = load_spec(LAB)
    asd = type(spec.requirements.pointing.sources["jitter"].asd)(model="simulation", part="thrusters")
    with pytest.raises(SpecError, match="simulation section"):
        source_spectrum(asd, None)
    with pytest.raises(SpecError, match="jitter is read from"):
        source_spectrum(asd, spec.simulation.model_copy(update={"jitter": spec.simulation.jitter.model_copy(
            update={"file": "j.csv"})}))
    with pytest.raises(ValueError, match="part"):  # the schema: model simulation needs a part
        type(asd)(model="simulation")
    with pytest.raises(SpecError, match="no entry for axis 'x'"):
        path_factor_value("dws_offset", "x", spec.simulation)
    with pytest.raises(SpecError, match="simulation section"):
        path_factor_value("qpr2_gain", "h", None)


def test_path_factors_are_the_simulation_numbers():
    spec = load_spec(LAB)
    k = spec.simulation.dws_offset_coupling
    assert path_factor_value("dws_offset", "h", spec.simulation) == k["h"]
    assert path_factor_value("dws_offset", "v", spec.simulation) == k["v"]
    assert path_factor_value("qpr2_gain", "v", spec.simulation) == 1.0 + spec.simulation.readout.qpr2_gain_error
    one = load_spec(ROOT / "specs" / "grace-fo-nested.yaml").simulation
    assert path_factor_value("dws_offset", "v", one) == float(one.dws_offset_coupling)


def _derived(tmp_path, text):
    p = tmp_path / "derived.yaml"
    p.write_text(f"+inherit: {ROOT / 'specs' / 'grace-fo-nested.yaml'}\nname: derived\n" + text)
    return load_spec(p)


def test_budget_adds_line_powers_at_the_path_gain(tmp_path):
    """A line source through a constant factor: rms^2 = continuous part + 4 sum (A/n)^2/2 in band."""
    from nestdesign.analysis.core import pointing_budget
    from nestdesign.analysis.loops import NestedSystem

    spec = load_spec(ROOT / "specs" / "grace-fo-nested.yaml")
    spec2 = _derived(tmp_path, """
simulation: {jitter: {n_lines: 400, orbital_frequency_hz: 2.0e-4}}
requirements:
  pointing:
    sources:
      lines: {asd: {model: simulation, part: orbital_lines}, through: [2.0]}
""")
    ref = pointing_budget(NestedSystem(spec), "h")
    b = pointing_budget(NestedSystem(spec2), "h")
    lo, hi = b.rms_band_hz
    a = spec2.simulation.jitter.orbital_line_amplitude_rad
    ms_lines = sum((2.0 * a / n) ** 2 / 2 for n in range(1, 401) if lo <= n * 2e-4 <= hi)
    assert ms_lines > 0
    assert b.rms_rad == pytest.approx(math.sqrt(ref.rms_rad**2 + ms_lines), rel=1e-9)
    np.testing.assert_allclose(b.total, ref.total, rtol=1e-14)  # lines stay out of the ASD and the mask
    assert b.to_dict()["contributions_rms_rad"]["lines"] == pytest.approx(math.sqrt(ms_lines), rel=1e-12)
    assert b.band_rms(lo, hi) == pytest.approx(b.rms_rad, rel=1e-12)


def test_schema_accepts_simulation_factors_and_refuses_unknown_ones(tmp_path):
    spec = _derived(tmp_path, """
requirements:
  pointing:
    sources:
      thr: {asd: {model: simulation, part: thrusters}, through: [S.dws, S.aocs, dws_offset]}
""")
    assert spec.requirements.pointing.sources["thr"].through[-1] == "dws_offset"
    with pytest.raises(SpecError, match="dws_offset"):
        _derived(tmp_path, """
requirements:
  pointing:
    sources:
      thr: {asd: {model: simulation, part: thrusters}, through: [S.dws, dws_ofset]}
""")


def test_rms_band_per_axis():
    """The paper's eq. 3 runs from 3 mHz to each axis' own AOCS UGF (67 / 62 mHz)."""
    import yaml

    from nestdesign.analysis.core import pointing_budget
    from nestdesign.analysis.loops import NestedSystem
    from nestdesign.lti.spectra import band_limited_rms
    from nestdesign.spec import load_spec_dict

    spec = load_spec(ROOT / "specs" / "grace-fo-nested.yaml")
    ns = NestedSystem(spec)
    for ax, hi in (("h", 0.067), ("v", 0.062)):
        b = pointing_budget(ns, ax)
        assert b.rms_band_hz == (3e-3, hi)
        assert b.rms_rad == pytest.approx(band_limited_rms(b.f_hz, b.total, 3e-3, hi, method="powerlaw"), rel=1e-12)
    d = yaml.safe_load((ROOT / "specs" / "grace-fo-nested.yaml").read_text())
    d["requirements"]["pointing"]["rms_band_hz"] = {"h": [3e-3, 0.067]}
    with pytest.raises(SpecError, match="one per axis"):
        load_spec_dict(d)


def test_dws_offset_coupling_per_axis_needs_every_axis():
    import yaml

    from nestdesign.spec import load_spec_dict

    d = yaml.safe_load((ROOT / "specs" / "grace-fo-nested.yaml").read_text())
    d["simulation"]["dws_offset_coupling"] = {"h": 1e-3}
    with pytest.raises(SpecError, match="expected every axis"):
        load_spec_dict(d)
    d["simulation"]["dws_offset_coupling"] = {"h": 1e-3, "v": 2e-3}
    sim = load_spec_dict(d).simulation
    assert (sim.dws_offset("h"), sim.dws_offset("v")) == (1e-3, 2e-3)
