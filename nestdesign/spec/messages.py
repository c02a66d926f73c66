"""Validation errors in the project's own words: ``file: key.path: found <v>, expected <what>``.

pydantic reports errors as typed records; this module turns each into one line without
pydantic's wording ("Input should be ...", "Value error, ...").  Errors raised by the spec's own
validators (:func:`~nestdesign.spec.base.spec_error`) carry their message and a key path below
the location pydantic knows.
"""

from __future__ import annotations

import types
import typing
from typing import Any

from pydantic import BaseModel, ValidationError

__all__ = ["format_validation_error", "describe_error"]

_MAX_SHOWN = 3


def _shown(v: Any) -> str:
    text = repr(v)
    return text if len(text) <= 80 else text[:77] + "..."


def _model_fields(model: type[BaseModel] | None, loc: tuple) -> list[str] | None:
    """Keys of the model that a location points into (for 'unknown key' messages)."""
    tp: Any = model
    for part in loc:
        tp = _unwrap(tp)
        if isinstance(tp, type) and issubclass(tp, BaseModel):
            f = tp.model_fields.get(part) or next(
                (fi for fi in tp.model_fields.values() if fi.alias == part), None)
            if f is None:
                return [fi.alias or n for n, fi in tp.model_fields.items() if not fi.exclude]
            tp = f.annotation
        elif typing.get_origin(tp) in (dict, tuple, list):
            args = typing.get_args(tp)
            tp = args[-1] if typing.get_origin(tp) is dict else (args[0] if args else Any)
        else:
            return None
    tp = _unwrap(tp)
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return [fi.alias or n for n, fi in tp.model_fields.items() if not fi.exclude]
    return None


def _unwrap(tp: Any) -> Any:
    while True:
        origin = typing.get_origin(tp)
        if origin is typing.Annotated:
            tp = typing.get_args(tp)[0]
        elif origin in (typing.Union, types.UnionType):
            args = [a for a in typing.get_args(tp) if a is not type(None)]
            models = [a for a in args if isinstance(a, type) and issubclass(a, BaseModel)]
            tp = models[0] if models else args[0]
        else:
            return tp


def describe_error(e: dict[str, Any], model: type[BaseModel] | None = None) -> tuple[str, str]:
    """(key path, message) of one pydantic error record, in the project's wording."""
    loc = tuple(p for p in e["loc"] if not (isinstance(p, str) and p.startswith("function-")))
    path = ".".join(str(p) for p in loc)
    t = e["type"]
    ctx = e.get("ctx") or {}
    v = e.get("input")
    found = f"found {_shown(v)}"
    if t == "nestdesign":
        sub = ctx.get("path") or ""
        return (f"{path}.{sub}" if path and sub else path or sub), ctx["msg"]
    if t == "extra_forbidden":
        keys = _model_fields(model, loc[:-1]) if model is not None else None
        exp = f"expected one of {sorted(keys)}" if keys else "expected no such key"
        return path, f"unknown key, {exp}"
    if t == "missing":
        return path, "missing, expected this key"
    expected = {
        "float_type": "a number", "float_parsing": "a number", "finite_number": "a finite number",
        "int_type": "an integer", "int_parsing": "an integer", "int_from_float": "an integer",
        "int_parsing_size": "an integer of sane size", "bool_type": "true or false",
        "bool_parsing": "true or false", "string_type": "a text", "dict_type": "a mapping",
        "model_type": "a mapping", "model_attributes_type": "a mapping", "list_type": "a list",
        "tuple_type": "a list", "set_type": "a list", "none_required": "null",
    }.get(t)
    if expected is None:
        if t == "literal_error":
            expected = f"one of {ctx.get('expected', '')}".replace("'", "")
        elif t in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
            op, key = {"greater_than": (">", "gt"), "greater_than_equal": (">=", "ge"),
                       "less_than": ("<", "lt"), "less_than_equal": ("<=", "le")}[t]
            expected = f"a value {op} {ctx.get(key)}"
        elif t in ("too_short", "too_long"):
            n_min, n_max = ctx.get("min_length"), ctx.get("max_length")
            n = ctx.get("actual_length")
            found = f"found {n} item{'s' if n != 1 else ''}"
            expected = f"{n_min} items" if t == "too_short" and n_max in (None, n_min) else (
                f"at least {n_min} items" if t == "too_short" else f"at most {n_max} items")
        elif t == "value_error":
            return path, str(ctx.get("error", "invalid value"))
        else:
            expected = "a valid value" + (f" ({t.replace('_', ' ')})" if t else "")
    if isinstance(v, (dict, list)) and t not in ("float_type", "int_type", "string_type", "bool_type"):
        found = f"found a {type(v).__name__}" if t not in ("too_short", "too_long") else found
    return path, f"{found}, expected {expected}"


def format_validation_error(err: ValidationError, where: str, model: type[BaseModel] | None = None) -> str:
    """One line: ``where: key.path: message`` for the first errors (``; ``-joined)."""
    lines = []
    errors = err.errors()
    for e in errors[:_MAX_SHOWN]:
        path, msg = describe_error(e, model)
        lines.append(f"{where}: {path or '<top>'}: {msg}")
    more = len(errors) - _MAX_SHOWN
    if more > 0:
        lines.append(f"and {more} more error{'s' if more > 1 else ''}")
    return "; ".join(lines)
