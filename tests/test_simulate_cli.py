"""``nestdesign simulate``: output files, JSON keys, user errors."""

from __future__ import annotations

import json
from pathlib import Path

from nestdesign.cli import main


def test_cli_writes_simulation_json_and_figures(tmp_path, capsys):
    out = tmp_path / "sim"
    rc = main(["simulate", "paper", "--duration", "1h", "--inner-rate", "2441.40625", "--seed", "7", "-o", str(out)])
    assert rc == 0
    doc = json.loads((out / "simulation.json").read_text())
    assert doc["seed"] == 7 and doc["schema"] == "nestdesign-simulation" and doc["duration_s"] == 3600
    keys = {"pointing_std_fsm_only_rad", "pointing_std_nested_rad", "pointing_improvement_db",
            "ttl_suppression_below_6mhz", "ttl_suppression_below_0p45mhz", "saa_peak_rad"}
    for ax in ("h", "v"):
        assert keys <= set(doc["axes"][ax])
        assert doc["axes"][ax]["pointing_std_nested_rad"] < doc["axes"][ax]["pointing_std_fsm_only_rad"]
    assert len(doc["provenance"]["inputs_sha256"]) == 64
    for name in ("attitude.png", "pointing_asd.png", "lps.png"):
        assert (out / name).read_bytes()[:4] == b"\x89PNG"
    printed = capsys.readouterr().out
    assert "improvement" in printed
    tt = doc["ttl_total"]
    assert f"nested max {tt['ttl_nested_max_m_rthz'] * 1e12:.3g} pm/rtHz" in printed
    assert ("crossover none" if tt["ttl_crossover_hz"] is None
            else f"crossover {tt['ttl_crossover_hz'] * 1e3:.3g} mHz") in printed


def test_cli_user_errors_exit_2(tmp_path, capsys):
    assert main(["simulate", "paper", "--duration", "soon", "-o", str(tmp_path / "x")]) == 2
    assert "duration" in capsys.readouterr().err
    assert main(["simulate", str(tmp_path / "missing.yaml"), "-o", str(tmp_path / "y")]) == 2


def test_python_dash_m_nestdesign_runs_the_cli():
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "nestdesign", "simulate", "--help"], check=False, capture_output=True,
                       text=True,
                       cwd=Path(__file__).resolve().parents[1], timeout=120)
    assert r.returncode == 0 and "--workers" in r.stdout
