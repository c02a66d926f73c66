"""Loading a spec: YAML reading, ``+inherit`` chains, ``--set key.path=value`` overrides, validation.

Overrides: a file may start with ``+inherit: base.yaml`` (path relative to the file); its mapping
is merged recursively over the base, and a ``null`` value deletes a key (``aocs: null`` removes a
loop).  On the CLI, ``--set key.path=value`` (value parsed as YAML) is applied last.
"""

from __future__ import annotations

import copy
import hashlib
import json
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

from pydantic import ValidationError

from nestdesign.errors import SpecError
from nestdesign.spec.messages import format_validation_error
from nestdesign.spec.schema import Spec
from nestdesign.spec.yaml_read import load_yaml_text, read_yaml_file

__all__ = ["load_spec", "load_spec_dict", "resolve_yaml", "MAX_INHERIT_DEPTH"]

MAX_INHERIT_DEPTH = 32


def _merge(base: Any, over: Any) -> Any:
    if isinstance(base, dict) and isinstance(over, dict):
        out = dict(base)
        for k, v in over.items():
            if v is None:
                out.pop(k, None)
            elif k in out:
                out[k] = _merge(out[k], v)
            else:
                out[k] = v
        return out
    return copy.deepcopy(over)


def _read_yaml(path: Path) -> dict[str, Any]:
    data = read_yaml_file(path)
    if not isinstance(data, dict):
        raise SpecError(f"{path}: found {type(data).__name__} at the top level, expected a mapping")
    bad = [k for k in data if not isinstance(k, str)]
    if bad:
        raise SpecError(f"{path}: {bad[0]!r}: found a key that is not text, expected key names")
    return data


def _absolutize(data: Any, base_dir: Path, key: str | None = None) -> Any:
    """Make relative ``path``/``measurement`` values absolute so inherited files keep their meaning."""
    if isinstance(data, dict):
        return {k: _absolutize(v, base_dir, k) for k, v in data.items()}
    if isinstance(data, list):
        return [_absolutize(v, base_dir, key) for v in data]
    if key in ("path", "measurement", "measurements", "file") and isinstance(data, str) and data.strip() \
            and "\x00" not in data and not Path(data).is_absolute():  # '' stays '' (refused), not the folder
        return str((base_dir / data).resolve())
    return data


def resolve_yaml(path: str | Path, _seen: tuple[Path, ...] = ()) -> dict[str, Any]:
    """Read a spec file and apply ``+inherit`` chains; returns plain data with absolute paths.

    Raises
    ------
    SpecError
        Unreadable or invalid YAML (see :mod:`nestdesign.spec.yaml_read` for the limits), an
        ``+inherit`` cycle, or a chain deeper than ``MAX_INHERIT_DEPTH`` files.
    """
    if "\x00" in str(path):
        raise SpecError(f"{str(path)!r}: a NUL character in the file name")
    path = Path(path).resolve()
    if len(_seen) >= MAX_INHERIT_DEPTH:
        raise SpecError(f"{_seen[0]}: +inherit: a chain of more than {MAX_INHERIT_DEPTH} files "
                        f"(at {path}), expected at most {MAX_INHERIT_DEPTH}")
    if path in _seen:
        raise SpecError(f"{path}: +inherit cycle ({' -> '.join(str(p) for p in _seen + (path,))})")
    data = _absolutize(_read_yaml(path), path.parent)
    parent = data.pop("+inherit", None)
    if parent is None:
        return data
    if not isinstance(parent, str) or not parent:
        raise SpecError(f"{path}: +inherit: found {parent!r}, expected a file name")
    base = resolve_yaml(path.parent / parent, _seen + (path,))
    return _merge(base, data)


def _apply_set(data: dict[str, Any], assignment: str, where: str) -> None:
    key, eq, raw = assignment.partition("=")
    if not eq or not key or any(not p for p in key.split(".")):
        raise SpecError(f"{where}: --set {assignment!r}: expected key.path=value")
    value = load_yaml_text(raw, f"{where}: --set {key}")
    node: Any = data
    parts = key.split(".")
    for i, part in enumerate(parts[:-1]):
        nxt = node[int(part)] if isinstance(node, list) and part.isdigit() and int(part) < len(node) else (
            node.get(part) if isinstance(node, dict) else None
        )
        if nxt is None:
            if not isinstance(node, dict):
                raise SpecError(f"{where}: --set {key}: {'.'.join(parts[: i + 1])} is not a mapping")
            nxt = node[part] = {}
        node = nxt
    last = parts[-1]
    if isinstance(node, list) and last.isdigit():
        idx = int(last)
        if idx >= len(node):
            raise SpecError(f"{where}: --set {key}: index {idx} out of range (length {len(node)})")
        node[idx] = value
    elif isinstance(node, dict):
        if value is None:
            node.pop(last, None)
        else:
            node[last] = value
    else:
        raise SpecError(f"{where}: --set {key}: {'.'.join(parts[:-1])} is not a mapping")


def load_spec_dict(data: Mapping[str, Any], *, where: str = "spec", source_path: str | None = None) -> Spec:
    """Validate plain spec data (already inherited/merged)."""
    data = dict(data)
    data.pop("+inherit", None)
    try:
        spec = Spec.model_validate(data)
    except ValidationError as exc:
        raise SpecError(format_validation_error(exc, where, Spec)) from None
    base = os.path.dirname(source_path) if source_path else None
    digest = hashlib.sha256(json.dumps(_portable(spec.to_yaml_dict(), base), sort_keys=True).encode()).hexdigest()
    return spec.model_copy(update={"source_path": source_path, "resolved_sha256": digest})


def _portable(node: Any, base: str | None) -> Any:
    """``node`` with every absolute path relative to ``base`` (the spec's folder): the resolved
    spec's hash then names the same spec wherever the checkout lies."""
    if base is None:
        return node
    if isinstance(node, dict):
        return {k: _portable(v, base) for k, v in node.items()}
    if isinstance(node, list):
        return [_portable(v, base) for v in node]
    if isinstance(node, str) and os.path.isabs(node):
        return os.path.relpath(node, base)
    return node


def load_spec(path: str | Path, *, overrides: Sequence[str] = ()) -> Spec:
    """Load, inherit, override (``key.path=value``) and validate a spec file.

    Parameters
    ----------
    path : str or Path
        The YAML spec.
    overrides : sequence of str
        ``key.path=value`` assignments (value parsed as YAML) applied after ``+inherit``.

    Returns
    -------
    Spec
        Frozen, validated; ``resolved_sha256`` hashes the resolved content.

    Raises
    ------
    SpecError
        With ``file: key.path: what was expected (found value)``.
    """
    path = Path(path)
    data = resolve_yaml(path)
    for a in overrides:
        _apply_set(data, a, str(path))
    return load_spec_dict(data, where=str(path), source_path=str(path.resolve()))


