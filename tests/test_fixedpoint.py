"""Quantisation, the RCG biquad form and the checks (deviation, poles, loop margins, limits)."""

import json
from pathlib import Path

import numpy as np
import pytest
import scipy.signal as sg

from nestdesign.lti.c2d import discretize
from nestdesign.errors import ExportError
from nestdesign.export.fixedpoint import (
    FORMS,
    filter_form,
    form_response,
    from_form,
    parse_format,
    quantise,
    section_poles,
    to_form,
)
from nestdesign.export.quantisation import check_quantised
from nestdesign.lti.sos import sos_response
from nestdesign.lti.zpk import Zpk

W = 2 * np.pi
DESIGN = json.loads((Path(__file__).parent / "data" / "design_example.json").read_text())


def _lowpass_1hz_at_20khz():
    p = W * 1.0 * np.exp(1j * (np.pi - np.arccos(0.5)))  # 1 Hz, Q = 1
    return discretize(Zpk([], [p, np.conj(p)], abs(p) ** 2), 20000.0, "tustin")


def _fixture(name):
    c = DESIGN["compensators"][name]
    z = Zpk.from_dict(c["zpk"])
    return z, discretize(z, c["fs_hz"], prewarp_hz=c["ugf_hz"]), c


def test_parse_format():
    f = parse_format("Q2.30")
    assert (f.word_bits, f.frac_bits, f.label) == (32, 30, "Q2.30")
    assert f.max_value == pytest.approx(2 - 2**-30) and f.min_value == -2.0
    assert parse_format(word_bits=18, frac_bits=16).label == "Q2.16"
    assert parse_format("float32").kind == "float32"
    for bad in ("Q2", "int32", "Q0.0"):
        with pytest.raises(ExportError):
            parse_format(bad)
    with pytest.raises(ExportError, match="word_bits"):
        parse_format(word_bits=70, frac_bits=30)


@pytest.mark.parametrize("form", FORMS)
def test_forms_realise_the_same_filter(form):
    _, d, _ = _fixture("h.dws")
    t = to_form(d.sos, form)
    np.testing.assert_allclose(from_form(t, form), d.sos, rtol=1e-12, atol=1e-15)
    f = np.geomspace(0.01, 9000, 50)
    np.testing.assert_allclose(form_response(t, form, f, d.fs_hz), sos_response(d.sos, f, d.fs_hz),
                               rtol=1e-10)
    x = np.random.default_rng(1).standard_normal(400)
    y = filter_form(t, form, x)
    ref = sg.sosfilt(d.sos, x)
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-12 * np.max(np.abs(ref)))


def test_section_poles_accurate_near_one():
    d = _lowpass_1hz_at_20khz()
    exact = np.sort_complex(d.poles_z)
    for form in FORMS:
        got = np.sort_complex(section_poles(to_form(d.sos, form), form))
        np.testing.assert_allclose(1 - got, 1 - exact, rtol=1e-9)


def test_integer_table_and_shifts():
    _, d, _ = _fixture("h.dws")
    q = quantise(d.sos, "Q2.30")
    assert q.integers.dtype == np.int64
    assert np.all(np.abs(q.integers) <= 2**31)
    # numerator groups use the full word (|int| in [2^30, 2^31)), denominators are unscaled
    assert np.all(np.abs(q.integers[:, :3]).max(axis=1) >= 2**30)
    assert np.all(q.shifts[:, 3:] == 0) and np.all(q.shifts[:, :3] < 0)
    np.testing.assert_array_equal(q.table, q.integers * 2.0 ** (q.shifts - 30))
    np.testing.assert_allclose(q.table, to_form(d.sos), rtol=2**-30, atol=2**-31)
    big = d.sos.copy()
    big[:, :3] *= 100.0  # numerator > range: a positive shift absorbs it
    qb = quantise(big, "Q2.30")
    assert np.all(qb.shifts[:, 0] > 0)
    np.testing.assert_allclose(qb.sos, big, rtol=1e-8, atol=2**-29)


def test_denominator_overflow_names_the_coefficient():
    d = _lowpass_1hz_at_20khz()
    with pytest.raises(ExportError, match=r"a1 = -1\.99.*Q1\.15"):
        quantise(d.sos, "Q1.15")
    with pytest.raises(ExportError, match="form"):
        quantise(d.sos, "Q2.30", form="df1")


def test_deviation_reported_and_grows_with_fewer_bits():
    for name in DESIGN["compensators"]:
        _, d, c = _fixture(name)
        r30 = check_quantised(d.sos, d.fs_hz, "Q2.30")
        r18 = check_quantised(d.sos, d.fs_hz, "Q2.16")
        assert r30.integrators_exact and r18.integrators_exact, name
        assert r30.max_dev_db < 1e-5, name
        assert r18.max_dev_db > r30.max_dev_db, name
        assert r30.to_dict()["format"] == "Q2.30"


def test_limits_raise_export_error():
    d = _lowpass_1hz_at_20khz()
    with pytest.raises(ExportError, match="max_dev_db"):
        check_quantised(d.sos, d.fs_hz, "Q2.23", max_dev_db=0.1)
    with pytest.raises(ExportError, match="min_pole_margin"):
        check_quantised(d.sos, d.fs_hz, "Q2.30", min_pole_margin=1e-3)
    rep = check_quantised(d.sos, d.fs_hz, "Q2.23", max_dev_db=0.1, raise_on_violation=False)
    assert rep.violations and rep.max_dev_db > 0.1
    # 8-bit word: a12 = -(1 + a1 + a2) rounds to 0, the poles land on z = 1: flagged without limits
    with pytest.raises(ExportError, match="on or outside the unit circle"):
        check_quantised(d.sos, d.fs_hz, "Q2.6", form="biquad")


def test_loop_margins_with_quantised_controller():
    c, d, comp = _fixture("h.dws")
    plant = lambda x: 1.0 / (1 + 1j * np.asarray(x) / 2000.0)  # noqa: E731
    f = np.geomspace(0.1, d.fs_hz / 2, 1500)
    rep = check_quantised(d.sos, d.fs_hz, "Q2.30", f_hz=f, plant_h=plant,
                          computation_delay_samples=0.5, ugf_hint_hz=comp["ugf_hz"])
    assert rep.margins.ugf_hz == pytest.approx(rep.reference_margins.ugf_hz, rel=1e-6)
    assert abs(rep.delta_pm_deg) < 1e-4
    coarse = check_quantised(d.sos, d.fs_hz, "Q2.6", f_hz=f, plant_h=plant,
                             computation_delay_samples=0.5, raise_on_violation=False)
    assert abs(coarse.delta_pm_deg) > 0.02 and coarse.max_dev_db > 0.05
    with pytest.raises(ExportError, match="max_pm_change_deg"):
        check_quantised(d.sos, d.fs_hz, "Q2.6", f_hz=f, plant_h=plant,
                        computation_delay_samples=0.5, max_pm_change_deg=0.02)


def test_biquad_form_benefit_float32_coefficients():
    # a 1 Hz corner at 20 kHz: a1 -> -2, a2 -> 1.  In float32, direct-form coefficients move the
    # poles visibly; the biquad form stores 1 + a1 + a2 itself
    d = _lowpass_1hz_at_20khz()
    df = check_quantised(d.sos, d.fs_hz, "float32", form="df2t")
    bq = check_quantised(d.sos, d.fs_hz, "float32", form="biquad")
    assert df.max_dev_db > 1.0
    assert bq.max_dev_db < 0.01
    assert df.max_dev_db / bq.max_dev_db > 1000


def test_biquad_form_benefit_float32_arithmetic_noise():
    # bit-true float32 recursion vs the same coefficients in float64: round-off noise floor
    d = _lowpass_1hz_at_20khz()
    x = np.sign(np.sin(W * 3.0 * np.arange(20000) / d.fs_hz))  # 3 Hz square wave
    noise = {}
    for form in FORMS:
        t = quantise(d.sos, "float32", form=form).table
        y32 = filter_form(t, form, x, np.float32).astype(float)
        y64 = filter_form(t, form, x, np.float64)
        noise[form] = np.std(y32 - y64)
    assert noise["biquad"] * 1000 < noise["df2t"]


def test_biquad_form_benefit_aocs_corner():
    # the v.aocs 3 mHz lag pole at 2.384 Hz: smaller gain, same ranking in float32
    _, d, _ = _fixture("v.aocs")
    df = check_quantised(d.sos, d.fs_hz, "float32", form="df2t")
    bq = check_quantised(d.sos, d.fs_hz, "float32", form="biquad")
    assert bq.max_dev_db < df.max_dev_db


def _integrator_designs():
    """(name, SOS, fs): the tuned DWS shape (double integrator, lead zero, 3 kHz lowpass, Tustin)
    and an AOCS shape (one integrator paired with a lag pole at 3 mHz)."""
    w = 2 * np.pi
    dws = discretize(Zpk([-w * 1.0], [0.0, 0.0, -w * 3000.0], 7e2 * w * 3000.0), 19531.25, "tustin")
    aocs = discretize(Zpk([-w * 0.01], [0.0, -w * 0.003], 0.4), 2.384185791015625, "tustin")
    return [("dws", dws.sos, dws.fs_hz), ("aocs", aocs.sos, aocs.fs_hz)]


@pytest.mark.parametrize("fmt", ["Q2.30", "Q2.23", "float32"])
@pytest.mark.parametrize("form", FORMS)
def test_integrators_single_and_double_stay_exactly_at_one(fmt, form):
    """Issue 17: `export --format all` refused a tuned design (double integrator at z = 1).

    Integrators are exactly representable, so they are kept exactly at 1 (stored integers obey
    ``2^F + a1 + a2 = 0``, and ``a1 = -2^(F+1)`` for two); the other poles are quantised.  Round
    trip: the quantised table's response against the float SOS, from 1e-4 Hz to 0.4 fs."""
    from nestdesign.export.fixedpoint import unit_poles

    for name, sos, fs in _integrator_designs():
        n_ref = [unit_poles(r[4], r[5]) for r in sos]
        assert sum(n_ref) == (2 if name == "dws" else 1), (name, sos)
        rep = check_quantised(sos, fs, fmt, form=form)
        assert rep.violations == () and rep.integrators_exact, (name, rep.violations)
        q = rep.quantised
        if q.integers is not None and form == "df2t":
            one = 1 << q.fmt.frac_bits
            for n1, row in zip(n_ref, q.integers, strict=True):
                if n1:
                    assert one + int(row[3]) + int(row[4]) == 0
                if n1 == 2:
                    assert int(row[3]) == -2 * one and int(row[4]) == one
        p = section_poles(q.table, form)
        assert int(np.sum(p == 1.0)) == sum(n_ref)
        f = np.geomspace(1e-4, 0.4 * fs, 400)  # the Tustin zero at z = -1 (Nyquist) has no relative precision
        ratio = q.response(f, fs) / sos_response(sos, f, fs)
        bound = {"Q2.30": 1e-5, "Q2.23": 2e-3, "float32": 1e-4}[fmt]
        assert np.max(np.abs(ratio - 1)) < bound, (name, float(np.max(np.abs(ratio - 1))))


def test_export_all_keeps_going_when_only_the_fixed_check_fails(tmp_path):
    """A controller with a pole outside the unit circle (its a1 = -2.0026 does not fit Q2.30):
    `fixed` alone refuses (exit 2 at the CLI); among all formats the fixed file is left out with a
    warning naming the loop, the others are written."""
    from nestdesign.errors import DiscretizationWarning
    from nestdesign.export import write_coefficients

    d = json.loads(json.dumps(DESIGN))
    d["compensators"]["v.dws"]["zpk"]["poles_rad_s"] = [[0.0, 0.0], [50.0, 0.0]]
    with pytest.raises(ExportError, match="v.dws: section 0: df2t coefficient a1 = -2.0025"):
        write_coefficients(d, tmp_path / "f", "fixed")
    with pytest.warns(DiscretizationWarning, match="fixed-point export .* not written: v.dws"):
        res = write_coefficients(d, tmp_path / "a", "all")
    names = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert "coefficients_fixed.json" not in names and "coefficients.csv" in names and "coefficients.h" in names
    assert "fixed" not in res.files


def test_cli_export_all_with_a_double_integrator(tmp_path, capsys):
    """The tuned-design case of issue 17 at the CLI: a double integrator exports in every format
    (exit 0) and coefficients_fixed.json rebuilds poles exactly at z = 1."""
    from nestdesign.cli import main
    from nestdesign.export import parse_fixed

    d = json.loads(json.dumps(DESIGN))
    d["compensators"]["v.dws"]["zpk"] = {"zeros_rad_s": [[-2 * np.pi * 5.0, 0.0]],
                                         "poles_rad_s": [[0.0, 0.0], [0.0, 0.0], [-2 * np.pi * 3000.0, 0.0]],
                                         "k": 678.5 * 2 * np.pi * 3000.0 * 2 * np.pi * 20.0 / (2 * np.pi * 5.0)}
    p = tmp_path / "design.json"
    p.write_text(json.dumps(d))
    assert main(["export", str(p), "--format", "all", "-o", str(tmp_path / "out")]) == 0
    got = parse_fixed((tmp_path / "out" / "coefficients_fixed.json").read_text())
    fs, table = got["loops"]["v.dws"]
    assert int(np.sum(section_poles(table, got["form"]) == 1.0)) == 2
