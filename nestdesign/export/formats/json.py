"""``coefficients.json``: the primary coefficient file.

Schema ``nestdesign-coefficients`` v1: per loop ``fs_hz``, ``method``, ``prewarp_hz``, ``sos``
(rows ``[b0, b1, b2, 1, a1, a2]``, all gain included, the controller alone: no computation delay,
no hold, so ``scipy.signal.sosfreqz(sos, worN=f, fs=fs_hz)`` is the discrete controller),
``continuous`` (zpk in rad/s), the z-plane zpk, the UGF and computation delay and the deviation
from the continuous design up to ``fs/20``; plus ``provenance``.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from nestdesign.errors import ExportError
from nestdesign.export.coefficient_set import CoefficientSet
from nestdesign.lti.discrete import DiscreteController
from nestdesign.lti.zpk import Zpk

__all__ = ["COEFF_SCHEMA", "COEFF_SCHEMA_VERSION", "render_json", "parse_json", "read_coefficients",
           "compact_json"]

COEFF_SCHEMA = "nestdesign-coefficients"
COEFF_SCHEMA_VERSION = 1


def _roots(r: NDArray) -> list[list[float]]:
    return [[float(np.real(x)), float(np.imag(x))] for x in np.atleast_1d(r)]


def _fin(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def render_json(cs: CoefficientSet) -> str:
    """Text of ``coefficients.json``."""
    loops = {}
    for name, lc in cs.loops.items():
        entry: dict[str, Any] = {
            "fs_hz": lc.fs_hz,
            "method": lc.method,
            "prewarp_hz": lc.prewarp_hz,
            "sos": [[float(v) for v in row] for row in lc.sos],
        }
        if lc.continuous is not None:
            cd = lc.continuous.to_dict()
            entry["continuous"] = {k: cd[k] for k in ("zeros_rad_s", "poles_rad_s", "k")}
        dc = DiscreteController.from_sos(lc.sos, lc.fs_hz)
        entry["discrete_zpk"] = {"zeros_z": _roots(dc.zeros_z), "poles_z": _roots(dc.poles_z), "k": dc.k}
        entry["ugf_hz"] = cs.ugf_hz.get(name)
        entry["computation_delay_samples"] = cs.computation_delay_samples.get(name)
        db, deg = lc.deviation()
        entry["deviation_to_fs_over_20"] = {"max_dev_db": _fin(db), "max_dev_deg": _fin(deg)}
        loops[name] = entry
    doc = {"schema": COEFF_SCHEMA, "schema_version": COEFF_SCHEMA_VERSION, "loops": loops,
           "provenance": cs.provenance}
    return compact_json(doc)


_NUM_LIST = re.compile(r"\[\s+([-+0-9.eE,\s]*?)\s+\]")


def compact_json(doc: Any) -> str:
    """Indented JSON with innermost number lists (SOS rows, [re, im] pairs) on one line."""
    text = json.dumps(doc, indent=2)
    return _NUM_LIST.sub(lambda m: "[" + ", ".join(x.strip() for x in m.group(1).split(",")) + "]",
                         text) + "\n"


def sos_array(rows: Any, where: str) -> NDArray[np.float64]:
    """Validated ``(n, 6)`` SOS rows (errors name ``where``)."""
    try:
        a = np.asarray(rows, dtype=float)
    except (TypeError, ValueError):
        raise ExportError(f"{where}: expected rows of 6 numbers") from None
    if a.ndim != 2 or a.shape[1] != 6 or len(a) == 0 or not np.all(np.isfinite(a)):
        raise ExportError(f"{where}: expected a non-empty list of [b0, b1, b2, 1, a1, a2] rows")
    return a


def parse_json(text: str, source: str = "<coefficients.json>") -> CoefficientSet:
    """Read ``coefficients.json`` text (inverse of :func:`render_json`)."""
    try:
        d = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ExportError(f"{source}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    if not isinstance(d, dict) or d.get("schema") != COEFF_SCHEMA \
            or d.get("schema_version") != COEFF_SCHEMA_VERSION:
        got = (d.get("schema"), d.get("schema_version")) if isinstance(d, dict) else (None, None)
        raise ExportError(
            f"{source}: schema: expected {COEFF_SCHEMA!r} v{COEFF_SCHEMA_VERSION}, got "
            f"{got[0]!r} v{got[1]!r}"
        )
    loops, ugf, delay = {}, {}, {}
    for name, e in (d.get("loops") or {}).items():
        where = f"{source}: loops.{name}"
        if not isinstance(e, dict) or "fs_hz" not in e or "method" not in e:
            raise ExportError(f"{where}: expected a mapping with fs_hz, method and sos")
        cont = e.get("continuous")
        try:
            fs = float(e["fs_hz"])
            zc = None if cont is None else Zpk.from_dict(cont)
        except (TypeError, ValueError) as exc:
            raise ExportError(f"{where}: {exc}") from None
        loops[name] = DiscreteController.from_sos(
            sos_array(e.get("sos"), f"{where}.sos"), fs, method=str(e["method"]),
            prewarp_hz=e.get("prewarp_hz"), continuous=zc, name=name)
        ugf[name] = e.get("ugf_hz")
        delay[name] = e.get("computation_delay_samples")
    return CoefficientSet(loops, d.get("provenance") or {}, ugf, delay)


def read_coefficients(path: str | Path) -> CoefficientSet:
    """Read a ``coefficients.json`` file.

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    CoefficientSet
    """
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise ExportError(f"{p}: cannot read ({exc.strerror})") from None
    return parse_json(text, str(p))
