"""The report's simulation section (issue 15.6/15.7): simulation.json metrics with their seed
statistics, the budget's gain on the same band, the simulation's figures embedded."""

from __future__ import annotations

import base64
import json
import math
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import pytest

from nestdesign.cli import main
from nestdesign.errors import NestDesignError
from nestdesign.lti.spectra import band_limited_rms

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "specs" / "grace-fo-nested-lab.yaml"
IMG_RE = re.compile(r'<img src="data:image/png;base64,([A-Za-z0-9+/=]+)"[^>]*data-file="([^"]+)"')


@pytest.fixture(scope="module")
def lab_report(tmp_path_factory):
    base = tmp_path_factory.mktemp("simrep")
    sim = base / "sim"
    assert main(["simulate", str(LAB), "--duration", "2h", "--config", "both", "--seeds", "2", "--workers", "1",
                 "-o", str(sim)]) == 0
    rep = base / "rep"
    assert main(["report", str(LAB), "--no-raw", "--simulation", str(sim / "simulation.json"), "-o", str(rep)]) == 0
    return sim, rep


def test_summary_carries_the_simulation_metrics_and_seed_statistics(lab_report):
    sim, rep = lab_report
    doc = json.loads((sim / "simulation.json").read_text())
    s = json.loads((rep / "summary.json").read_text())["simulation"]
    assert s["seeds"] == doc["seeds"]["seeds"] == [0, 1] and s["coupled"] is True
    for ax in ("h", "v"):
        got = s["axes"][ax]["pointing_improvement_db"]
        assert got["value"] == doc["axes"][ax]["pointing_improvement_db"]
        assert {k: got[k] for k in ("median", "p16", "p84", "n")} == doc["seeds"]["axes"][ax]["pointing_improvement_db"]
    assert s["ttl_total"]["ttl_crossover_hz"]["median"] == doc["seeds"]["ttl_total"]["ttl_crossover_hz"]["median"]


def test_budget_gain_is_the_analysis_budget_on_the_simulation_band(lab_report):
    from nestdesign.analysis.core import fsm_only_budgets, pointing_budget
    from nestdesign.analysis.loops import NestedSystem
    from nestdesign.spec import load_spec

    _, rep = lab_report
    s = json.loads((rep / "summary.json").read_text())["simulation"]
    spec = load_spec(LAB)
    fso = fsm_only_budgets(spec)
    for ax in ("h", "v"):
        lo, hi = s["axes"][ax]["band_hz"]
        pb = pointing_budget(NestedSystem(spec), ax)
        assert not any(ls.power_in(lo, hi) for ls in pb.lines.values())  # the orbital lines lie below the band
        # no lines in the band: the band rms is the ASD integral itself
        bn = band_limited_rms(pb.f_hz, pb.total, lo, hi, method="powerlaw")
        bf = band_limited_rms(fso[ax].f_hz, fso[ax].total, lo, hi, method="powerlaw")
        assert s["axes"][ax]["budget_nested_rms_rad"] == pytest.approx(bn, rel=1e-12)
        assert s["axes"][ax]["budget_gain_db"] == pytest.approx(20 * math.log10(bf / bn), rel=1e-12)


def test_html_section_shows_both_gains_and_embeds_the_simulation_figures(lab_report):
    sim, rep = lab_report
    html = (rep / "index.html").read_text(encoding="utf-8")
    sec = html[html.index('<section id="simulation">'):]
    sec = sec[:sec.index("</section>")]
    assert "2 realisations (seeds 0, 1): median [16-84 %]" in sec
    assert "budget +" in sec and "simulation " in sec
    imgs = dict((f, b) for b, f in IMG_RE.findall(sec))
    for name in ("pointing_asd.png", "lps.png", "attitude.png"):
        data = base64.b64decode(imgs[f"figures/simulation.{name}"])
        assert data == (sim / name).read_bytes() == (rep / "figures" / f"simulation.{name}").read_bytes()
    assert '<a href="#simulation">' in html


def test_report_refuses_a_file_that_is_not_a_simulation(tmp_path):
    from nestdesign.report.simulation import read_simulation

    bad = tmp_path / "x.json"
    bad.write_text(json.dumps({"schema": "nestdesign-montecarlo", "axes": {}}))
    with pytest.raises(NestDesignError, match="expected 'nestdesign-simulation'"):
        read_simulation(bad)
    bad.write_text("{")
    with pytest.raises(NestDesignError, match="not valid JSON"):
        read_simulation(bad)


def test_a_simulation_of_another_spec_is_noted(lab_report, tmp_path):
    from nestdesign.report import collect_inputs
    from nestdesign.report.simulation import attach_simulation

    sim, _ = lab_report
    inputs = collect_inputs(ROOT / "specs" / "grace-fo-nested.yaml", raw=False)
    attach_simulation(inputs, sim / "simulation.json")
    assert any("made from another spec" in n for n in inputs.notes)
