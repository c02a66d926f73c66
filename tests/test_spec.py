"""Spec loading: validation errors with key paths, +inherit, --set, JSON schema."""

from pathlib import Path

import pytest
import yaml

from nestdesign import SpecError
from nestdesign.spec import json_schema, load_spec

ROOT = Path(__file__).resolve().parents[1]
SINGLE = ROOT / "specs" / "single-loop.yaml"


def _write(tmp_path: Path, name: str, data) -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data) if not isinstance(data, str) else data)
    return p


def _base() -> dict:
    return yaml.safe_load(SINGLE.read_text())


def test_single_loop_loads_and_hashes():
    spec = load_spec(SINGLE)
    assert spec.loop_names() == ["h.dws"]
    assert spec.loop("h.dws").fs_hz == 19531.25
    assert len(spec.resolved_sha256) == 64
    # the hash is a function of content, not of the file name
    assert load_spec(SINGLE).resolved_sha256 == spec.resolved_sha256


def test_spec_hash_does_not_depend_on_where_the_checkout_lies(tmp_path):
    import shutil

    root = Path(__file__).resolve().parents[1]
    for name in ("specs", "plants"):
        shutil.copytree(root / name, tmp_path / "elsewhere" / name)
    here = load_spec(root / "specs" / "grace-fo-nested.yaml")
    there = load_spec(tmp_path / "elsewhere" / "specs" / "grace-fo-nested.yaml")
    assert str(root) in str(here.to_yaml_dict())  # the resolved spec holds absolute paths ...
    assert here.resolved_sha256 == there.resolved_sha256  # ... its hash does not
    other = load_spec(tmp_path / "elsewhere" / "specs" / "grace-fo-nested.yaml", overrides=["axes.h.dws.fs_hz=10000"])
    assert other.resolved_sha256 != here.resolved_sha256


@pytest.mark.parametrize(
    "mutate, expected",
    [
        (lambda d: d["axes"]["h"]["dws"].__setitem__("fs_hzz", 1.0), "axes.h.dws.fs_hzz: unknown key"),
        (lambda d: d["axes"]["h"]["dws"].__setitem__("fs_hz", "fast"), "axes.h.dws.fs_hz"),
        (lambda d: d["axes"]["h"]["dws"].__setitem__("fs_hz", -5), "axes.h.dws.fs_hz"),
        (lambda d: d["axes"]["h"]["dws"]["compensator"][0].__setitem__("type", "pid9"), "unknown compensator block type 'pid9'"),
        (lambda d: d["axes"]["h"]["dws"]["compensator"][2].__setitem__("f_hz", {"value": 10, "min": 20}), "axes.h.dws.compensator.2"),
        (lambda d: d["axes"]["h"]["dws"]["compensator"][2].__setitem__("fhz", 10), "compensator.2.fhz: found key 'fhz', which compensator block 'lowpass' does not use"),
        (lambda d: d["axes"]["h"]["dws"]["plant"][0].__setitem__("type", "wobble"), "axes.h.dws.plant.0.type"),
        (lambda d: d["axes"]["h"]["dws"]["plant"].append({"type": "matrix", "name": "m9"}), "plant.1.name: found matrix 'm9', which is not defined"),
        (lambda d: d["axes"]["h"]["dws"]["goals"].__setitem__("pm_min_deg", 120), "axes.h.dws.goals.pm_min_deg"),
        (lambda d: d.__setitem__("schema_version", 7), "schema_version"),
    ],
)
def test_bad_specs_name_file_and_key_path(tmp_path, mutate, expected):
    d = _base()
    mutate(d)
    p = _write(tmp_path, "bad.yaml", d)
    with pytest.raises(SpecError) as err:
        load_spec(p)
    msg = str(err.value)
    assert str(p) in msg
    assert expected in msg


def test_yaml_syntax_error_names_line(tmp_path):
    p = _write(tmp_path, "broken.yaml", "axes:\n  h: [1, 2\n")
    with pytest.raises(SpecError, match=r"broken.yaml: line \d+"):
        load_spec(p)


def test_inherit_merges_and_null_deletes(tmp_path):
    base = _base()
    base["axes"]["h"]["aocs"] = {
        "fs_hz": 2.0,
        "plant": [{"type": "closed_loop", "loop": "dws"}, {"type": "gain", "k": 1.0}],
        "compensator": [{"type": "gain", "k": 0.4}, {"type": "integrator"}],
    }
    _write(tmp_path, "base.yaml", base)
    child = _write(tmp_path, "child.yaml", {"+inherit": "base.yaml", "name": "child",
                                            "axes": {"h": {"aocs": None, "dws": {"fs_hz": 10000.0}}}})
    spec = load_spec(child)
    assert spec.name == "child"
    assert spec.loop_names() == ["h.dws"]
    assert spec.loop("h.dws").fs_hz == 10000.0
    # untouched keys come from the base
    assert spec.loop("h.dws").computation_delay_samples == 0.5


def test_inherit_cycle_is_an_error(tmp_path):
    _write(tmp_path, "a.yaml", {"+inherit": "b.yaml"})
    _write(tmp_path, "b.yaml", {"+inherit": "a.yaml"})
    with pytest.raises(SpecError, match="cycle"):
        load_spec(tmp_path / "a.yaml")


def test_set_overrides_apply_and_validate():
    spec = load_spec(SINGLE, overrides=["axes.h.dws.compensator.0.k=900.0", "name=x"])
    assert spec.loop("h.dws").compensator[0].params["k"] == 900.0
    assert spec.name == "x"
    with pytest.raises(SpecError, match="expected key.path=value"):
        load_spec(SINGLE, overrides=["nonsense"])
    with pytest.raises(SpecError, match="axes.h.dws.fs_hz"):
        load_spec(SINGLE, overrides=["axes.h.dws.fs_hz=-1"])


def test_inner_loop_reference_must_exist(tmp_path):
    d = _base()
    d["axes"]["h"]["dws"]["plant"].append({"type": "closed_loop", "loop": "ass"})
    with pytest.raises(SpecError, match="must be an inner loop"):
        load_spec(_write(tmp_path, "x.yaml", d))


def test_json_schema_describes_top_level_and_rejects_unknown():
    s = json_schema()
    assert s["additionalProperties"] is False
    assert {"axes", "requirements", "matrices", "+inherit"} <= set(s["properties"])
    assert "LoopSpec" in s["$defs"]
