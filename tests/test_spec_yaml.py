"""Hostile or careless YAML is refused quickly with a clear SpecError (issue 17.4)."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from nestdesign import SpecError
from nestdesign.cli import main
from nestdesign.spec import load_spec
from nestdesign.spec.load import MAX_INHERIT_DEPTH
from nestdesign.spec.yaml_read import MAX_DEPTH, MAX_NODES, load_yaml_text

ROOT = Path(__file__).resolve().parents[1]
SINGLE = ROOT / "specs" / "single-loop.yaml"


def _alias_bomb(levels: int = 8, width: int = 9) -> str:
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for i in range(1, levels + 1):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]")
    return "\n".join(lines) + "\n"


CASES = [
    ("self_anchor", "x: &r [*r]\n", "line 1, column 8: alias *r refers to a collection that contains it"),
    ("self_anchor_map", "x: &m {a: *m}\n", "alias *m refers to a collection that contains it"),
    ("deep_lists", "x: " + "[" * 1000 + "]" * 1000 + "\n", f"nesting deeper than {MAX_DEPTH} levels"),
    ("deep_maps", "".join(f"{' ' * i}k{i}:\n" for i in range(500)) + " " * 500 + "v: 1\n",
     f"nesting deeper than {MAX_DEPTH} levels"),
    ("alias_bomb", _alias_bomb(), f"expands to more than {MAX_NODES} nodes"),
    ("huge_int", "schema_version: " + "9" * 5000 + "\n", "line 1, column 17: an integer of 5000 digits"),
    ("duplicate_key", "name: a\nname: b\n", "line 2, column 1: duplicate key 'name' (first at line 1)"),
    ("nul_escape", 'name: "a\\0b"\n', "a NUL character in a string"),
    ("nul_byte", "name: a\x00b\n", "a NUL byte at character"),
    ("list_key", "? [a, b]\n: 1\n", "a key that is not a plain value"),
    ("not_mapping", "- 1\n- 2\n", "found list at the top level, expected a mapping"),
    ("syntax", "axes:\n  h: [1, 2\n", "invalid YAML"),
    ("int_key", "1: 2\naxes: {}\n", "found a key that is not text"),
]


@pytest.mark.parametrize("name, text, expected", CASES, ids=[c[0] for c in CASES])
def test_hostile_yaml_is_refused_fast_with_file_and_line(tmp_path, capsys, name, text, expected):
    p = tmp_path / f"{name}.yaml"
    p.write_text(text, encoding="utf-8")
    t0 = time.perf_counter()
    with pytest.raises(SpecError) as exc:
        load_spec(p)
    assert time.perf_counter() - t0 < 10.0  # a hang guard (the audit saw 55 s), not a benchmark
    assert str(exc.value).startswith(f"{p}: ")
    assert expected in str(exc.value)
    assert main(["show", str(p)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err


def test_alias_bomb_is_refused_before_it_expands():
    # 9**8 = 43 million leaves: refused by counting, in well under a second, without building them
    t0 = time.perf_counter()
    with pytest.raises(SpecError, match="alias expansion"):
        load_yaml_text(_alias_bomb(), "bomb.yaml")
    assert time.perf_counter() - t0 < 5.0  # the unbounded version took 55 s and 2.2 GB
    # modest sharing is fine: the shipped nested spec uses anchors and merge keys
    assert load_yaml_text(_alias_bomb(levels=2, width=3), "ok.yaml")["a2"][0][0] == ["lol"] * 9


def test_merge_keys_override_without_being_duplicates():
    data = load_yaml_text("base: &b {x: 1, y: 2}\nchild:\n  <<: *b\n  y: 3\n", "m.yaml")
    assert data["child"] == {"x": 1, "y": 3}


def test_exponent_floats_and_plain_strings():
    data = load_yaml_text("a: 1e2\nb: -3E-4\nc: +5e6\nd: .5e1\ne: 1e\nf: e5\ng: 1_000\n", "f.yaml")
    assert data == {"a": 100.0, "b": -3e-4, "c": 5e6, "d": 5.0, "e": "1e", "f": "e5", "g": 1000}


def test_inherit_chain_depth_is_limited(tmp_path):
    n = MAX_INHERIT_DEPTH + 5
    for i in range(n):
        (tmp_path / f"s{i}.yaml").write_text(f"+inherit: s{i + 1}.yaml\n" if i < n - 1 else "name: end\n")
    with pytest.raises(SpecError, match=f"a chain of more than {MAX_INHERIT_DEPTH} files"):
        load_spec(tmp_path / "s0.yaml")
    # a chain within the limit resolves
    (tmp_path / "short.yaml").write_text(f"+inherit: {SINGLE}\nname: short\n")
    assert load_spec(tmp_path / "short.yaml").name == "short"


def test_inherit_with_nul_or_non_file_is_refused(tmp_path):
    p = tmp_path / "nul.yaml"
    p.write_text('+inherit: "base\\0.yaml"\n')
    with pytest.raises(SpecError, match="NUL"):
        load_spec(p)
    q = tmp_path / "dir.yaml"
    q.write_text(f"+inherit: {tmp_path}\n")
    with pytest.raises(SpecError, match="not a regular file"):
        load_spec(q)
    r = tmp_path / "num.yaml"
    r.write_text("+inherit: 5\n")
    with pytest.raises(SpecError, match=r"\+inherit: found 5, expected a file name"):
        load_spec(r)


def test_set_values_are_read_with_the_same_limits():
    with pytest.raises(SpecError, match=r"--set name: line 1, column 5: alias \*r refers"):
        load_spec(SINGLE, overrides=["name=&r [*r]"])
    with pytest.raises(SpecError, match="expected key.path=value"):
        load_spec(SINGLE, overrides=["a..b=1"])


def test_oversized_file_is_refused(tmp_path, monkeypatch):
    import nestdesign.spec.yaml_read as yr

    monkeypatch.setattr(yr, "MAX_BYTES", 100)
    p = tmp_path / "big.yaml"
    p.write_text("name: " + "x" * 200 + "\n")
    with pytest.raises(SpecError, match="207 bytes, expected a spec of at most 100 bytes"):
        load_spec(p)
