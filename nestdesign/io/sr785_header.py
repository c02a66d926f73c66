"""SR785 header fields: ``key: value`` lines, quoted lists, display kinds, the sweep setup.

Linear-time parsing (no backtracking regular expressions on unbounded fields); split from
:mod:`nestdesign.io.sr785`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Sequence

from nestdesign.io._raw import parse_freq_hz

__all__ = ["split_field"]


# ---------------------------------------------------------------------------------- header
def _fields(lines: Sequence[str]) -> dict[str, str]:
    """``key: value`` / ``key = value`` header fields (leading ``#`` stripped); first one wins."""
    out: dict[str, str] = {}
    for line in lines:
        kv = split_field(line.lstrip("#").strip())
        if kv is not None and kv[0] not in out:
            out[kv[0]] = kv[1].strip().replace("\u00fb", "\u221a")
    return out


def split_field(s: str) -> tuple[str, str] | None:
    """``key: value`` / ``key = value`` split at the first ``:`` or ``=`` (linear time, no regex)."""
    cut = [i for i in (s.find(":"), s.find("=")) if i >= 0]
    if not cut or min(cut) == 0:
        return None
    i = min(cut)
    key = s[:i].strip()
    if not key:
        return None
    value = s[i + 1:]
    return key, value[1:] if value.startswith((" ", "\t")) else value


def _quoted(value: str | None) -> list[str]:
    return [] if value is None else value.split('"')[1::2][: value.count('"') // 2]


def _kind(view: str, unit: str) -> str | None:
    v = view.strip().lower()
    u = unit.strip().lower()
    if v in ("log magnitude", "linear magnitude"):
        return "mag_db" if "db" in u else "mag"
    if v == "magnitude squared":
        return "mag_sq_db" if "db" in u else "mag_sq"
    if v == "real part":
        return "re"
    if v in ("imaginary part", "imag part"):
        return "im"
    if v in ("phase", "unwrapped phase"):
        return "phase_rad" if "rad" in u else "phase_deg"
    return None


def _unit_kind(unit: str) -> str | None:
    """Column kind from a unit alone (the SRmeasure ``# [Freq(Hz) Display 0(dB) ...]`` line)."""
    u = unit.strip().lower()
    if u == "db":
        return "mag_db"
    if u in ("deg", "degrees", "\u00b0"):
        return "phase_deg"
    if u in ("rad", "radians"):
        return "phase_rad"
    return None


@dataclass
class _Setup:
    """What the header says about the sweep."""

    start_hz: float | None = None
    stop_hz: float | None = None
    points: int | None = None
    averages: int | None = None


def _setup(fields: dict[str, str]) -> _Setup:
    st = _Setup()
    for key, val in fields.items():
        k = key.lower()
        if k.startswith("start frequency"):
            st.start_hz = _freq_with_key_unit(key, val)
        elif k.startswith("stop frequency"):
            st.stop_hz = _freq_with_key_unit(key, val)
        elif k.startswith("number of frequency points"):
            st.points = _positive_int(val)
        elif k.startswith("integration cycles"):
            st.averages = _positive_int(val)
    return st


def _freq_with_key_unit(key: str, val: str) -> float | None:
    i = key.find("(")
    j = key.find(")", i + 1) if i >= 0 else -1
    if j > i >= 0 and not any(c.isalpha() for c in val):
        return parse_freq_hz(val + key[i + 1:j])
    return parse_freq_hz(val)


def _positive_int(val: str) -> int | None:
    m = re.match(r"^\s*\+?(\d{1,9})(?:\.0*)?\b", val)
    if not m:
        return None
    n = int(m.group(1))
    return n if n >= 1 else None
