"""The README's Quick start and CI stay in step."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _quick_start_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    section = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    return [b.strip() for b in re.findall(r"```[a-z]*\n(.*?)```", section, flags=re.S)]


def test_quick_start_has_exactly_two_one_line_commands():
    cmds = _quick_start_commands()
    assert len(cmds) == 2
    assert all("\n" not in c for c in cmds)
    assert cmds[0].startswith("pip install . && nestdesign ")


def test_ci_runs_readme_test_command_verbatim():
    test_cmd = _quick_start_commands()[1]
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert test_cmd in [line.strip() for line in ci]
    assert "set -euo pipefail" in ci[1] or "set -euo pipefail" in "\n".join(ci[:5])



def _python_api_block() -> str:
    text = (ROOT / "README.md").read_text()
    section = text.split("## Python API", 1)[1].split("\n## ", 1)[0]
    (block,) = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    return block


def test_python_api_block_names_resolve_and_calls_bind():
    """Every ``nd.NAME`` and ``from nestdesign... import`` of the README block exists, and every call
    binds to the callee's signature (argument count and keyword names), without running it."""
    import ast
    import importlib
    import inspect

    import nestdesign as nd

    tree = ast.parse(_python_api_block())
    env = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            mod = importlib.import_module(node.module)
            for alias in node.names:
                env[alias.asname or alias.name] = getattr(mod, alias.name)
    calls = 0
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        f = node.func
        if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) and f.value.id == "nd":
            assert f.attr in nd.__all__, f"nd.{f.attr} is not a top-level name"
            target = getattr(nd, f.attr)
        elif isinstance(f, ast.Name) and f.id in env:
            target = env[f.id]
        else:
            continue  # print(...), methods of results
        args = [object()] * len(node.args)
        kwargs = {k.arg: object() for k in node.keywords}
        inspect.signature(target).bind(*args, **kwargs)
        calls += 1
    assert calls >= 10


@pytest.mark.slow
def test_python_api_block_runs(tmp_path, monkeypatch, capsys):
    """The README's Python API block, verbatim, in a scratch folder beside the shipped plants/specs."""
    for d in ("plants", "specs"):
        (tmp_path / d).symlink_to(ROOT / d, target_is_directory=True)
    monkeypatch.chdir(tmp_path)
    exec(compile(_python_api_block(), "README.md", "exec"), {})
    lines = capsys.readouterr().out.split("\n")
    # the h DWS-FSM phase margin the README's introduction quotes (65.8 deg), and a met tuning
    assert float(lines[0]) == pytest.approx(65.8, abs=0.05)
    assert lines[1].split()[0] == "met"
    assert (tmp_path / "out" / "coefficients" / "coefficients.json").is_file()
    assert (tmp_path / "out" / "report" / "index.html").is_file()
