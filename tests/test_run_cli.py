"""``nestdesign run``: fit (cached) -> tune -> export -> analyse -> report on a measured single loop."""

from __future__ import annotations

from nestdesign.io import write_csv

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
import yaml

from nestdesign.analysis import analyze
from nestdesign.cli import main
from nestdesign.pipeline import fit_spec_plants
from nestdesign.plant import load_plant
from nestdesign.response import FrequencyResponse
from nestdesign.spec import load_spec
from nestdesign.units import TWO_PI

F0, ZETA, TAU = 838.0, 0.52, 3.478e-4


def true_plant(f):
    s = 1j * TWO_PI * np.asarray(f)
    w = TWO_PI * F0
    return w**2 / (s**2 + 2 * ZETA * w * s + w**2) * np.exp(-s * TAU)


def write_case(folder: Path, *, tunable: bool = True) -> Path:
    """A synthetic measured FSM response (0.1 % noise, seed 3) and a one-loop spec that names it."""
    f = np.geomspace(1.0, 5000.0, 160)
    rng = np.random.default_rng(3)
    h = true_plant(f) * (
        1 + 1e-3 * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size))
    )
    write_csv(FrequencyResponse(f, h, coherence=np.full(f.size, 0.9999), averages=10, name="fsm"), 
        folder / "fsm.csv"
    )
    k = {"value": 700.0, "min": 100.0, "max": 3000.0} if tunable else 700.0
    spec = {
        "schema": "nestdesign-spec",
        "schema_version": 1,
        "name": "measured-loop",
        "axes": {
            "h": {
                "dws": {
                    "fs_hz": 19531.25,
                    "computation_delay_samples": 0.5,
                    "plant": [{"type": "model", "path": "fsm.yaml", "measurement": "fsm.csv"}],
                    "compensator": [{"type": "gain", "k": k}, {"type": "integrator"}],
                    "goals": {"ugf_hz": [90.0, 115.0], "pm_min_deg": 45, "gm_min_db": 6},
                }
            }
        },
        "tuning": {"starts": 2, "seed": 5},
    }
    path = folder / "measured.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def full_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    spec = write_case(d)
    out, cache = d / "out", d / "cache"
    rc = main(["run", str(spec), "-o", str(out), "--cache-dir", str(cache), "--quiet"])
    return rc, spec, out, cache


def test_run_writes_report_design_coefficients_and_fitted_plant(full_run):
    rc, spec, out, cache = full_run
    assert rc == 0
    for rel in (
        "index.html",
        "summary.json",
        "design/design.json",
        "design/tuned.yaml",
        "design/coefficients.json",
    ):
        assert (out / rel).is_file(), rel
    doc = json.loads((out / "summary.json").read_text())
    assert {k: v["status"] for k, v in doc["stages"].items()} == {
        "fit": "done",
        "tune": "done",
        "export": "done",
        "analyze": "done",
        "report": "done",
    }
    assert doc["tuning"]["status"] == "met" and doc["all_goals_met"]
    assert doc["provenance"]["seed"] == 5
    assert doc["provenance"]["inputs"]["design"]["path"] == "design/design.json"
    # the raw measurement gives the raw-data view beside the model
    assert doc["loops"]["h.dws"]["raw"]["ugf_hz"] == pytest.approx(
        doc["loops"]["h.dws"]["ugf_hz"], rel=0.05
    )
    # one fit, cached under the source sha, copied into the report; it recovers the true plant
    (cached,) = list(cache.glob("fsm-*.yaml"))
    assert (out / "plants" / cached.name).read_text() == cached.read_text()
    model = load_plant(cached)
    f = np.geomspace(1.0, 3000.0, 50)
    assert np.max(np.abs(model.response(f) / true_plant(f) - 1)) < 0.02
    html = (out / "index.html").read_text(encoding="utf-8")
    assert 'id="summary-table"' in html and cached.name in html
    names = {p.name for p in (out / "figures").iterdir()}
    assert {
        "h.dws.bode.png",
        "h.dws.nyquist.png",
        "h.dws.sensitivity.png",
        "tuning-history.png",
        f"plant.{cached.stem}.png",
    } <= names


def test_tuned_spec_reanalyses_to_the_reported_margins(full_run):
    _, _, out, _ = full_run
    doc = json.loads((out / "summary.json").read_text())
    res = analyze(load_spec(out / "design" / "tuned.yaml"))
    assert res.loops["h.dws"].margins.ugf_hz == pytest.approx(
        doc["loops"]["h.dws"]["ugf_hz"], rel=1e-9
    )
    coeffs = json.loads((out / "design" / "coefficients.json").read_text())
    assert coeffs["loops"]["h.dws"]["fs_hz"] == 19531.25


def test_second_run_uses_the_fit_cache_and_default_out(full_run, tmp_path, monkeypatch, capsys):
    _, spec, _, cache = full_run
    (cached,) = list(cache.glob("fsm-*.yaml"))
    mtime = cached.stat().st_mtime_ns
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(spec), "--no-tune", "--cache-dir", str(cache)]) == 0  # with progress display
    err = capsys.readouterr().err
    for line in ("✓ fit      cached: 1 cached", "– tune     skipped", "✓ report   done"):
        assert line in err
    out = tmp_path / "reports" / "measured-loop"
    doc = json.loads((out / "summary.json").read_text())
    st = {k: v["status"] for k, v in doc["stages"].items()}
    assert st == {
        "fit": "cached",
        "tune": "skipped",
        "export": "done",
        "analyze": "done",
        "report": "done",
    }
    assert cached.stat().st_mtime_ns == mtime
    assert (out / "design" / "coefficients.json").exists() and not (
        out / "design" / "design.json"
    ).exists()
    assert any(n.startswith("tune: skipped") for n in doc["notes"])


def test_fit_stage_keeps_an_up_to_date_model(tmp_path):
    spec_path = write_case(tmp_path, tunable=False)
    spec = load_spec(spec_path)
    _, recs = fit_spec_plants(spec, cache_dir=tmp_path / "c")
    assert [r.status for r in recs] == ["fitted"]
    # save the fit where the spec expects it: next time it is used as is, spec unchanged
    recs[0].model.save(tmp_path / "fsm.yaml")
    again, recs2 = fit_spec_plants(spec, cache_dir=tmp_path / "c")
    assert [r.status for r in recs2] == ["up to date"] and again is spec
    # a changed measurement makes it stale: refitted (cache key = new sha256)
    (tmp_path / "fsm.csv").write_text(
        (tmp_path / "fsm.csv").read_text().replace("# averages: 10", "# averages: 11")
    )
    _, recs3 = fit_spec_plants(spec, cache_dir=tmp_path / "c")
    assert [r.status for r in recs3] == ["fitted"] and len(
        list((tmp_path / "c").glob("*.yaml"))
    ) == 2


def test_failing_stage_leaves_no_output(tmp_path, capsys):
    spec_path = write_case(tmp_path, tunable=False)
    (tmp_path / "fsm.csv").unlink()
    out = tmp_path / "out"
    assert (
        main(["run", str(spec_path), "-o", str(out), "--cache-dir", str(tmp_path / "c"), "--quiet"])
        == 2
    )
    assert "error:" in capsys.readouterr().err
    assert not out.exists() and [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_report_of_a_run_folder_reads_its_design(full_run):
    from nestdesign.report import collect_inputs, report

    _, _, out, _ = full_run
    inputs = collect_inputs(out)  # a run folder: its design/ holds tuned.yaml, design.json, coefficients
    assert inputs.design["status"] == "met" and "h.dws" in inputs.coefficients["loops"]
    assert inputs.files["spec"].endswith("design/tuned.yaml")
    with pytest.raises(Exception, match="holds the input"):
        report(out, out)
