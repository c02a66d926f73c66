"""Small HTML pieces of the report: numbers with units, tables, embedded figures, root lists."""

from __future__ import annotations

import base64
import math
from collections.abc import Iterable, Mapping, Sequence
from html import escape
from typing import Any

from nestdesign.lti.zpk import format_roots_hz
from nestdesign.report.plots.style import format_hz

__all__ = ["OK", "BAD", "hz", "img", "num", "roots", "seconds", "table"]

OK = '<span class="ok">✓</span>'
BAD = '<span class="bad">✗</span>'


def num(x: Any, fmt: str = ".4g", unit: str = "") -> str:
    """A number for a table cell: ``-`` for None/NaN, ``∞``, yes/no for bools, no ``-0.00``."""
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    try:
        xf = float(x)
    except (TypeError, ValueError):
        return escape(str(x))
    if math.isinf(xf):
        return "∞" if xf > 0 else "-∞"
    if math.isnan(xf):
        return "-"
    out = f"{xf:{fmt}}"
    if out.startswith("-") and float(out) == 0.0:
        out = out[1:]  # no "-0.00"
    return out + unit


def hz(x: Any) -> str:
    """A frequency with an engineering prefix (``-`` for None)."""
    return "-" if x is None else format_hz(float(x))


def seconds(x: float | None, sigma: float | None = None) -> str:
    """``195.7 µs ± 1.1 µs``, ``99.64 ms ± 0.27 ms`` (one unit for value and 1-sigma)."""
    if x is None:
        return "-"
    a = abs(x)
    scale, unit = (
        (1.0, "s")
        if a >= 1
        else ((1e-3, "ms") if a >= 1e-3 else ((1e-6, "µs") if a > 0 else (1.0, "s")))
    )
    out = f"{x / scale:.4g} {unit}"
    if sigma:
        out += f" ± {sigma / scale:.2g} {unit}"
    return out


def table(
    header: Sequence[str],
    rows: Iterable[Sequence[str]],
    classes: Sequence[str] | None = None,
    num_cols: Sequence[int] = (),
    table_id: str | None = None,
) -> str:
    """A ``<table>``: escaped header, cells as given (HTML), ``num_cols`` right-aligned."""
    h = "".join(f"<th>{escape(c)}</th>" for c in header)
    body = []
    for k, r in enumerate(rows):
        cls = f' class="{classes[k]}"' if classes and classes[k] else ""
        cells = "".join(
            f'<td class="num">{c}</td>' if i in num_cols else f"<td>{c}</td>"
            for i, c in enumerate(r)
        )
        body.append(f"<tr{cls}>{cells}</tr>")
    tid = f' id="{table_id}"' if table_id else ""
    return f"<table{tid}><thead><tr>{h}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def img(name: str, pngs: Mapping[str, bytes], caption: str) -> str:
    """A ``<figure>`` with the PNG ``name`` embedded as a data URI (empty when not drawn)."""
    data = pngs.get(name)
    if data is None:
        return ""
    b64 = base64.b64encode(data).decode("ascii")
    return (
        f'<figure><img src="data:image/png;base64,{b64}" alt="{escape(caption)}" '
        f'data-file="figures/{escape(name)}"><figcaption>{escape(caption)} '
        f"(<code>figures/{escape(name)}</code>)</figcaption></figure>"
    )


def roots(roots) -> str:
    """Roots as ``<br>``-separated (Hz, Q) items, ``none`` when empty."""
    items = format_roots_hz(roots)
    return "<br>".join(f'<span class="nw">{escape(i)}</span>' for i in items) if items else "none"
