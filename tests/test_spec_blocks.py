"""Plant-block registry and block parameters: one registry entry is a new block type everywhere;
plant and compensator blocks take their parameters the same way; nothing is silently reinterpreted."""

from __future__ import annotations

import copy
import json
import warnings
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from nestdesign import SpecError
from nestdesign.analysis import analyze
from nestdesign.analysis.loops import NestedSystem
from nestdesign.pipeline import fit_spec_plants, run_pipeline
from nestdesign.errors import SpecDeprecationWarning
from nestdesign.lti.zpk import Zpk
from nestdesign.report.html.plants import plant_block_text
from nestdesign.sim.from_spec import axis_config_from_spec
from nestdesign.spec import (
    PLANT_BLOCKS,
    ParamSpec,
    PlantBlockType,
    json_schema,
    load_spec,
    load_spec_dict,
    register_plant_block,
    roots_from_hz,
    unregister_plant_block,
)
from nestdesign.tuning.diagnose import loop_delay_s, phase_limit
from nestdesign.units import TWO_PI

ROOT = Path(__file__).resolve().parents[1]
SINGLE = ROOT / "specs" / "single-loop.yaml"
NESTED = ROOT / "specs" / "grace-fo-nested.yaml"


def _single() -> dict:
    return yaml.safe_load(SINGLE.read_text())


def _with_plant(blocks: list[dict]) -> dict:
    d = _single()
    d["axes"]["h"]["dws"]["plant"] = blocks
    return d


# ------------------------------------------------------------------ a new block type = one entry
@pytest.fixture
def pure_gain_db():
    bt = register_plant_block(PlantBlockType(
        "pure_gain_db",
        (ParamSpec("gain_db", "real", lo=-200.0, hi=200.0), ParamSpec("delay_s", "delay", 0.0, required=False)),
        "a static gain written in dB, with an optional delay",
        zpk=lambda b, env: Zpk([], [], 10.0 ** (b.gain_db / 20.0), b.delay_s),
        describe=lambda b, fmt: f"gain {b.gain_db:+.3g} dB",
    ))
    yield bt
    unregister_plant_block("pure_gain_db")
    assert "pure_gain_db" not in PLANT_BLOCKS


def test_new_block_type_reaches_schema_analysis_simulation_and_report(pure_gain_db):
    d = _single()
    fsm = d["axes"]["h"]["dws"]["plant"][0]
    # the same loop twice: the gain as a registered dB block and as the built-in linear gain block
    with_db = _with_plant([fsm, {"type": "pure_gain_db", "gain_db": 6.0}])
    with_k = _with_plant([fsm, {"type": "gain", "k": 10 ** (6.0 / 20.0)}])
    s_db, s_k = load_spec_dict(with_db), load_spec_dict(with_k)

    # schema: validated (a key it does not declare is refused, naming the type) and in the JSON schema
    bad = copy.deepcopy(with_db)
    bad["axes"]["h"]["dws"]["plant"][1]["k"] = 2.0
    with pytest.raises(SpecError, match=r"plant\.1\.k: found key 'k', which plant block 'pure_gain_db' does not use"):
        load_spec_dict(bad)
    bad["axes"]["h"]["dws"]["plant"][1] = {"type": "pure_gain_db", "gain_db": 900}
    with pytest.raises(SpecError, match=r"plant\.1\.gain_db: found 900, expected a number in \[-200, 200\]"):
        load_spec_dict(bad)
    titles = [b["title"] for b in json_schema()["$defs"]["PlantBlock"]["oneOf"]]
    assert "pure_gain_db" in titles

    # analysis: the same loop as with the linear gain (independent reference: the gain block)
    a_db, a_k = analyze(s_db, raw=False), analyze(s_k, raw=False)
    m_db, m_k = a_db.loops["h.dws"].margins, a_k.loops["h.dws"].margins
    assert m_db.ugf_hz == pytest.approx(m_k.ugf_hz, rel=1e-12)
    assert m_db.phase_margin_deg == pytest.approx(m_k.phase_margin_deg, rel=1e-12)
    f = np.array([1.0, 100.0, 1000.0])
    p_db = NestedSystem(s_db).plant_response("h.dws", f, view="continuous")
    p_fsm = Zpk(roots_from_hz([], "z"), roots_from_hz([{"f_hz": 838.0, "q": 0.9615}], "p"), 27723600.0,
                3.478e-4).response(f)
    np.testing.assert_allclose(p_db, p_fsm * 10 ** 0.3, rtol=1e-12)
    # closed-loop pole check and integrator count see the new block through its zpk
    assert NestedSystem(s_db).rational_open_loop("h.dws").k == pytest.approx(
        NestedSystem(s_k).rational_open_loop("h.dws").k, rel=1e-12)

    # report: described by its own describe()
    inputs = SimpleNamespace(display_path=str)
    assert plant_block_text(inputs, s_db.loop("h.dws").plant[1]) == "gain +6 dB"


def test_new_block_type_reaches_tune_diagnostics_and_run(pure_gain_db, tmp_path):
    d = _single()
    fsm = d["axes"]["h"]["dws"]["plant"][0]
    # reference: the same loop with the built-in gain and delay blocks
    with_db = _with_plant([fsm, {"type": "pure_gain_db", "gain_db": 6.0, "delay_s": 1e-4}])
    with_ref = _with_plant([fsm, {"type": "gain", "k": 10 ** (6.0 / 20.0)}, {"type": "delay", "delay_s": 1e-4}])
    s_db, s_ref = load_spec_dict(with_db), load_spec_dict(with_ref)

    # tuning diagnostics: the loop delay sees the block's delay through its registry entry:
    # half a sample of computation + half a sample of ZOH + the FSM's 347.8 us + the block's 100 us
    fs = 19531.25
    assert loop_delay_s(s_db, "h.dws") == pytest.approx(0.5 / fs + 0.5 / fs + 3.478e-4 + 1e-4, rel=1e-12)
    f = np.geomspace(90.0, 115.0, 5)
    np.testing.assert_allclose(phase_limit(NestedSystem(s_db), "h.dws", f),
                               phase_limit(NestedSystem(s_ref), "h.dws", f), rtol=1e-12)

    # nestdesign run: nothing to fit, analysed and reported like the reference loop
    p = tmp_path / "db.yaml"
    p.write_text(yaml.safe_dump(with_db))
    assert fit_spec_plants(load_spec(p), cache_dir=tmp_path / "c")[1] == []
    res = run_pipeline(p, tmp_path / "out", tune=False, raw=False, cache_dir=tmp_path / "c")
    pm = json.loads(res.summary_json.read_text())["loops"]["h.dws"]["phase_margin_deg"]
    assert pm == pytest.approx(analyze(s_ref, raw=False).loops["h.dws"].margins.phase_margin_deg, rel=1e-9)
    assert "gain +6 dB" in res.index_html.read_text()


def test_new_block_type_in_the_simulated_aocs_chain(pure_gain_db, tmp_path):
    d = yaml.safe_load(NESTED.read_text())
    base_dir = NESTED.parent
    plants = d["axes"]["h"]["aocs"]["plant"]
    plants.insert(3, {"type": "pure_gain_db", "gain_db": -20.0})
    p = tmp_path / "n.yaml"
    # keep relative paths meaning the same: write next to the shipped spec's folder layout
    txt = yaml.safe_dump(d).replace("../plants/", str(base_dir.parent / "plants") + "/")
    p.write_text(txt)
    cfg_new = axis_config_from_spec(load_spec(p), "h")
    cfg_ref = axis_config_from_spec(load_spec(NESTED), "h")
    # a static block after the hexapod scales the hexapod -> FSM map; everything else is unchanged
    assert cfg_new.m_fsm_from_hex == pytest.approx(0.1 * cfg_ref.m_fsm_from_hex, rel=1e-12)


def test_registering_a_type_twice_or_removing_a_built_in_is_refused(pure_gain_db):
    with pytest.raises(ValueError, match="registered already"):
        register_plant_block(pure_gain_db)
    with pytest.raises(ValueError, match="built in"):
        unregister_plant_block("lowpass")


# ------------------------------------------------------------------ no silent reinterpretation
def test_plant_lowpass_inline_means_what_it_says():
    # issue 13.3: {type: lowpass, order: 2, params: {f_hz: 838, q: 0.96}} built a first-order plant
    f = np.array([838.0])
    inline = load_spec_dict(_with_plant([{"type": "lowpass", "f_hz": 838.0, "order": 2, "q": 0.96}]))
    mag = abs(NestedSystem(inline).plant_response("h.dws", f, view="continuous")[0])
    assert mag == pytest.approx(0.96, rel=1e-12)  # |H(j w0)| = Q for w0^2 / (s^2 + w0 s / Q + w0^2)
    with pytest.warns(SpecDeprecationWarning, match="write the parameters inline"):
        old = load_spec_dict(_with_plant([{"type": "lowpass", "order": 2, "params": {"f_hz": 838.0, "q": 0.96}}]))
    assert abs(NestedSystem(old).plant_response("h.dws", f, view="continuous")[0]) == pytest.approx(0.96, rel=1e-12)
    first = load_spec_dict(_with_plant([{"type": "lowpass", "f_hz": 838.0}]))
    assert abs(NestedSystem(first).plant_response("h.dws", f, view="continuous")[0]) == pytest.approx(
        1 / np.sqrt(2), rel=1e-12)


@pytest.mark.parametrize("block, match", [
    ({"type": "lowpass", "f_hz": 838.0, "kind": "cic"},
     r"plant\.0\.kind: found key 'kind', which plant block 'lowpass' does not use; expected its keys: "
     r"type, name, f_hz, order, q, zeta"),
    ({"type": "gain", "k": 2.0, "delay_s": 0.1},
     r"plant\.0\.delay_s: found key 'delay_s', which plant block 'gain' does not use"),
    ({"type": "decimator", "fs_hz": 10.0, "f_hz": 3.0}, r"which plant block 'decimator' does not use"),
    ({"type": "zoh"}, r"plant\.0\.fs_hz: missing; plant block 'zoh' needs 'fs_hz'"),
    ({"type": "lowpass", "f_hz": 838.0, "q": 0.7, "zeta": 0.5}, r"found both q \(0.7\) and zeta \(0.5\)"),
    ({"type": "lowpass", "params": {"f_hz": 838.0}, "f_hz": 838.0}, r"both inline and under params"),
    ({"type": "gain", "params": {"k": 2.0}}, r"found key 'params', which plant block 'gain' does not use"),
    ({"type": "lowpass", "f_hz": {"value": 838.0}}, r"expected a fixed value"),
    ({"type": "wobble"}, r"plant\.0\.type: found 'wobble', expected a plant block type, one of \["),
])
def test_plant_block_errors_name_the_type_and_its_keys(block, match):
    with pytest.raises(SpecError, match=match) as err:
        load_spec_dict(_with_plant([block]))
    assert "Value error" not in str(err.value) and "Input should" not in str(err.value)


def test_zeta_is_accepted_wherever_q_is():
    f = np.array([838.0])
    z = load_spec_dict(_with_plant([{"type": "lowpass", "f_hz": 838.0, "order": 2, "zeta": 0.52}]))
    assert z.loop("h.dws").plant[0].q == pytest.approx(1 / 1.04, rel=1e-15)
    assert abs(NestedSystem(z).plant_response("h.dws", f, view="continuous")[0]) == pytest.approx(1 / 1.04)
    # zpk roots
    r = load_spec_dict(_with_plant([{"type": "zpk", "poles_hz": [{"f_hz": 838.0, "zeta": 0.52}], "k": 1.0}]))
    poles = roots_from_hz(r.loop("h.dws").plant[0].poles_hz)
    w = TWO_PI * 838.0
    np.testing.assert_allclose(sorted(p.real for p in poles), [-0.52 * w] * 2, rtol=1e-12)
    # a compensator notch, fixed and tunable (bounds swap: a larger zeta is a smaller Q)
    d = _single()
    d["axes"]["h"]["dws"]["compensator"].append({"type": "notch", "f_hz": 500.0,
                                                 "zeta": {"value": 0.25, "min": 0.05, "max": 0.5}})
    q = load_spec_dict(d).loop("h.dws").compensator[3].params["q"]
    assert (q.value, q.min, q.max) == pytest.approx((2.0, 1.0, 10.0))


def test_compensator_unused_key_and_out_of_bounds_start_are_one_clean_line(tmp_path):
    d = _single()
    d["axes"]["h"]["dws"]["compensator"][0]["k"] = {"value": 1e9, "min": 50.0, "max": 5000.0}
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(SpecError) as err:
        load_spec(p)
    assert str(err.value) == (f"{p}: axes.h.dws.compensator.0.k.value: found 1000000000.0, expected a start "
                              "value within [min, max] = [50.0, 5000.0]")


def test_shipped_specs_use_no_deprecated_form():
    with warnings.catch_warnings():
        warnings.simplefilter("error", SpecDeprecationWarning)
        for p in sorted((ROOT / "specs").glob("*.yaml")) + sorted((ROOT / "tests" / "data").glob("*.yaml")):
            try:
                load_spec(p)
            except SpecError as exc:  # data files that are meant to be wrong are not specs
                assert "schema" in str(exc) or "axes" in str(exc), exc
