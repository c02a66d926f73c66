"""Bounded, strict YAML reading for specs.

PyYAML's ``safe_load`` is safe against code execution but not against hostile or careless input:
a self-referencing anchor recurses forever downstream, deep nesting overflows the stack, an
alias bomb expands to gigabytes, a 5,000-digit integer fails deep inside Python, duplicate keys
silently keep the last value, and ``1e2`` (YAML 1.1) is read as a string.  This reader

* refuses files above :data:`MAX_BYTES`, nesting deeper than :data:`MAX_DEPTH`, documents that
  expand (aliases counted in full) to more than :data:`MAX_NODES` nodes, and aliases to a
  collection that contains them;
* refuses duplicate keys, non-text keys, integers of more than :data:`MAX_INT_DIGITS` digits and
  NUL characters in strings;
* reads ``1e2``, ``-3E-4``, ``+5e6`` as floats (as YAML 1.2 does).

Errors are :class:`~nestdesign.errors.SpecError` naming the file, line and column.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from nestdesign.errors import SpecError

__all__ = ["read_yaml_file", "load_yaml_text", "MAX_BYTES", "MAX_DEPTH", "MAX_NODES", "MAX_INT_DIGITS"]

MAX_BYTES = 4_000_000
MAX_DEPTH = 64
MAX_NODES = 200_000
MAX_INT_DIGITS = 100


class _Refused(Exception):
    def __init__(self, message: str, mark: Any = None) -> None:
        super().__init__(message)
        self.message = message
        self.mark = mark


class _Loader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 exponent floats, depth limits and self-alias detection."""

    yaml_implicit_resolvers = {k: list(v) for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0
        self._open: list[str] = []

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            if event.anchor in self._open:
                raise _Refused(f"alias *{event.anchor} refers to a collection that contains it "
                               "(a self-referencing anchor)", event.start_mark)
            return super().compose_node(parent, index)
        self._depth += 1
        if self._depth > MAX_DEPTH:
            raise _Refused(f"nesting deeper than {MAX_DEPTH} levels", self.peek_event().start_mark)
        event = self.peek_event()
        anchor = getattr(event, "anchor", None)
        if anchor is not None:
            self._open.append(anchor)
        try:
            return super().compose_node(parent, index)
        finally:
            if anchor is not None:
                self._open.pop()
            self._depth -= 1

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        if isinstance(node, MappingNode):
            seen: dict[Any, Any] = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue  # '<<: *base' keys are overridden by explicit ones, by design
                if not isinstance(key_node, ScalarNode):
                    raise _Refused("a key that is not a plain value (a list or mapping used as a key)",
                                   key_node.start_mark)
                key = self.construct_object(key_node, deep=deep)
                try:
                    hash(key)
                except TypeError:
                    raise _Refused(f"unhashable key {key!r}", key_node.start_mark) from None
                if key in seen:
                    raise _Refused(f"duplicate key {key!r} (first at line {seen[key].line + 1})",
                                   key_node.start_mark)
                seen[key] = key_node.start_mark
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node: Any) -> int:
        digits = sum(c.isdigit() for c in str(node.value))
        if digits > MAX_INT_DIGITS:
            raise _Refused(f"an integer of {digits} digits, expected at most {MAX_INT_DIGITS}", node.start_mark)
        return super().construct_yaml_int(node)

    def construct_yaml_str(self, node: Any) -> str:
        value = super().construct_yaml_str(node)
        if "\x00" in value:
            raise _Refused("a NUL character in a string", node.start_mark)
        return value


_Loader.add_constructor("tag:yaml.org,2002:int", _Loader.construct_yaml_int)
_Loader.add_constructor("tag:yaml.org,2002:str", _Loader.construct_yaml_str)
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$|^[-+]?\.[0-9_]+[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def _expanded_size(root: Node) -> int:
    """Nodes of the document with every alias expanded (memoised; the graph is acyclic here)."""
    memo: dict[int, int] = {}

    def size(n: Node) -> int:
        key = id(n)
        if key in memo:
            return memo[key]
        if isinstance(n, SequenceNode):
            s = 1 + sum(size(c) for c in n.value)
        elif isinstance(n, MappingNode):
            s = 1 + sum(size(k) + size(v) for k, v in n.value)
        else:
            s = 1
        memo[key] = s
        if s > MAX_NODES:
            raise _Refused(f"the document expands to more than {MAX_NODES} nodes (alias expansion)", n.start_mark)
        return s

    return size(root)


def load_yaml_text(text: str, where: str) -> Any:
    """Parse YAML text with the limits above; ``where`` names the source in errors.

    Raises
    ------
    SpecError
        ``where: line L, column C: <what was found>``.
    """
    if "\x00" in text:
        raise SpecError(f"{where}: a NUL byte at character {text.index(chr(0))}; expected YAML text")
    if text.count("[") + text.count("{") > MAX_DEPTH:
        depth, at = _flow_depth(text)
        if depth > MAX_DEPTH:
            raise SpecError(f"{where}: line {at[0]}, column {at[1]}: nesting deeper than {MAX_DEPTH} levels")
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _expanded_size(node)
        return loader.construct_document(node)
    except _Refused as exc:
        raise SpecError(f"{where}: {_at(exc.mark)}{exc.message}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        raise SpecError(f"{where}: {_at(mark)}invalid YAML ({getattr(exc, 'problem', None) or exc})") from None
    except RecursionError:  # pragma: no cover - the depth limit comes first
        raise SpecError(f"{where}: nesting too deep") from None
    finally:
        loader.dispose()


def _flow_depth(text: str) -> tuple[int, tuple[int, int]]:
    """Deepest ``[``/``{`` nesting outside quotes and comments, and where it is first exceeded.

    PyYAML's scanner is quadratic in flow depth, so very deep flow collections are refused by
    this linear pre-scan before parsing.
    """
    depth = best = 0
    line, col, at = 1, 0, (1, 1)
    quote = ""
    comment = False
    prev = " "
    for ch in text:
        col += 1
        if ch == "\n":
            line, col, comment = line + 1, 0, False
        elif comment:
            pass
        elif quote:
            if ch == quote and not (quote == '"' and prev == "\\"):
                quote = ""
        elif ch in "'\"" and prev in " \t[{,:\n":
            quote = ch
        elif ch == "#" and prev in " \t\n":
            comment = True
        elif ch in "[{":
            depth += 1
            if depth > best:
                best = depth
                if depth == MAX_DEPTH + 1:
                    at = (line, col)
        elif ch in "]}":
            depth = max(depth - 1, 0)
        prev = ch
    return best, at


def _at(mark: Any) -> str:
    return f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""


def read_yaml_file(path: Path) -> Any:
    """Read and parse one YAML file (size-limited; regular files only)."""
    if "\x00" in str(path):
        raise SpecError(f"{str(path)!r}: a NUL character in the file name")
    try:
        is_file, exists = path.is_file(), path.exists()
        size = path.stat().st_size if is_file else 0
    except OSError as exc:
        raise SpecError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if not is_file:
        raise SpecError(f"{path}: not a regular file" if exists else f"{path}: file not found")
    if size > MAX_BYTES:
        raise SpecError(f"{path}: {size} bytes, expected a spec of at most {MAX_BYTES} bytes")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise SpecError(f"{path}: cannot read ({exc.strerror or exc})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SpecError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    return load_yaml_text(text, str(path))
