"""The HTML/JSON report: content against the analysis, stage outputs, self-containment, atomicity."""

from __future__ import annotations

import base64
import hashlib
import json
import re
import shutil
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

import nestdesign.report as rep
from nestdesign.report import write as report_write
from nestdesign.analysis import analyze
from nestdesign.cli import main
from nestdesign.errors import NestDesignError
from nestdesign.analysis.loops import NestedSystem
from nestdesign.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
NESTED = ROOT / "tests" / "data" / "h7_nested.yaml"
SINGLE = ROOT / "specs" / "single-loop.yaml"

IMG_RE = re.compile(r'<img src="data:image/png;base64,([A-Za-z0-9+/=]+)"[^>]*data-file="([^"]+)"')


@pytest.fixture(scope="module")
def nested_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "nested"
    spec = load_spec(NESTED)
    inputs = rep.assemble_inputs(spec)
    result = rep.write_report(inputs, out)
    return inputs, result


def test_index_is_self_contained_and_embeds_every_figure(nested_report):
    inputs, result = nested_report
    html = result.index_html.read_text(encoding="utf-8")
    imgs = IMG_RE.findall(html)
    files = sorted(
        p.relative_to(result.directory).as_posix() for p in (result.directory / "figures").iterdir()
    )
    assert sorted(f for _, f in imgs) == files
    assert len(files) == 7  # 3 per loop + pointing
    for b64, f in imgs:
        assert base64.b64decode(b64) == (result.directory / f).read_bytes()
    # no network: no external URL in any src/href, no <script>/<link> to load
    assert not re.search(r'(src|href)="(https?:)?//', html)
    assert "<link" not in html and "<script" not in html
    assert 'id="summary-table"' in html
    # the stylesheet is the package resource file, inlined (pyproject's package-data ships it)
    css = (ROOT / "nestdesign" / "report" / "html" / "report.css").read_text(encoding="utf-8")
    assert f"<style>\n{css}</style>" in html and "font-family" in css


def test_summary_table_lists_every_goal_with_value_and_verdict(nested_report):
    inputs, result = nested_report
    html = result.index_html.read_text(encoding="utf-8")
    table = html[html.index('id="summary-table"') :]
    table = table[: table.index("</table>")]
    rows = re.findall(r"<tr[^>]*>(.*?)</tr>", table)[1:]
    n_goals = sum(len(la.goals) for la in inputs.analysis.loops.values()) + len(
        inputs.analysis.pointing
    )
    assert len(rows) == n_goals
    la = inputs.analysis.loops["h.dws"]
    ugf_row = next(r for r in rows if "h.dws" in r and "ugf_hz" in r)
    from nestdesign.report.plots import format_hz

    assert (
        format_hz(la.margins.ugf_hz) in ugf_row and "90 Hz – 115 Hz" in ugf_row and "✓" in ugf_row
    )
    g = {c.goal: c for c in la.goals}["pm_min_deg"]
    pm_row = next(r for r in rows if "h.dws" in r and "pm_min_deg" in r)
    assert f"{g.value:.2f}°" in pm_row and f"{100 * (1 - g.normalized):+.1f} %" in pm_row
    assert "all 10 goals met" in html


def test_summary_json_matches_the_analysis(nested_report):
    inputs, result = nested_report
    doc = json.loads(result.summary_json.read_text())
    assert doc["schema"] == "nestdesign-report" and doc["schema_version"] == 1
    a = inputs.analysis
    assert doc["loops"]["h.aocs"]["ugf_hz"] == pytest.approx(
        a.loops["h.aocs"].margins.ugf_hz, rel=1e-12
    )
    assert doc["pointing"]["h"]["worst_margin_db"] == pytest.approx(a.pointing["h"].worst_margin_db)
    assert doc["all_goals_met"] is True and doc["verdict"] == "met"
    assert {k: v["status"] for k, v in doc["stages"].items()} == {
        "tune": "skipped",
        "export": "skipped",
        "analyze": "done",
    }
    assert len(doc["notes"]) == 2
    prov = doc["provenance"]
    assert (
        prov["spec_sha256"] == inputs.spec.resolved_sha256
        and prov["seed"] == inputs.spec.tuning.seed
    )
    assert prov["inputs"]["spec"]["sha256"] == hashlib.sha256(NESTED.read_bytes()).hexdigest()
    assert prov["versions"]["numpy"] == np.__version__
    assert sorted(doc["figures"]) == sorted(f"figures/{p.name}" for p in result.figures)


def test_fsm_only_budget_opens_the_aocs_loop(nested_report):
    inputs, _ = nested_report
    nested, fo = inputs.analysis.pointing["h"], inputs.fsm_only["h"]
    np.testing.assert_array_equal(nested.f_hz, fo.f_hz)
    s_aocs = NestedSystem(inputs.spec).closed_loop_factor("h", "S.aocs", nested.f_hz)
    # jitter goes through [S.dws, S.aocs]: opening AOCS removes exactly the |S.aocs| factor
    np.testing.assert_allclose(
        fo.contributions["jitter"], nested.contributions["jitter"] / np.abs(s_aocs), rtol=1e-9
    )
    np.testing.assert_allclose(
        fo.contributions["dws_noise"], nested.contributions["dws_noise"], rtol=1e-12
    )
    assert fo.worst_margin_db < nested.worst_margin_db


def test_report_sections_show_compensator_sos_and_margins(nested_report):
    inputs, result = nested_report
    html = result.index_html.read_text(encoding="utf-8")
    dc = NestedSystem(inputs.spec).discrete_compensator("h.aocs")
    for row in dc.sos:
        assert f"{row[0]:.12g}" in html and f"{row[4]:.12g}" in html
    m = inputs.analysis.loops["h.dws"].margins_continuous
    assert f"{m.phase_margin_deg:.2f}°" in html
    assert "FSM only (AOCS open)" in html and "No design.json" in html


def _fake_outdir(tmp_path: Path) -> tuple[Path, dict]:
    """A tuner-like output folder for the single-loop spec: tuned.yaml, design.json, coefficients.json."""
    from nestdesign.export import write_coefficients

    out = tmp_path / "tuned"
    out.mkdir()
    shutil.copy(SINGLE, out / "tuned.yaml")
    spec = load_spec(out / "tuned.yaml")
    la = analyze(spec).loops["h.dws"]
    z = la.compensator
    design = {
        "schema": "nestdesign-design",
        "schema_version": 1,
        "status": "met",
        "compensators": {
            "h.dws": {
                "fs_hz": 19531.25,
                "ugf_hz": la.margins.ugf_hz,
                "computation_delay_samples": 0.5,
                "params": {"h.dws.gain.k": 700.0, "h.dws.lowpass.f_hz": 3000.0},
                "zpk": {
                    "zeros_rad_s": [[r.real, r.imag] for r in z.zeros],
                    "poles_rad_s": [[r.real, r.imag] for r in z.poles],
                    "k": z.k,
                },
            }
        },
        "loops": {"h.dws": la.to_dict()},
        "tuning": {
            "status": "met",
            "params": {"h.dws.gain.k": 700.0},
            "seed": 7,
            "backend": "casadi",
            "objective": {"type": "max_low_freq_gain", "value": 8.25, "sense": "max", "unit": "1"},
            "history": [
                {
                    "group": "h.dws",
                    "start": 0,
                    "stage": "joint",
                    "objective": 2.0,
                    "verified": False,
                },
                {
                    "group": "h.dws",
                    "start": 1,
                    "stage": "joint",
                    "objective": 1.25,
                    "verified": True,
                },
            ],
            "diagnosis": None,
            "warnings": ["start 0 did not converge"],
        },
        "provenance": {"seed": 7, "spec_path": str(SINGLE), "spec_sha256": "ab" * 32},
    }
    (out / "design.json").write_text(json.dumps(design))
    write_coefficients(design, out)
    return out, design


def test_report_of_a_tuner_folder_uses_design_and_coefficients(tmp_path):
    src, design = _fake_outdir(tmp_path)
    assert main(["report", str(src), "-o", str(tmp_path / "r")]) == 0
    html = (tmp_path / "r" / "index.html").read_text(encoding="utf-8")
    coeffs = json.loads((src / "coefficients.json").read_text())
    for row in coeffs["loops"]["h.dws"]["sos"]:
        assert f"{float(row[1]):.12g}" in html
    assert "from coefficients.json (exported)" in html and "tuning-history.png" in html
    doc = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert (
        doc["stages"]["tune"]["status"] == doc["stages"]["export"]["status"] == "done"
        and doc["notes"] == []
    )
    assert doc["provenance"]["seed"] == 7 and doc["tuning"]["status"] == "met"
    assert (
        doc["tuning"]["objective"]["value"] == 8.25
        and doc["provenance"]["tuned_from"]["spec_sha256"] == "ab" * 32
    )
    assert "tuning: start 0 did not converge" in doc["warnings"]
    assert "<code>max_low_freq_gain</code> (maximised) = 8.25" in html and "h.dws.gain.k" in html
    assert set(doc["provenance"]["inputs"]) == {"spec", "design", "coefficients"}
    # the design.json path works too
    inputs = rep.collect_inputs(src / "design.json")
    assert inputs.design == design


def test_failed_write_leaves_previous_report(nested_report, tmp_path, monkeypatch):
    inputs, result = nested_report
    out = tmp_path / "r"
    shutil.copytree(result.directory, out)
    before = {p.name: p.read_bytes() for p in out.rglob("*") if p.is_file()}

    real_write = report_write.atomic_write_text

    def write_then_fail(path, text, *a, **k):
        if Path(path).name == "index.html":  # figures and summary.json are already written by then
            raise RuntimeError("disk full")
        return real_write(path, text, *a, **k)

    monkeypatch.setattr(report_write, "render_figures", lambda inputs: {"new.png": b"\x89PNG new"})
    monkeypatch.setattr(report_write, "atomic_write_text", write_then_fail)
    with pytest.raises(RuntimeError, match="disk full"):
        rep.write_report(inputs, out)
    after = {p.name: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert after == before
    assert [p.name for p in tmp_path.iterdir()] == ["r"]  # no temporary folder left behind


def test_refuses_to_replace_foreign_folders(tmp_path):
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "keep.txt").write_text("x")
    assert main(["report", str(SINGLE), "-o", str(tmp_path / "data")]) == 2
    assert (tmp_path / "data" / "keep.txt").read_text() == "x"
    src, _ = _fake_outdir(tmp_path)
    with pytest.raises(NestDesignError, match="holds the input"):
        rep.report(src, src)


def test_bad_sources_are_user_errors(tmp_path, capsys):
    (tmp_path / "a.yaml").write_text("x: 1\n")
    (tmp_path / "b.yaml").write_text("x: 1\n")
    assert main(["report", str(tmp_path), "-o", str(tmp_path / "o")]) == 2
    assert "exactly one spec" in capsys.readouterr().err
    (tmp_path / "d.json").write_text("{}")
    assert main(["report", str(tmp_path / "d.json"), "-o", str(tmp_path / "o")]) == 2
    assert main(["report", str(tmp_path / "missing"), "-o", str(tmp_path / "o")]) == 2


def test_residuals_restored_for_a_model_loaded_from_yaml():
    """A plant YAML keeps no residual arrays; the report recomputes them: their chi2 is the stored one."""
    from nestdesign.io import read_response
    from nestdesign.plant import load_plant

    path = ROOT / "plants" / "dws_fsm_h.yaml"  # committed: a missing file fails the test
    model, meas = load_plant(path), read_response(ROOT / "plants" / "dws_fsm_h.txt")
    assert model.stats.residual is None
    st = rep.with_residuals(model, meas).stats
    assert st.f_hz[0] >= model.band_hz[0] and st.f_hz[-1] <= model.band_hz[1]
    assert np.sum(np.abs(st.residual / st.sigma) ** 2) == pytest.approx(model.stats.chi2, rel=1e-6)


def test_violated_goal_is_flagged_in_the_page(tmp_path):
    out = tmp_path / "r"
    assert (
        main(["report", str(SINGLE), "--set", "axes.h.dws.goals.pm_min_deg=80", "-o", str(out)])
        == 0
    )
    html = (out / "index.html").read_text(encoding="utf-8")
    doc = json.loads((out / "summary.json").read_text())
    (bad,) = [g for g in doc["goals"] if not g["met"]]
    assert bad["goal"] == "pm_min_deg" and bad["slack"] < 0 and doc["verdict"] == "violated"
    assert f"✗ 1 of {len(doc['goals'])} goals violated" in html
    row = re.search(r'<tr class="fail">(.*?)</tr>', html).group(1)
    assert "pm_min_deg" in row and "≥ 80°" in row and f"{100 * bad['slack']:+.1f} %" in row
    overview = html[html.index('id="overview-table"') :]
    assert "5/6" in overview[: overview.index("</table>")]


def test_pyproject_ships_the_stylesheet():
    """The CSS is read with importlib.resources, so an installed wheel must contain it."""
    import fnmatch
    import tomllib

    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    patterns = cfg["tool"]["setuptools"]["package-data"]["nestdesign.report.html"]
    assert any(fnmatch.fnmatch("report.css", p) for p in patterns)
