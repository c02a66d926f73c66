"""`nestdesign fit` and `nestdesign fit-matrix` end to end on synthetic files."""

from __future__ import annotations

from nestdesign.io import write_csv

import numpy as np
import pytest

from nestdesign.cli import main
from nestdesign.commands.fit import parse_delay, parse_order
from nestdesign.errors import FitError
from nestdesign.plant import load_coupling_matrix, load_plant

from fit_helpers import TWO_PI, synthetic


def _csv(tmp_path, name, zeros, poles, k, f, **kw):
    resp, _ = synthetic(zeros, poles, k, f, **kw)
    return str(write_csv(resp, tmp_path / f"{name}.csv"))


def test_fit_writes_yaml_and_plot(tmp_path, capsys):
    f = np.geomspace(1e-3, 1.0, 120)
    tau_m, delay = 0.774, 0.1  # hexapod plant of the physics sheet
    path = _csv(tmp_path, "hex", [], [-1 / tau_m], 1 / tau_m, f, delay_s=delay, seed=4)
    out, png = tmp_path / "hex.yaml", tmp_path / "fit.png"
    assert main(["fit", path, "-o", str(out), "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "poles   0.20" in text and "Hz (real)" in text and "delay" in text and "chi2" in text
    m = load_plant(out)
    assert m.delay_s == pytest.approx(delay, abs=5 * m.delay_sigma_s)
    assert m.poles[0].real == pytest.approx(-1 / tau_m, rel=0.01)
    assert m.provenance["source"]["sha256"]
    assert png.stat().st_size > 10_000


def test_fit_options_and_user_errors(tmp_path, capsys):
    f = np.geomspace(1.0, 1e3, 80)
    path = _csv(tmp_path, "p", [], [-TWO_PI * 30.0], TWO_PI * 30.0, f, seed=1)
    assert main(["fit", path, "--order", "0,1", "--delay", "none", "--band", "2", "500"]) == 0
    assert "delay   0 us" in capsys.readouterr().out
    assert main(["fit", path, "--order", "x,y"]) == 2
    assert "error: --order" in capsys.readouterr().err
    assert main(["fit", str(tmp_path / "missing.csv")]) == 2
    assert parse_delay("1e-4,2e-4") == (1e-4, 2e-4) and parse_delay("none") is None
    assert parse_order("auto") == "auto" and parse_order("2,4") == (2, 4)
    with pytest.raises(FitError):
        parse_delay("soon")


def test_fit_matrix_command(tmp_path, capsys):
    f = np.geomspace(1e-3, 0.3, 40)
    m2 = np.array([[-0.4997, -0.0180], [0.0189, -0.5571]])
    paths = []
    for i in range(2):
        for j in range(2):
            paths.append(_csv(tmp_path, f"m{i}{j}", [], [], m2[i, j], f, seed=10 * i + j,
                              coherence=0.99999))
    out = tmp_path / "m2.yaml"
    assert main(["fit-matrix", *paths, "--name", "matrix2", "-o", str(out)]) == 0
    assert "rotation" in capsys.readouterr().out
    cm = load_coupling_matrix(out)
    np.testing.assert_allclose(cm.matrix, m2, atol=5e-4)
    assert cm.name == "matrix2"


def test_cli_imports_only_the_named_command():
    """``nestdesign fit ...`` imports no other sub-command (each costs import time); an unknown
    word still gets the full list of choices."""
    import subprocess
    import sys

    code = ("import sys\nfrom nestdesign.cli import main\n"
            "try:\n    main(['fit', '--help'])\nexcept SystemExit:\n    pass\n"
            "print(sorted(m for m in sys.modules if m.startswith('nestdesign.commands.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    loaded = out.stdout.strip().splitlines()[-1]
    assert "'nestdesign.commands.fit'" in loaded and "nestdesign.commands.tune" not in loaded
    with pytest.raises(SystemExit):
        main(["fitt"])
