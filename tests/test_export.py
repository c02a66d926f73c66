"""Coefficient export: every format written, read back and compared with the design."""

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
import scipy.signal as sg

from nestdesign.cli import main
from nestdesign.lti.c2d import discretize
from nestdesign.errors import ExportError
from nestdesign.export import (
    FILE_NAMES,
    coefficients_from_design,
    parse_c_header,
    parse_csv,
    parse_fixed,
    read_coefficients,
    write_coefficients,
)
from nestdesign.lti.sos import sos_response
from nestdesign.lti.zpk import Zpk

DESIGN_PATH = Path(__file__).parent / "data" / "design_example.json"
DESIGN = json.loads(DESIGN_PATH.read_text())


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = tmp_path_factory.mktemp("export")
    return write_coefficients(DESIGN_PATH, out, "all"), out


def test_all_files_written(exported):
    res, out = exported
    assert sorted(res.files) == ["c", "csv", "fixed", "foton", "json"]
    for names in FILE_NAMES.values():
        for n in names:
            assert (out / n).is_file()
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporaries left


def test_coefficients_json_is_the_discrete_controller(exported):
    _, out = exported
    doc = json.loads((out / "coefficients.json").read_text())
    assert doc["schema"] == "nestdesign-coefficients" and doc["schema_version"] == 1
    assert set(doc["loops"]) == set(DESIGN["compensators"])
    prov = doc["provenance"]
    assert prov["design_sha256"] == hashlib.sha256(DESIGN_PATH.read_bytes()).hexdigest()
    assert prov["seed"] == 0 and prov["nestdesign_version"] and prov["date"]
    for name, e in doc["loops"].items():
        comp = DESIGN["compensators"][name]
        c = Zpk.from_dict(comp["zpk"])
        sos, fs = np.array(e["sos"]), e["fs_hz"]
        assert fs == comp["fs_hz"] and e["method"] == "tustin_prewarp"
        assert e["prewarp_hz"] == comp["ugf_hz"]
        assert np.all(sos[:, 3] == 1.0)
        # the done-when figures, checked with scipy's own evaluator
        f = np.geomspace(fs * 1e-5, fs / 20, 300)
        r = sg.sosfreqz(sos, worN=f, fs=fs)[1] / c.response(f)
        assert np.max(np.abs(20 * np.log10(np.abs(r)))) < 0.1, name
        assert np.max(np.abs(np.degrees(np.angle(r)))) < 1.0, name
        u = comp["ugf_hz"]
        h_u = sg.sosfreqz(sos, worN=[u], fs=fs)[1][0]
        assert abs(h_u / c.response([u])[0] - 1) < 1e-9, name
        assert Zpk.from_dict(e["continuous"]).k == c.k
        assert e["computation_delay_samples"] == comp["computation_delay_samples"]
        assert e["deviation_to_fs_over_20"]["max_dev_db"] < 0.1


def test_json_reader_round_trip(exported):
    res, out = exported
    cs = read_coefficients(out / "coefficients.json")
    for name, lc in res.coefficients.loops.items():
        np.testing.assert_array_equal(cs.loops[name].sos, lc.sos)
        np.testing.assert_array_equal(cs.loops[name].continuous.poles, lc.continuous.poles)
    assert res.round_trip["json"] == 0.0


def test_csv_and_c_read_back_bit_exact(exported):
    res, out = exported
    csv = parse_csv((out / "coefficients.csv").read_text())
    hdr = parse_c_header((out / "coefficients.h").read_text())
    for name, lc in res.coefficients.loops.items():
        fs, sos = csv[name]
        assert fs == lc.fs_hz
        np.testing.assert_array_equal(sos, lc.sos)
        fs_c, sos_c = hdr[name.replace(".", "_").upper()]
        assert fs_c == lc.fs_hz
        np.testing.assert_array_equal(sos_c, lc.sos)


def test_fixed_tables(exported):
    res, out = exported
    got = parse_fixed((out / "coefficients_fixed.json").read_text())
    assert got["format"] == "Q2.30" and got["form"] == "df2t"
    doc = json.loads((out / "coefficients_fixed.json").read_text())
    for name, (fs, table) in got["loops"].items():
        ints = np.array(doc["loops"][name]["integers"])
        assert np.all(np.abs(ints) < 2**31)
        np.testing.assert_allclose(table, res.quantisation[name].quantised.table, rtol=0, atol=0)
        lc = res.coefficients.loops[name]
        np.testing.assert_allclose(table[:, 3:], lc.sos[:, 4:], atol=2**-31)
        assert doc["loops"][name]["check"]["max_dev_db"] < 1e-5
        assert doc["loops"][name]["check"]["integrators_exact"] is True


@pytest.mark.parametrize("method", ["tustin", "matched", "zoh"])
def test_other_methods(tmp_path, method):
    res = write_coefficients(DESIGN, tmp_path, ["json", "csv", "c"], method=method)
    for name, lc in res.coefficients.loops.items():
        comp = DESIGN["compensators"][name]
        ref = discretize(Zpk.from_dict(comp["zpk"]), comp["fs_hz"], method)
        np.testing.assert_array_equal(lc.sos, ref.sos)
        assert lc.prewarp_hz is None and lc.method == method


def test_limits_fail_and_write_nothing(tmp_path):
    with pytest.raises(ExportError, match="max_dev_db"):
        write_coefficients(DESIGN, tmp_path / "o", "all", fixed_format="Q2.16", max_dev_db=1e-6)
    assert not (tmp_path / "o").exists()
    with pytest.raises(ExportError, match="min_pole_margin"):
        write_coefficients(DESIGN, tmp_path / "o", "fixed", word_bits=32, frac_bits=30,
                           min_pole_margin=0.05)  # v.aocs has a 3 mHz pole at 2.38 Hz
    res = write_coefficients(DESIGN, tmp_path / "b", "fixed", fixed_format="float32", form="biquad")
    assert res.quantisation["v.aocs"].form == "biquad"


def _bad(tmp_path, mutate):
    d = json.loads(DESIGN_PATH.read_text())
    mutate(d)
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(d))
    return p


def test_bad_designs_name_the_key(tmp_path):
    cases = [
        (lambda d: d.update(schema="x"), "schema"),
        (lambda d: d["compensators"]["h.dws"].pop("zpk"), r"compensators\.h\.dws\.zpk"),
        (lambda d: d["compensators"]["v.dws"].update(fs_hz=-1), r"v\.dws\.fs_hz"),
        (lambda d: d["compensators"]["h.aocs"]["zpk"].update(poles_rad_s=[1, 2]), "poles_rad_s"),
        (lambda d: (d["compensators"]["h.aocs"].pop("ugf_hz"), d["loops"].pop("h.aocs")), "ugf_hz"),
        (lambda d: d["compensators"]["h.dws"].update(ugf_hz=20000.0), "prewarp_hz"),
    ]
    for mutate, pattern in cases:
        with pytest.raises(ExportError, match=pattern):
            write_coefficients(_bad(tmp_path, mutate), tmp_path / "o")
    p = tmp_path / "nojson.json"
    p.write_text("{")
    with pytest.raises(ExportError, match="not valid JSON"):
        write_coefficients(p, tmp_path / "o")
    with pytest.raises(ExportError, match="format"):
        write_coefficients(DESIGN, tmp_path / "o", "pdf")
    with pytest.raises(TypeError):
        write_coefficients(DESIGN, tmp_path / "o", colour="red")
    with pytest.raises(ExportError, match="only used by the 'fixed' format"):
        write_coefficients(DESIGN, tmp_path / "o", "csv", max_dev_db=0.1)


def test_tuner_design_fields_prewarp_method_and_continuous_loops(tmp_path):
    d = json.loads(DESIGN_PATH.read_text())
    d["compensators"]["h.dws"]["prewarp_hz"] = 100.0  # what the tuner analysed
    d["compensators"]["v.dws"]["method"] = "matched"
    d["compensators"]["x.ass"] = {"fs_hz": None, "zpk": {"zeros_rad_s": [], "poles_rad_s": [[0, 0]],
                                                        "k": 1.0}}
    res = write_coefficients(d, tmp_path)
    h = res.coefficients.loops["h.dws"]
    assert h.prewarp_hz == 100.0 and res.coefficients.ugf_hz["h.dws"] == 112.77
    c = Zpk.from_dict(d["compensators"]["h.dws"]["zpk"])
    assert abs(h.response([100.0])[0] / c.response([100.0])[0] - 1) < 1e-9
    assert res.coefficients.loops["v.dws"].method == "matched"
    assert "x.ass" not in res.coefficients.loops
    assert res.coefficients.provenance["continuous_loops_skipped"] == ["x.ass"]
    for comp in d["compensators"].values():
        comp["fs_hz"] = None
    with pytest.raises(ExportError, match="no sampled loop"):
        write_coefficients(d, tmp_path)


def test_ugf_from_loops_section_when_compensator_lacks_it(tmp_path):
    d = json.loads(DESIGN_PATH.read_text())
    d["compensators"]["h.dws"].pop("ugf_hz")
    res = write_coefficients(d, tmp_path)
    assert res.coefficients.loops["h.dws"].prewarp_hz == d["loops"]["h.dws"]["ugf_hz"]


def test_cli(tmp_path, capsys):
    out = tmp_path / "cli"
    assert main(["export", str(DESIGN_PATH), "--format", "json,csv", "--format", "foton",
                 "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "h.dws: fs 19531.25 Hz, tustin_prewarp @ 112.77 Hz, 2 section(s)" in text
    assert (out / "foton_19531Hz.txt").is_file() and (out / "foton_2Hz.txt").is_file()
    assert not (out / "coefficients.h").exists()
    assert main(["export", str(DESIGN_PATH), "--format", "fixed", "--word-bits", "18",
                 "--frac-bits", "16", "--max-dev-db", "1e-9", "-o", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: fixed-point export (Q2.16, df2t) exceeds limits")
    assert main(["export", str(DESIGN_PATH), "--word-bits", "18", "-o", str(out)]) == 2
    assert main(["export", str(DESIGN_PATH), "--fixed-format", "Q2.23", "-o", str(tmp_path / "q")]) == 0
    assert (tmp_path / "q" / "coefficients_fixed.json").is_file()
    assert main(["export", str(tmp_path / "missing.json"), "-o", str(out)]) == 2
