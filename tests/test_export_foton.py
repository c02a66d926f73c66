"""foton files: layout, nestdesign's reader, rate rounding, and python-foton (LIGO's own reader) as
the independent oracle; a fixture in the layout foton itself writes (KAGRA-style module names)."""

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
import scipy.signal as sg

from nestdesign.errors import DiscretizationWarning, ExportError
from nestdesign.export import coefficients_from_design, write_coefficients
from nestdesign.export.formats.foton import (
    FotonOptions,
    foton_grid,
    parse_foton,
    render_foton,
    render_foton_files,
)

DATA = Path(__file__).parent / "data"
DESIGN_PATH = DATA / "design_example.json"
K1_FIXTURE = DATA / "foton_k1_style.txt"


def _integer_rate_design(tmp_path):
    """The example design with integer rates (16384 Hz DWS, 16 Hz AOCS)."""
    d = json.loads(DESIGN_PATH.read_text())
    for name, c in d["compensators"].items():
        c["fs_hz"] = 16384.0 if name.endswith("dws") else 16.0
    p = tmp_path / "design_int.json"
    p.write_text(json.dumps(d))
    return p


def _normalised(sos):
    """Per-section (b/b0, a) and the total gain: the representation-independent content."""
    sos = np.asarray(sos, float)
    return np.column_stack([sos[:, :3] / sos[:, :1], sos[:, 3:]]), float(np.prod(sos[:, 0]))


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = tmp_path_factory.mktemp("foton")
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        res = write_coefficients(DESIGN_PATH, out, "foton")
    return res, out, w


def test_one_file_per_rate_with_global_integer_rate(exported):
    res, out, _ = exported
    names = sorted(p.name for p in res.files["foton"])
    assert names == ["foton_19531Hz.txt", "foton_2Hz.txt"]
    for fname, mods, rate in (("foton_19531Hz.txt", "H_DWS V_DWS", 19531),
                              ("foton_2Hz.txt", "H_AOCS V_AOCS", 2)):
        lines = (out / fname).read_text().splitlines()
        assert lines[0] == "# FILTERS FOR ONLINE SYSTEM"
        assert f"# MODULES {mods}" in lines
        assert [ln for ln in lines if ln.startswith("# SAMPLING")] == [f"# SAMPLING RATE {rate}"]
        for ident in mods.split():
            head = [ln.split() for ln in lines if ln.startswith(ident + " ")]
            assert len(head) == 1 and len(head[0]) == 12
            # default switching: zero-history input, output ramp of 1 s written in samples
            assert head[0][2] == "22" and head[0][4] == str(max(1, round(rate)))


def test_sections_and_design_lines_read_back(exported):
    res, out, _ = exported
    for p in res.files["foton"]:
        ff = parse_foton(p.read_text(), str(p))
        for ident, m in ff.modules.items():
            lc = res.coefficients.loops[m.loop]
            assert m.fs_hz == lc.fs_hz and m.file_rate_hz == round(lc.fs_hz)
            got, g = _normalised(m.sections[0].sos)
            want, gw = _normalised(lc.sos)
            np.testing.assert_allclose(got, want, rtol=1e-15, atol=1e-16)
            assert g == pytest.approx(gw, rel=1e-15)
            assert m.sections[0].design.startswith("sos(")
            assert m.sections[0].output_switch == "ramp" and m.sections[0].ramp_s == pytest.approx(
                max(1, round(m.file_rate_hz)) / m.file_rate_hz)
            np.testing.assert_array_equal(np.sort_complex(m.continuous[0].poles),
                                          np.sort_complex(lc.continuous.poles))


def test_non_integer_rate_warns_with_the_response_error(exported):
    res, _, caught = exported
    msgs = [str(w.message) for w in caught if issubclass(w.category, DiscretizationWarning)]
    assert len(msgs) == 4
    for name, lc in res.coefficients.loops.items():
        rate = round(lc.fs_hz)
        f = foton_grid(lc.fs_hz, rate)
        # independent: scipy evaluates the same rows at both rates
        h_true = sg.sosfreqz(lc.sos, worN=f, fs=lc.fs_hz)[1]
        h_foton = sg.sosfreqz(lc.sos, worN=f, fs=rate)[1]
        err = np.max(np.abs(h_foton / h_true - 1))
        assert res.foton_rate_error[name] == pytest.approx(err, rel=1e-6)
        assert any(f"loop {name} " in m and f"{err:.3g}" in m for m in msgs)
    assert res.foton_rate_error["h.aocs"] > 0.1  # 2.384 Hz written as 2 Hz: a large error, stated


def test_integer_rates_do_not_warn(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error", DiscretizationWarning)
        res = write_coefficients(_integer_rate_design(tmp_path), tmp_path / "o", "foton")
    assert sorted(p.name for p in res.files["foton"]) == ["foton_16384Hz.txt", "foton_16Hz.txt"]
    assert set(res.foton_rate_error.values()) == {0.0}


def test_switching_options_and_bad_options(tmp_path):
    cs = coefficients_from_design(_integer_rate_design(tmp_path))
    text = render_foton(cs, 16384, FotonOptions("always_on", "zero_crossing", timeout_s=0.5,
                                                tolerance=0.25))
    ff = parse_foton(text)
    s = ff["H_DWS"].sections[0]
    assert (s.input_switch, s.output_switch, s.timeout_s, s.tolerance) == (
        "always_on", "zero_crossing", 0.5, 0.25)
    assert parse_foton(render_foton(cs, 16, FotonOptions(output_switch="immediately")))[
        "H_AOCS"].sections[0].output_switch == "immediately"
    with pytest.raises(ExportError, match="output_switch='step'"):
        FotonOptions(output_switch="step")
    with pytest.raises(ExportError, match="ramp_s > 0"):
        FotonOptions(ramp_s=0.0)
    with pytest.raises(ExportError, match="one foton file has one|a foton file has one"):
        render_foton(coefficients_from_design(DESIGN_PATH))
    with pytest.raises(ExportError, match="no module 'X'"):
        ff["X"]


def test_rejects_delay_sections_and_bad_lines():
    cs = coefficients_from_design(DESIGN_PATH, method="zoh")
    with pytest.raises(ExportError, match="b0 = 0"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        render_foton_files(cs)
    with pytest.raises(ExportError, match="12-token"):
        parse_foton("X 0 21 1 0 0 nm 1.0 0 0\n")
    with pytest.raises(ExportError, match=r"<f>:2: expected 4 coefficients"):
        parse_foton("X 0 21 2 0 0 nm 1.0 0 0 0 0\n 1 2 3\n", "<f>")


# ----------------------------------------------------------------------------- a file foton wrote


def test_reads_a_file_in_fotons_own_layout():
    ff = parse_foton(K1_FIXTURE.read_text(), str(K1_FIXTURE))
    assert ff.rate_hz == 2048.0
    assert ff.module_names == ("ETMX_TM_OPLEV_TILT_PIT", "ETMX_TM_OPLEV_TILT_YAW", "ETMX_MN_DAMP_L")
    pit = ff["ETMX_TM_OPLEV_TILT_PIT"]
    assert sorted(pit.sections) == [0, 1, 3, 9]
    assert [s.name for s in pit.sections.values()] == ["lead", "int", "ELP30", "flip"]
    assert pit.sections[1].output_switch == "ramp" and pit.sections[1].ramp_s == 5.0  # 10240 samples
    assert pit.sections[0].design == 'zpk([1],[10],1,"n")'
    assert ff["ETMX_TM_OPLEV_TILT_YAW"].sections[4].output_switch == "zero_crossing"
    assert ff["ETMX_TM_OPLEV_TILT_YAW"].sections[4].timeout_s == 2.0  # 4096 samples
    # independent check of the numbers: FM1 is foton's zpk([1],[10],1,"n") (DC gain 1, zero at
    # 1 Hz, pole at 10 Hz); at low frequency it follows the continuous filter closely
    f = np.array([0.01, 0.1, 0.5, 2.0])
    s = 2j * np.pi * f
    h_cont = (1 + s / (2 * np.pi)) / (1 + s / (20 * np.pi))
    h = pit.controller([0]).response(f)
    np.testing.assert_allclose(h, h_cont, rtol=2e-4)
    # FM10 is gain(-1); the whole module is the product of its sections
    assert pit.controller([9]).response([1.0])[0] == pytest.approx(-1.0)
    fm = np.geomspace(0.01, 900, 50)
    prod = np.prod([pit.controller([i]).response(fm) for i in (0, 1, 3, 9)], axis=0)
    np.testing.assert_allclose(pit.controller().response(fm), prod, rtol=1e-12)


# ----------------------------------------------------------------------------- python-foton oracle

def _load_with_foton(path, capfd):
    # skipped only where python-foton (optional test dependency, manylinux wheel) is missing
    foton = pytest.importorskip("foton", reason="python-foton (optional test dependency) not installed")
    capfd.readouterr()
    ff = foton.FilterFile(str(path))
    mods = {n: ff[n] for n in ff}
    printed = "".join(capfd.readouterr())
    return mods, printed


def _compare_with_foton(res, capfd, rtol_of):
    cj = json.loads((res.out_dir / "coefficients.json").read_text())
    seen = set()
    for p in res.files["foton"]:
        mods, printed = _load_with_foton(p, capfd)
        assert "mismatch" not in printed, printed
        for ident, m in mods.items():
            loop = next(n for n in cj["loops"] if n.replace(".", "_").upper() == ident)
            e = cj["loops"][loop]
            seen.add(loop)
            assert m.rate == round(e["fs_hz"])
            sec = m[0]
            got, g = _normalised(sec.get_sos())
            want, gw = _normalised(e["sos"])
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)
            assert g == pytest.approx(gw, rel=1e-12)
            f = foton_grid(e["fs_hz"], m.rate, n=200)
            h_nd = sg.sosfreqz(np.array(e["sos"]), worN=f, fs=e["fs_hz"])[1]
            rel = np.max(np.abs(sec.freqresp(f) / h_nd - 1))
            assert rel <= rtol_of(loop), (loop, rel)
    assert seen == set(cj["loops"])


def test_python_foton_reads_every_module_at_integer_rates(tmp_path, capfd):
    res = write_coefficients(_integer_rate_design(tmp_path), tmp_path / "o", "foton")
    _compare_with_foton(res, capfd, lambda loop: 1e-9)


def test_python_foton_within_the_stated_rounding_error(tmp_path, capfd):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DiscretizationWarning)
        res = write_coefficients(DESIGN_PATH, tmp_path / "o", "foton")
    _compare_with_foton(res, capfd, lambda loop: res.foton_rate_error[loop] * (1 + 1e-6) + 1e-9)


def test_python_foton_agrees_with_our_reader_on_the_fixture(capfd):
    mods, printed = _load_with_foton(K1_FIXTURE, capfd)
    assert "mismatch" not in printed
    ours = parse_foton(K1_FIXTURE.read_text())
    f = np.geomspace(0.01, 900, 60)
    for name, m in mods.items():
        assert ours[name].file_rate_hz == m.rate
        for sec in m:
            if sec.is_empty:
                continue
            mine = ours[name].sections[sec.index]
            assert mine.name == sec.name and mine.design == sec.design
            np.testing.assert_allclose(ours[name].controller([sec.index]).response(f),
                                       sec.freqresp(f), rtol=1e-9)
