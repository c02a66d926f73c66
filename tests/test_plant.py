"""PlantModel: evaluation against independent references, YAML round trip and validation."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from scipy import signal

from nestdesign import SpecError
from nestdesign.plant import CouplingMatrix, PlantModel, load_coupling_matrix, load_plant

from fit_helpers import TWO_PI, pair

F = np.geomspace(0.1, 1e4, 50)


def _model(**kw):
    return PlantModel(zeros=[TWO_PI * 300.0], poles=pair(40.0, 8.0) + [0j], k=-3.0e4,
                      delay_s=2e-4, band_hz=(0.1, 1e4), name="demo", **kw)


def test_response_matches_scipy_freqs_zpk():
    m = _model()
    w, h = signal.freqs_zpk(m.zeros, m.poles, m.k, worN=TWO_PI * F)
    np.testing.assert_allclose(m.response(F), h * np.exp(-1j * w * m.delay_s), rtol=1e-10)
    assert m.to_zpk().delay_s == 2e-4


def test_to_control_keeps_delay_separate_or_as_pade():
    m = _model()
    tf = m.to_control(delay="drop")
    h_tf = np.array([complex(tf(1j * TWO_PI * f)) for f in F[:20]])
    np.testing.assert_allclose(h_tf * np.exp(-1j * TWO_PI * F[:20] * m.delay_s), m.response(F[:20]),
                               rtol=1e-9)
    tf6 = m.to_control(pade_order=6)
    low = F[F < 200]
    h6 = np.array([complex(tf6(1j * TWO_PI * f)) for f in low])
    np.testing.assert_allclose(h6, m.response(low), rtol=1e-6)


def test_yaml_round_trip_is_exact_and_readable(tmp_path):
    m = _model(poles_sigma=np.array([1 + 2j, 1 + 2j, 0j]), k_sigma=10.0)
    p = m.save(tmp_path / "demo.yaml")
    doc = yaml.safe_load(p.read_text())
    assert doc["schema"] == "nestdesign-plant" and doc["schema_version"] == 1
    pole_pair = [d for d in doc["poles"] if d.get("pair")][0]
    assert pole_pair["f_hz"] == pytest.approx(40.0) and pole_pair["q"] == pytest.approx(8.0)
    assert len(doc["poles"]) == 2  # the pair once, the integrator once
    back = load_plant(p)
    np.testing.assert_allclose(back.response(F), m.response(F), rtol=1e-12)
    assert back.k_sigma == 10.0 and back.name == "demo"
    np.testing.assert_allclose(np.sort_complex(back.poles_sigma), np.sort_complex(m.poles_sigma))


def test_hand_written_f_q_entries(tmp_path):
    text = """schema: nestdesign-plant
schema_version: 1
gain: 1.0
zeros: [{f_hz: 100.0, q: -0.5}]
poles: [{f_hz: 10.0, q: 0.5}, {f_hz: 1000.0, q: 10.0}, {f_hz: 0}]
"""
    (tmp_path / "h.yaml").write_text(text)
    m = load_plant(tmp_path / "h.yaml")
    np.testing.assert_allclose(m.zeros, [TWO_PI * 100.0])
    expected = np.array([-TWO_PI * 10.0, *pair(1000.0, 10.0), 0j])
    np.testing.assert_allclose(np.sort_complex(m.poles), np.sort_complex(expected), atol=1e-9)


@pytest.mark.parametrize(
    "patch, match",
    [
        ({"gian": 1.0}, "unknown key"),
        ({"schema": "other"}, "schema"),
        ({"schema_version": 2}, "schema_version"),
        ({"poles": [{"f_hz": 1.0, "qq": 2}]}, r"poles\[0\]: unknown key"),
        ({"poles": [{"f_hz": 1.0, "q": 0.2}]}, r"q: \|q\|"),
    ],
)
def test_invalid_files_name_the_key(tmp_path, patch, match):
    doc = _model().to_dict()
    doc.update(patch)
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump(doc))
    with pytest.raises(SpecError, match=match):
        load_plant(tmp_path / "bad.yaml")


def test_str_lists_roots_in_hz_with_q():
    text = str(_model())
    assert "40 Hz, Q = 8" in text and "300 Hz (real RHP)" in text and "200 us" in text


def test_unpaired_complex_root_rejected():
    with pytest.raises(SpecError, match="conjugate"):
        PlantModel(zeros=[], poles=[complex(-1, 3)], k=1.0)


def test_coupling_matrix_yaml_round_trip(tmp_path):
    M = np.array([[-0.4997, -0.0180], [0.0189, -0.5571]])
    cm = CouplingMatrix(M, np.full((2, 2), 1e-4), (0.001, 0.1), 2.0, 0.53, 0.05, False,
                        np.linalg.inv(M), np.full((2, 2), 0.01), 1.1, {"tool": "x"}, "m2")
    back = load_coupling_matrix(cm.save(tmp_path / "m.yaml"))
    np.testing.assert_allclose(back.matrix, M)
    np.testing.assert_allclose(back.inverse, np.linalg.inv(M))
    assert back.name == "m2" and back.chi2_dof == 1.1
    doc = yaml.safe_load((tmp_path / "m.yaml").read_text())
    doc["matrix"] = [[1, 2, 3]]
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump(doc))
    with pytest.raises(SpecError, match="matrix"):
        load_coupling_matrix(tmp_path / "bad.yaml")


def test_shipped_example_plants_load_and_match_their_generating_models():
    from pathlib import Path

    from nestdesign.models import lab as lm

    root = Path(__file__).resolve().parents[1] / "plants"
    f = np.geomspace(1e-3, 1.0, 40)
    for axis in ("h", "v"):
        m = load_plant(root / f"hexapod_{axis}.yaml")
        np.testing.assert_allclose(m.response(f), lm.hexapod_plant(axis, f), rtol=5e-3)
    fd = np.geomspace(1.0, 2000.0, 40)
    m = load_plant(root / "dws_fsm_h.yaml")
    np.testing.assert_allclose(m.response(fd), lm.dws_plant("h", fd), rtol=1e-2)
    cm = load_coupling_matrix(root / "matrix2_fsm_from_hex.yaml")
    np.testing.assert_allclose(cm.matrix, lm.M_FSM_FROM_HEX, atol=5 * cm.sigma.max())


def test_gain_is_a_deprecated_alias_of_k():
    with pytest.warns(DeprecationWarning, match="use k="):
        m = PlantModel(zeros=[], poles=[-3.0], gain=2.5, gain_sigma=0.1)
    assert m.k == 2.5 and m.k_sigma == 0.1
    with pytest.warns(DeprecationWarning, match="PlantModel.k"):
        assert m.gain == 2.5
    with pytest.warns(DeprecationWarning):
        assert m.gain_sigma == 0.1
    with pytest.raises(TypeError, match="not also"):
        PlantModel(zeros=[], poles=[-3.0], k=1.0, gain=2.0)
    # the YAML key stays "gain" (file format unchanged)
    assert m.to_dict()["gain"] == 2.5 and m.to_dict()["gain_sigma"] == 0.1
