"""import-foton: a running foton module (fixture in foton's own layout) as a spec compensator that
discretises back to the running filter."""

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from nestdesign.analysis.loops import NestedSystem
from nestdesign.cli import main
from nestdesign.errors import ExportError
from nestdesign.export import import_foton, write_coefficients
from nestdesign.export.formats.foton import parse_foton
from nestdesign.lti.c2d import discretize, inverse_tustin
from nestdesign.spec import load_spec

ROOT = Path(__file__).parent.parent
DATA = Path(__file__).parent / "data"
K1 = DATA / "foton_k1_style.txt"


def test_inverse_tustin_undoes_tustin():
    ff = parse_foton(K1.read_text())
    f = np.geomspace(1e-3, 0.45 * 2048, 300)
    for name, mod in ff.modules.items():
        d = mod.controller()
        back = discretize(inverse_tustin(d), d.fs_hz, "tustin")
        np.testing.assert_allclose(back.response(f), d.response(f), rtol=1e-9, err_msg=name)


@pytest.mark.parametrize("module,sections,tol", [
    ("ETMX_TM_OPLEV_TILT_YAW", None, 1e-9),
    ("ETMX_MN_DAMP_L", None, 1e-9),
    ("ETMX_TM_OPLEV_TILT_PIT", [1, 2], 1e-9),
    ("ETMX_TM_OPLEV_TILT_PIT", None, 1e-4),  # elliptic zeros on the axis: Q written as 1e6
])
def test_block_in_a_spec_reproduces_the_running_filter(tmp_path, module, sections, tol):
    r = import_foton(K1, module, sections=sections)
    assert r.block_error <= tol
    loop = r.spec_loop()
    spec = load_spec(ROOT / "specs" / "single-loop.yaml", overrides=[
        f"axes.h.dws.fs_hz={loop['fs_hz']}",
        "axes.h.dws.discretization={method: tustin}",
        f"axes.h.dws.compensator={yaml.safe_dump(loop['compensator'], default_flow_style=True).strip()}",
    ])
    dc = NestedSystem(spec, {}).discrete_compensator("h.dws")
    f = np.geomspace(1e-3, 0.45 * 2048, 300)
    h_run = r.controller.response(f)
    keep = np.abs(h_run) > 1e-9 * np.max(np.abs(h_run))
    rel = np.max(np.abs(dc.response(f)[keep] / h_run[keep] - 1))
    assert rel <= max(tol, r.block_error * 1.01), rel


def test_own_export_imports_back(tmp_path):
    res = write_coefficients(DATA / "design_tuned_nested.json", tmp_path, "foton")
    cs = res.coefficients
    r = import_foton(tmp_path / "foton_19531Hz.txt", "H_DWS")
    f = np.geomspace(1.0, 9000.0, 100)
    # the file carries the exact rate (19531.25), so the import is the exported controller
    assert r.fs_hz == 19531.25 and r.sections == (1,)
    np.testing.assert_allclose(r.controller.response(f), cs.loops["h.dws"].response(f), rtol=1e-9)


def test_errors():
    with pytest.raises(ExportError, match="no module 'X'"):
        import_foton(K1, "X")
    with pytest.raises(ExportError, match=r"no FM\[3\]"):
        import_foton(K1, "ETMX_MN_DAMP_L", sections=[3])
    with pytest.raises(ExportError, match="1-10"):
        import_foton(K1, "ETMX_MN_DAMP_L", sections=[0])
    with pytest.raises(ExportError, match="cannot read"):
        import_foton(DATA / "missing.txt", "X")


def test_cli(tmp_path, capsys):
    out = tmp_path / "loop.yaml"
    assert main(["import-foton", str(K1), "--module", "ETMX_TM_OPLEV_TILT_YAW", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert text.startswith("# ETMX_TM_OPLEV_TILT_YAW from ") and "FM1,5 (boost, notch16)" in text
    loop = yaml.safe_load(out.read_text())
    assert loop["fs_hz"] == 2048.0 and loop["compensator"][0]["type"] == "zpk"
    assert main(["import-foton", str(K1), "--module", "ETMX_TM_OPLEV_TILT_PIT", "--sections", "1,2",
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["sections"] == [1, 2] and doc["names"] == ["lead", "int"] and doc["block_error"] < 1e-9
    assert main(["import-foton", str(K1), "--module", "NOPE"]) == 2
    assert "no module 'NOPE'" in capsys.readouterr().err
    assert main(["import-foton", str(K1), "--module", "ETMX_MN_DAMP_L", "--sections", "x"]) == 2
