"""Meta-tests: every public name is documented, keyword arguments are checked, the CLI lists its commands."""

import inspect

import pytest

import nestdesign
from nestdesign.cli import build_parser


@pytest.mark.parametrize("name", sorted(set(nestdesign.__all__) - {"__version__"}))
def test_public_names_are_documented(name):
    obj = getattr(nestdesign, name)
    doc = inspect.getdoc(obj)
    assert doc and len(doc) > 20, f"nestdesign.{name} has no docstring"
    if inspect.isfunction(obj):
        params = inspect.signature(obj).parameters.values()
        # no silent **kwargs swallowing on public functions
        assert not any(p.kind is p.VAR_KEYWORD for p in params) or "kwargs" in (doc or ""), name


def test_public_functions_reject_unknown_keywords():
    resp = nestdesign.FrequencyResponse([1.0, 2.0], [1.0, 0.5])
    with pytest.raises(TypeError):
        nestdesign.fit_plant(resp, colour="blue")
    with pytest.raises(TypeError):
        nestdesign.read_response("x.txt", fromat="csv")
    with pytest.raises(TypeError):
        nestdesign.FrequencyResponse([1.0], [1.0], coherance=[1.0])


def test_cli_lists_every_command():
    text = build_parser().format_help()
    for cmd in ("inspect", "fit", "fit-matrix", "show", "schema", "analyze", "export"):
        assert cmd in text
