"""Coefficient files for the real-time controllers: writers, readers and round-trip checks.

Formats (``write_coefficients(design, out_dir, formats=...)``):

``json`` -> ``coefficients.json`` (primary)
    schema ``nestdesign-coefficients`` v1: per loop ``fs_hz``, ``method``, ``prewarp_hz``, ``sos``
    (rows ``[b0, b1, b2, 1, a1, a2]``, all gain included, the controller alone: no computation
    delay, no hold, so ``scipy.signal.sosfreqz(sos, worN=f, fs=fs_hz)`` is the discrete
    controller), ``continuous`` (zpk in rad/s), the z-plane zpk, the UGF and computation delay and
    the deviation from the continuous design up to ``fs/20``; plus ``provenance``.
``csv`` -> ``coefficients.csv``
    one row per section: ``loop,section,fs_hz,method,b0,b1,b2,a0,a1,a2``.
``c`` -> ``coefficients.h`` + ``nestdesign_df2t.c``
    ``static const double <LOOP>_SOS[n][6]`` arrays and a reference DF2T cascade routine (the
    recursion of ``scipy.signal.sosfilt``).
``foton`` -> ``coefficients_foton.txt``
    LIGO CDS/RCG filter-module text: one module per loop (``h.dws`` -> ``H_DWS``) with its SOS in
    filter section 0 (FM1), 12-token header line ``NAME idx STYPE nSOS RAMP TIMEOUT secname gain
    a1 a2 b1 b2`` and ``a1 a2 b1 b2`` continuation lines, ``# SAMPLING`` and ``# DESIGN zpk(...)``
    comments (design string in the ``"s"`` plane: rad/s roots and the zpk gain as in
    ``k prod(s - z) / prod(s - p)``).
``fixed`` -> ``coefficients_fixed.json``
    integer tables of a quantised realisation (see :mod:`nestdesign.fixedpoint`) with the
    quantisation report of every loop.

Every file is rendered in memory, parsed back with the readers below and its response compared
with the design before anything is written; then each file is written atomically.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign._version import __version__
from nestdesign.atomic import atomic_write_text
from nestdesign.errors import ExportError
from nestdesign.export.fixedpoint import check_quantised, form_response, parse_format
from nestdesign.lti.c2d import METHODS, DiscreteController, discretize
from nestdesign.lti.sos import sos_response
from nestdesign.lti.zpk import Zpk

__all__ = [
    "COEFF_SCHEMA",
    "COEFF_SCHEMA_VERSION",
    "FORMATS",
    "FILE_NAMES",
    "LoopCoefficients",
    "CoefficientSet",
    "ExportResult",
    "load_design",
    "coefficients_from_design",
    "write_coefficients",
    "render_json",
    "parse_json",
    "read_coefficients",
    "render_csv",
    "parse_csv",
    "render_c_header",
    "render_c_source",
    "parse_c_header",
    "render_foton",
    "parse_foton",
    "render_fixed",
    "parse_fixed",
    "module_name",
]

COEFF_SCHEMA = "nestdesign-coefficients"
COEFF_SCHEMA_VERSION = 1
DESIGN_SCHEMA = "nestdesign-design"
FIXED_SCHEMA = "nestdesign-coefficients-fixed"
CSV_SCHEMA = "nestdesign-coefficients-csv"
FORMATS = ("json", "csv", "c", "foton", "fixed")
FILE_NAMES = {
    "json": ("coefficients.json",),
    "csv": ("coefficients.csv",),
    "c": ("coefficients.h", "nestdesign_df2t.c"),
    "foton": ("coefficients_foton.txt",),
    "fixed": ("coefficients_fixed.json",),
}
#: relative response agreement required of every read-back file (text is exact to the last bit)
ROUND_TRIP_RTOL = 1e-9


# ----------------------------------------------------------------------------- data


@dataclass(frozen=True)
class LoopCoefficients:
    """Discrete controller of one loop as exported.

    Attributes
    ----------
    name : str
        Dotted loop name (``h.dws``).
    fs_hz : float
    method : str
    prewarp_hz : float or None
    sos : ndarray (n, 6)
    continuous : Zpk or None
        The continuous design it came from.
    ugf_hz, computation_delay_samples : float or None
        Carried from the design (the delay is *not* in ``sos``).
    max_dev_db, max_dev_deg : float or None
        ``|C_d / C|`` deviation up to ``fs/20``.
    """

    name: str
    fs_hz: float
    method: str
    prewarp_hz: float | None
    sos: NDArray[np.float64] = field(repr=False)
    continuous: Zpk | None = None
    ugf_hz: float | None = None
    computation_delay_samples: float | None = None
    max_dev_db: float | None = None
    max_dev_deg: float | None = None

    def response(self, f_hz: ArrayLike) -> NDArray[np.complex128]:
        """Response of the SOS rows at ``z = exp(2j pi f / fs)``."""
        return sos_response(self.sos, f_hz, self.fs_hz)


@dataclass(frozen=True)
class CoefficientSet:
    """All loops of a design plus provenance (the content of ``coefficients.json``)."""

    loops: dict[str, LoopCoefficients]
    provenance: dict[str, Any]


@dataclass(frozen=True)
class ExportResult:
    """What :func:`write_coefficients` wrote and checked.

    Attributes
    ----------
    out_dir : Path
    files : dict
        Format -> written paths.
    coefficients : CoefficientSet
    round_trip : dict
        Format -> largest relative response difference between the file read back and the design
        SOS (for ``fixed``: between the integer table and its quantised response, which is 0).
    quantization : dict
        Loop -> :class:`~nestdesign.fixedpoint.QuantizationReport` (``fixed`` only).
    """

    out_dir: Path
    files: dict[str, list[Path]]
    coefficients: CoefficientSet
    round_trip: dict[str, float]
    quantization: dict[str, Any]


# ----------------------------------------------------------------------------- design input


def _ctx(where: str, msg: str) -> ExportError:
    return ExportError(f"{where}: {msg}")


def _design_sha(design: Mapping) -> str:
    return hashlib.sha256(json.dumps(design, sort_keys=True).encode()).hexdigest()


def load_design(design: Mapping | str | Path) -> tuple[dict, str, str]:
    """Validate a design (dict or path to ``design.json``).

    Returns
    -------
    (design, source, sha256)
        The dict, a label for messages (the path or ``"<design>"``) and the sha256 of the file
        bytes (or of the canonical JSON of a dict).
    """
    if isinstance(design, (str, Path)):
        path = Path(design)
        raw = path.read_bytes()
        try:
            d = json.loads(raw)
        except json.JSONDecodeError as exc:
            raise _ctx(str(path), f"not valid JSON ({exc.msg} at line {exc.lineno})") from None
        src, sha = str(path), hashlib.sha256(raw).hexdigest()
    elif isinstance(design, Mapping):
        d, src = dict(design), "<design>"
        sha = _design_sha(d)
    else:
        raise ExportError(f"design: expected a dict or a path, got {type(design).__name__}")
    if d.get("schema") != DESIGN_SCHEMA:
        raise _ctx(src, f"schema: expected {DESIGN_SCHEMA!r}, got {d.get('schema')!r}")
    if d.get("schema_version") != 1:
        raise _ctx(src, f"schema_version: expected 1, got {d.get('schema_version')!r}")
    comps = d.get("compensators")
    if not isinstance(comps, Mapping) or not comps:
        raise _ctx(src, "compensators: expected a non-empty mapping of loop name -> compensator")
    for name, c in comps.items():
        where = f"{src}: compensators.{name}"
        if not isinstance(c, Mapping):
            raise ExportError(f"{where}: expected a mapping")
        if "zpk" not in c:
            raise ExportError(f"{where}.zpk: missing")
        fs = c.get("fs_hz")  # None: a continuous loop (no coefficients)
        if fs is not None and (not isinstance(fs, (int, float)) or not np.isfinite(fs) or fs <= 0):
            raise ExportError(f"{where}.fs_hz: expected a positive number or null, got {fs!r}")
        z = c["zpk"]
        if not isinstance(z, Mapping) or "k" not in z:
            raise ExportError(f"{where}.zpk: expected {{zeros_rad_s, poles_rad_s, k}}")
        for key in ("zeros_rad_s", "poles_rad_s"):
            roots = z.get(key, [])
            if not isinstance(roots, list) or any(
                not isinstance(r, (list, tuple)) or len(r) != 2 for r in roots
            ):
                raise ExportError(f"{where}.zpk.{key}: expected a list of [re, im] pairs")
    return d, src, sha


def _ugf(d: Mapping, name: str) -> float | None:
    c = d["compensators"][name]
    u = c.get("ugf_hz")
    if u is None:
        u = (d.get("loops") or {}).get(name, {}).get("ugf_hz")
    return None if u is None else float(u)


def _prewarp(d: Mapping, name: str) -> float | None:
    """The compensator's own ``prewarp_hz`` (what the tuner analysed), else its UGF."""
    pw = d["compensators"][name].get("prewarp_hz")
    return float(pw) if pw is not None else _ugf(d, name)


def _deviation(zpk: Zpk, sos: NDArray, fs: float) -> tuple[float, float]:
    f = np.geomspace(fs * 1e-5, fs / 20.0, 400)
    r = sos_response(sos, f, fs) / zpk.response(f)
    return float(np.max(np.abs(20 * np.log10(np.abs(r))))), float(np.max(np.abs(np.degrees(np.angle(r)))))


def coefficients_from_design(
    design: Mapping | str | Path, *, method: str | None = None
) -> CoefficientSet:
    """Discretise every compensator of a design at its own ``fs_hz``.

    ``method`` overrides every loop's; by default each compensator's own ``method`` key is used,
    else ``"tustin_prewarp"``.  The prewarp frequency is the compensator's ``prewarp_hz`` when
    given (the tuner records what it analysed), else the loop's ``ugf_hz``.  Compensators with
    ``fs_hz: null`` (continuous loops) have no coefficients and are skipped.
    """
    d, src, sha = load_design(design)
    loops = {}
    skipped = []
    for name, c in d["compensators"].items():
        where = f"{src}: compensators.{name}"
        if c.get("fs_hz") is None:
            skipped.append(name)
            continue
        m = method or c.get("method", "tustin_prewarp")
        if m not in METHODS:
            raise ExportError(f"{where}: method {m!r}: expected one of {METHODS}")
        try:
            zpk = Zpk.from_dict(c["zpk"])
        except (TypeError, ValueError) as exc:
            raise ExportError(f"{where}.zpk: {exc}") from None
        ugf, pw = _ugf(d, name), _prewarp(d, name)
        if m == "tustin_prewarp" and pw is None:
            raise ExportError(f"{where}.ugf_hz: missing (needed to prewarp at the UGF)")
        try:
            dc = discretize(zpk, c["fs_hz"], m, prewarp_hz=pw if m == "tustin_prewarp" else None)
        except ExportError as exc:
            raise ExportError(f"{where}: {exc}") from None
        dev_db, dev_deg = _deviation(zpk, dc.sos, dc.fs_hz)
        delay = c.get("computation_delay_samples")
        loops[name] = LoopCoefficients(
            name, dc.fs_hz, m, dc.prewarp_hz, dc.sos, zpk, ugf,
            None if delay is None else float(delay), dev_db, dev_deg,
        )
    if not loops:
        raise ExportError(f"{src}: compensators: no sampled loop (every fs_hz is null)")
    design_prov = dict(d.get("provenance") or {})
    prov = {
        "design": design_prov,
        "design_source": src,
        "design_sha256": sha,
        "nestdesign_version": __version__,
        "date": _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat(),
        "seed": design_prov.get("seed"),
        "continuous_loops_skipped": skipped,
    }
    return CoefficientSet(loops, prov)


# ----------------------------------------------------------------------------- JSON


def _roots(r: NDArray) -> list[list[float]]:
    return [[float(np.real(x)), float(np.imag(x))] for x in np.atleast_1d(r)]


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
        entry["ugf_hz"] = lc.ugf_hz
        entry["computation_delay_samples"] = lc.computation_delay_samples
        entry["deviation_to_fs_over_20"] = {"max_dev_db": lc.max_dev_db, "max_dev_deg": lc.max_dev_deg}
        loops[name] = entry
    doc = {"schema": COEFF_SCHEMA, "schema_version": COEFF_SCHEMA_VERSION, "loops": loops,
           "provenance": cs.provenance}
    return _compact_json(doc)


_NUM_LIST = re.compile(r"\[\s+([-+0-9.eE,\s]*?)\s+\]")


def _compact_json(doc: Any) -> str:
    """Indented JSON with innermost number lists (SOS rows, [re, im] pairs) on one line."""
    text = json.dumps(doc, indent=2)
    return _NUM_LIST.sub(lambda m: "[" + ", ".join(x.strip() for x in m.group(1).split(",")) + "]",
                         text) + "\n"


def _sos_array(rows: Any, where: str) -> NDArray[np.float64]:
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
    if d.get("schema") != COEFF_SCHEMA or d.get("schema_version") != COEFF_SCHEMA_VERSION:
        raise ExportError(
            f"{source}: schema: expected {COEFF_SCHEMA!r} v{COEFF_SCHEMA_VERSION}, got "
            f"{d.get('schema')!r} v{d.get('schema_version')!r}"
        )
    loops = {}
    for name, e in (d.get("loops") or {}).items():
        where = f"{source}: loops.{name}"
        cont = e.get("continuous")
        dev = e.get("deviation_to_fs_over_20") or {}
        loops[name] = LoopCoefficients(
            name, float(e["fs_hz"]), str(e["method"]), e.get("prewarp_hz"),
            _sos_array(e.get("sos"), f"{where}.sos"),
            None if cont is None else Zpk.from_dict(cont),
            e.get("ugf_hz"), e.get("computation_delay_samples"),
            dev.get("max_dev_db"), dev.get("max_dev_deg"),
        )
    return CoefficientSet(loops, d.get("provenance") or {})


def read_coefficients(path: str | Path) -> CoefficientSet:
    """Read a ``coefficients.json`` file."""
    p = Path(path)
    return parse_json(p.read_text(), str(p))


# ----------------------------------------------------------------------------- CSV


def render_csv(cs: CoefficientSet) -> str:
    """Text of ``coefficients.csv`` (floats in shortest round-trip form)."""
    p = cs.provenance
    lines = [
        f"# {CSV_SCHEMA}: 1",
        f"# nestdesign_version: {p.get('nestdesign_version')}",
        f"# date: {p.get('date')}",
        f"# design_sha256: {p.get('design_sha256')}",
        "# rows [b0 b1 b2 a0 a1 a2] of H(z) = prod (b0 + b1/z + b2/z^2)/(a0 + a1/z + a2/z^2); "
        "controller alone (no delay, no hold)",
        "loop,section,fs_hz,method,b0,b1,b2,a0,a1,a2",
    ]
    for name, lc in cs.loops.items():
        for i, row in enumerate(lc.sos):
            cells = [name, str(i), repr(lc.fs_hz), lc.method] + [repr(float(v)) for v in row]
            lines.append(",".join(cells))
    return "\n".join(lines) + "\n"


def parse_csv(text: str, source: str = "<coefficients.csv>") -> dict[str, tuple[float, NDArray]]:
    """Read ``coefficients.csv`` text: loop -> (fs_hz, sos)."""
    rows: dict[str, list] = {}
    fs: dict[str, float] = {}
    header_seen = False
    for ln, line in enumerate(text.splitlines(), 1):
        if not line.strip() or line.startswith("#"):
            continue
        cells = line.split(",")
        if not header_seen:
            if cells[:4] != ["loop", "section", "fs_hz", "method"] or len(cells) != 10:
                raise ExportError(f"{source}:{ln}: expected the header loop,section,fs_hz,method,b0..a2")
            header_seen = True
            continue
        if len(cells) != 10:
            raise ExportError(f"{source}:{ln}: expected 10 fields, got {len(cells)}")
        try:
            idx, f, vals = int(cells[1]), float(cells[2]), [float(c) for c in cells[4:]]
        except ValueError:
            raise ExportError(f"{source}:{ln}: expected numbers in section, fs_hz and b0..a2") from None
        name = cells[0]
        if idx != len(rows.setdefault(name, [])):
            raise ExportError(f"{source}:{ln}: section {idx} of {name} out of order")
        rows[name].append(vals)
        fs[name] = f
    if not rows:
        raise ExportError(f"{source}: no coefficient rows")
    return {n: (fs[n], np.array(r)) for n, r in rows.items()}


# ----------------------------------------------------------------------------- C


def module_name(loop: str) -> str:
    """Identifier for C / foton: ``h.dws`` -> ``H_DWS``."""
    ident = re.sub(r"[^0-9A-Za-z]+", "_", loop).strip("_").upper()
    if not ident or ident[0].isdigit():
        ident = "L_" + ident
    return ident


def _idents(cs: CoefficientSet) -> dict[str, str]:
    ids = {name: module_name(name) for name in cs.loops}
    if len(set(ids.values())) != len(ids):
        raise ExportError(f"loop names map to clashing identifiers: {ids}")
    return ids


def _c_num(x: float) -> str:
    """C double literal that reads back bit-exact (repr always has '.' or 'e' for finite floats)."""
    return repr(float(x))


def render_c_header(cs: CoefficientSet) -> str:
    """Text of ``coefficients.h``: ``static const double`` SOS arrays and the routine prototype."""
    p = cs.provenance
    out = [
        "/* nestdesign-coefficients-c: 1",
        f" * generated by nestdesign {p.get('nestdesign_version')} on {p.get('date')}",
        f" * design sha256 {p.get('design_sha256')}",
        " * Rows {b0, b1, b2, a0, a1, a2}: H(z) = prod (b0 + b1/z + b2/z^2) / (a0 + a1/z + a2/z^2)",
        " * (a0 = 1), the controller alone: no computation delay, no hold.  Run the cascade with",
        " * nd_sos_df2t() from nestdesign_df2t.c (state zeroed at start: double st[N][2] = {{0}}).",
        " */",
        "#ifndef NESTDESIGN_COEFFICIENTS_H",
        "#define NESTDESIGN_COEFFICIENTS_H",
        "",
        "#include <stddef.h>",
        "",
        "void nd_sos_df2t(const double sos[][6], int n_sections, double state[][2],",
        "                 const double *x, double *y, size_t n);",
    ]
    for name, ident in _idents(cs).items():
        lc = cs.loops[name]
        out += [
            "",
            f"/* loop {name}: {lc.method}"
            + (f", prewarp {lc.prewarp_hz!r} Hz" if lc.prewarp_hz is not None else "") + " */",
            f"#define {ident}_N_SECTIONS {len(lc.sos)}",
            f"static const double {ident}_FS_HZ = {_c_num(lc.fs_hz)};",
            f"static const double {ident}_SOS[{len(lc.sos)}][6] = {{",
        ]
        for row in lc.sos:
            out.append("    {" + ", ".join(_c_num(v) for v in row) + "},")
        out.append("};")
    out += ["", "#endif /* NESTDESIGN_COEFFICIENTS_H */", ""]
    return "\n".join(out)


def render_c_source() -> str:
    """Text of ``nestdesign_df2t.c``: the reference cascade (recursion of ``scipy.signal.sosfilt``)."""
    return """/* nestdesign reference filter: cascade of direct-form-II-transposed second-order sections.
 * Same recursion as scipy.signal.sosfilt (rows {b0, b1, b2, a0 = 1, a1, a2}).
 * state[s][0..1] must start at 0 and is carried between calls.  Compile without
 * floating-point contraction (-ffp-contract=off) to match scipy to the last bit. */
#include <stddef.h>

void nd_sos_df2t(const double sos[][6], int n_sections, double state[][2],
                 const double *x, double *y, size_t n)
{
    for (size_t i = 0; i < n; ++i) {
        double v = x[i];
        for (int s = 0; s < n_sections; ++s) {
            const double *c = sos[s];
            double out = c[0] * v + state[s][0];
            state[s][0] = c[1] * v - c[4] * out + state[s][1];
            state[s][1] = c[2] * v - c[5] * out;
            v = out;
        }
        y[i] = v;
    }
}
"""


_C_ARRAY = re.compile(r"static const double (\w+)_SOS\[(\d+)\]\[6\] = \{(.*?)\};", re.S)
_C_FS = re.compile(r"static const double (\w+)_FS_HZ = ([^;]+);")


def parse_c_header(text: str, source: str = "<coefficients.h>") -> dict[str, tuple[float, NDArray]]:
    """Read the arrays of ``coefficients.h``: identifier -> (fs_hz, sos)."""
    fs = {m.group(1): float(m.group(2)) for m in _C_FS.finditer(text)}
    out = {}
    for m in _C_ARRAY.finditer(text):
        ident, n = m.group(1), int(m.group(2))
        rows = re.findall(r"\{([^{}]*)\}", m.group(3))
        try:
            sos = np.array([[float(v) for v in r.split(",") if v.strip()] for r in rows])
        except ValueError:
            raise ExportError(f"{source}: {ident}_SOS: expected numbers") from None
        if sos.shape != (n, 6):
            raise ExportError(f"{source}: {ident}_SOS: declared [{n}][6], found {sos.shape}")
        if ident not in fs:
            raise ExportError(f"{source}: {ident}_FS_HZ missing")
        out[ident] = (fs[ident], sos)
    if not out:
        raise ExportError(f"{source}: no *_SOS arrays found")
    return out


# ----------------------------------------------------------------------------- foton


FOTON_STYPE = 21  # input: zero history when off; output: immediate
FOTON_MAX_SOS = 10


def _foton_roots(roots: NDArray) -> str:
    parts = []
    for r in np.atleast_1d(roots):
        re_, im = float(np.real(r)), float(np.imag(r))
        parts.append(repr(re_) if im == 0 else f"{re_!r}{'+' if im >= 0 else '-'}i*{abs(im)!r}")
    return "[" + ";".join(parts) + "]"


def _foton_design(z: Zpk) -> str:
    return f'zpk({_foton_roots(z.zeros)},{_foton_roots(z.poles)},{z.k!r},"s")'


def render_foton(cs: CoefficientSet) -> str:
    """Text of a foton/RCG filter file, one module per loop, SOS in filter section 0 (FM1)."""
    ids = _idents(cs)
    p = cs.provenance
    out = [
        "# FILTERS FOR ONLINE SYSTEM",
        "#",
        f"# Computer generated by nestdesign {p.get('nestdesign_version')} on {p.get('date')}",
        f"# design sha256 {p.get('design_sha256')}",
        "# Sections: gain then a1 a2 b1 b2, H(z) = gain * prod (1 + b1/z + b2/z^2)/(1 + a1/z + a2/z^2);",
        "# controller alone (no computation delay, no hold).",
        "#",
        "# MODULES " + " ".join(ids.values()),
        "#",
    ]
    for name, ident in ids.items():
        lc = cs.loops[name]
        sos = lc.sos
        if len(sos) > FOTON_MAX_SOS:
            raise ExportError(f"foton: loop {name} has {len(sos)} sections; a filter module holds "
                              f"at most {FOTON_MAX_SOS}")
        if np.any(sos[:, 0] == 0):
            raise ExportError(
                f"foton: loop {name} ({lc.method}) has a section with b0 = 0 (a pure one-sample delay), "
                "which the foton form (b0 normalised to 1) cannot hold; use method tustin_prewarp, "
                "tustin or matched"
            )
        gain = float(np.prod(sos[:, 0]))
        out.append("#")
        out.append(f"# NESTDESIGN-LOOP {ident} {name}")
        out.append(f"# SAMPLING {ident} {lc.fs_hz!r}")
        if lc.continuous is not None:
            out.append(f"# DESIGN {ident} 0 {_foton_design(lc.continuous)}")
        out.append("#")
        for i, (b0, b1, b2, _a0, a1, a2) in enumerate(sos):
            coeffs = " ".join(f"{v!r}" for v in (float(a1), float(a2), float(b1 / b0), float(b2 / b0)))
            if i == 0:
                out.append(f"{ident} 0 {FOTON_STYPE} {len(sos)} 0 0 nestdesign {gain!r} {coeffs}")
            else:
                out.append(" " * (len(ident) + 1) + coeffs)
    return "\n".join(out) + "\n"


def _parse_foton_roots(text: str, where: str) -> NDArray[np.complex128]:
    inner = text.strip()[1:-1].strip()
    if not inner:
        return np.zeros(0, complex)
    out = []
    for tok in inner.split(";"):
        t = tok.replace(" ", "")
        try:
            if "i*" in t:
                k = t.index("i*")
                sign = -1.0 if t[k - 1] == "-" else 1.0
                out.append(complex(float(t[: k - 1]), sign * float(t[k + 2:])))
            else:
                out.append(complex(float(t), 0.0))
        except (ValueError, IndexError):
            raise ExportError(f"{where}: cannot read root {tok!r}") from None
    return np.array(out, complex)


def parse_foton(text: str, source: str = "<foton file>") -> dict[str, dict[str, Any]]:
    """Read a foton/RCG filter file.

    Returns
    -------
    dict
        Module -> ``{"fs_hz": float | None, "loop": str | None, "sections": {idx: sos array},
        "designs": {idx: Zpk}}``; each section's ``sos`` carries its gain in the first row.
    """
    mods: dict[str, dict[str, Any]] = {}

    def mod(n: str) -> dict[str, Any]:
        return mods.setdefault(n, {"fs_hz": None, "loop": None, "sections": {}, "designs": {}})

    lines = text.splitlines()
    i = 0
    while i < len(lines):
        ln, line = i + 1, lines[i].strip()
        i += 1
        if not line:
            continue
        if line.startswith("#"):
            body = line.lstrip("#").strip()
            tok = body.split()
            if len(tok) >= 3 and tok[0] == "SAMPLING":
                mod(tok[1])["fs_hz"] = float(tok[2])
            elif len(tok) >= 3 and tok[0] == "NESTDESIGN-LOOP":
                mod(tok[1])["loop"] = tok[2]
            elif len(tok) >= 4 and tok[0] == "DESIGN":
                m = re.fullmatch(r'zpk\((\[.*?\]),(\[.*?\]),([^,]+),"s"\)', "".join(tok[3:]))
                if m:
                    where = f"{source}:{ln}"
                    mod(tok[1])["designs"][int(tok[2])] = Zpk(
                        _parse_foton_roots(m.group(1), where), _parse_foton_roots(m.group(2), where),
                        float(m.group(3)))
            continue
        tok = line.split()
        if len(tok) != 12:
            raise ExportError(
                f"{source}:{ln}: expected a 12-token section line (NAME idx STYPE nSOS RAMP "
                f"TIMEOUT secname gain a1 a2 b1 b2), got {len(tok)}"
            )
        try:
            idx, nsos = int(tok[1]), int(tok[3])
            gain = float(tok[7])
            quads = [[float(v) for v in tok[8:12]]]
        except ValueError:
            raise ExportError(f"{source}:{ln}: expected numbers in the section line") from None
        for _ in range(nsos - 1):
            if i >= len(lines):
                raise ExportError(f"{source}:{ln}: {tok[0]} section {idx}: expected {nsos} SOS lines")
            cont = lines[i].split()
            i += 1
            if len(cont) != 4:
                raise ExportError(f"{source}:{i}: expected 4 coefficients a1 a2 b1 b2, got {len(cont)}")
            quads.append([float(v) for v in cont])
        sos = np.array([[1.0, b1, b2, 1.0, a1, a2] for a1, a2, b1, b2 in quads])
        sos[0, :3] *= gain
        mod(tok[0])["sections"][idx] = sos
    return mods


# ----------------------------------------------------------------------------- fixed point


def render_fixed(cs: CoefficientSet, reports: Mapping[str, Any]) -> str:
    """Text of ``coefficients_fixed.json``: integer tables and the quantisation reports."""
    any_rep = next(iter(reports.values()))
    q0 = any_rep.quantized
    fmt = q0.fmt
    cols = {"df2t": ["b0", "b1", "b2", "a1", "a2"], "biquad": ["g", "a11", "a12", "c1", "c2"]}[q0.form]
    loops = {}
    for name, rep in reports.items():
        q = rep.quantized
        entry: dict[str, Any] = {"fs_hz": cs.loops[name].fs_hz, "check": rep.to_dict()}
        if q.integers is not None:
            entry["integers"] = q.integers.tolist()
            entry["shifts"] = q.shifts.tolist()
        else:
            entry["values"] = q.table.tolist()
        loops[name] = entry
    doc = {
        "schema": FIXED_SCHEMA, "schema_version": 1,
        "format": fmt.label, "kind": fmt.kind, "word_bits": fmt.word_bits, "frac_bits": fmt.frac_bits,
        "form": q0.form, "columns": cols,
        "value": "integer * 2**(shift - frac_bits)" if fmt.kind == "fixed" else "value",
        "loops": loops, "provenance": cs.provenance,
    }
    return _compact_json(doc)


def parse_fixed(text: str, source: str = "<coefficients_fixed.json>") -> dict[str, Any]:
    """Read ``coefficients_fixed.json``: ``{"form", "format", "loops": {name: (fs_hz, table)}}``.

    ``table`` holds the coefficient values (floats) rebuilt from the integers and shifts.
    """
    d = json.loads(text)
    if d.get("schema") != FIXED_SCHEMA:
        raise ExportError(f"{source}: schema: expected {FIXED_SCHEMA!r}, got {d.get('schema')!r}")
    frac = d.get("frac_bits")
    loops = {}
    for name, e in d["loops"].items():
        if "integers" in e:
            ints = np.array(e["integers"], dtype=np.int64)
            sh = np.array(e["shifts"], dtype=np.int64)
            table = ints * 2.0 ** (sh - frac)
        else:
            table = np.array(e["values"], dtype=float)
        loops[name] = (float(e["fs_hz"]), table)
    return {"form": d["form"], "format": d["format"], "loops": loops}


# ----------------------------------------------------------------------------- orchestration


def _grid(fs: float) -> NDArray[np.float64]:
    return np.geomspace(fs * 1e-5, 0.49 * fs, 200)


def _rel_err(a: NDArray, b: NDArray) -> float:
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)))


def _check(fmt_name: str, name: str, fs: float, sos: NDArray, lc: LoopCoefficients) -> float:
    if fs != lc.fs_hz:
        raise ExportError(f"round trip {fmt_name}: loop {name}: fs_hz {fs} != {lc.fs_hz}")
    f = _grid(lc.fs_hz)
    err = _rel_err(sos_response(sos, f, fs), lc.response(f))
    if not err <= ROUND_TRIP_RTOL:
        raise ExportError(f"round trip {fmt_name}: loop {name}: response differs by {err:.3g} "
                          f"(relative) from the design SOS")
    return err


def _normalise_formats(formats: str | Iterable[str]) -> list[str]:
    items = [formats] if isinstance(formats, str) else list(formats)
    out: list[str] = []
    for it in items:
        for f in str(it).split(","):
            f = f.strip()
            if f == "all":
                out.extend(x for x in FORMATS if x not in out)
            elif f in FORMATS:
                if f not in out:
                    out.append(f)
            else:
                raise ExportError(f"format {f!r}: expected one of {FORMATS + ('all',)}")
    if "json" not in out:
        out.insert(0, "json")  # coefficients.json is always written (the primary file)
    return out


def write_coefficients(
    design: Mapping | str | Path,
    out_dir: str | Path,
    formats: str | Iterable[str] = ("json",),
    *,
    method: str | None = None,
    fixed_format: str | None = None,
    word_bits: int | None = None,
    frac_bits: int | None = None,
    form: str = "df2t",
    max_dev_db: float | None = None,
    max_dev_deg: float | None = None,
    min_pole_margin: float | None = None,
) -> ExportResult:
    """Discretise a design and write its coefficient files, each checked by reading it back.

    Parameters
    ----------
    design : dict or path
        A ``nestdesign-design`` v1 document (``design.json``).
    out_dir : path
        Folder for the files (created; other files in it are left alone).
    formats : str or iterable of str
        Any of ``json, csv, c, foton, fixed`` or ``all`` (comma-separated strings accepted);
        ``json`` is always included.
    method : str, optional
        Discretisation method for every loop (default ``tustin_prewarp`` at each loop's UGF).
    fixed_format, word_bits, frac_bits : optional
        Number format for ``fixed``: ``"Q2.30"``/``"float32"``, or word and fractional bits
        (default Q2.30).
    form : {"df2t", "biquad"}
        Realisation quantised by ``fixed``.
    max_dev_db, max_dev_deg, min_pole_margin : float, optional
        Limits for the quantised controllers (``fixed``); :class:`ExportError` beyond them, and
        nothing is written.

    Returns
    -------
    ExportResult
    """

    fmts = _normalise_formats(formats)
    fixed_opts = {"fixed_format": fixed_format, "word_bits": word_bits, "frac_bits": frac_bits,
                  "max_dev_db": max_dev_db, "max_dev_deg": max_dev_deg,
                  "min_pole_margin": min_pole_margin}
    given = [k for k, v in fixed_opts.items() if v is not None] + (["form"] if form != "df2t" else [])
    if given and "fixed" not in fmts:
        raise ExportError(f"{', '.join(given)}: only used by the 'fixed' format; add it to formats")
    cs = coefficients_from_design(design, method=method)
    texts: dict[str, str] = {}
    round_trip: dict[str, float] = {}
    reports: dict[str, Any] = {}
    ids = _idents(cs)

    texts["coefficients.json"] = render_json(cs)
    back = parse_json(texts["coefficients.json"])
    round_trip["json"] = max(
        _check("json", n, lc.fs_hz, lc.sos, cs.loops[n]) for n, lc in back.loops.items()
    )
    for n, lc in back.loops.items():
        c0 = cs.loops[n].continuous
        if c0 is not None and lc.continuous is not None:
            f = _grid(lc.fs_hz)
            if _rel_err(lc.continuous.response(f), c0.response(f)) > ROUND_TRIP_RTOL:
                raise ExportError(f"round trip json: loop {n}: continuous zpk differs")
    if "csv" in fmts:
        texts["coefficients.csv"] = render_csv(cs)
        got = parse_csv(texts["coefficients.csv"])
        if set(got) != set(cs.loops):
            raise ExportError(f"round trip csv: loops {sorted(got)} != {sorted(cs.loops)}")
        round_trip["csv"] = max(_check("csv", n, fs, s, cs.loops[n]) for n, (fs, s) in got.items())
    if "c" in fmts:
        texts["coefficients.h"] = render_c_header(cs)
        texts["nestdesign_df2t.c"] = render_c_source()
        got = parse_c_header(texts["coefficients.h"])
        round_trip["c"] = max(_check("c", n, *got[ids[n]], cs.loops[n]) for n in cs.loops)
    if "foton" in fmts:
        texts["coefficients_foton.txt"] = render_foton(cs)
        mods = parse_foton(texts["coefficients_foton.txt"])
        errs = []
        for n, lc in cs.loops.items():
            m = mods.get(ids[n])
            if m is None or 0 not in m["sections"] or m["loop"] != n:
                raise ExportError(f"round trip foton: module {ids[n]} (loop {n}) not read back")
            errs.append(_check("foton", n, m["fs_hz"], m["sections"][0], lc))
            if lc.continuous is not None:
                f = _grid(lc.fs_hz)
                if _rel_err(m["designs"][0].response(f), lc.continuous.response(f)) > ROUND_TRIP_RTOL:
                    raise ExportError(f"round trip foton: loop {n}: # DESIGN zpk differs from the design")
        round_trip["foton"] = max(errs)
    if "fixed" in fmts:
        fmt = parse_format(fixed_format or (None if word_bits is not None else "Q2.30"),
                           word_bits=word_bits, frac_bits=frac_bits)
        problems = []
        for n, lc in cs.loops.items():
            rep = check_quantised(lc.sos, lc.fs_hz, fmt, form=form, max_dev_db=max_dev_db,
                                  max_dev_deg=max_dev_deg, min_pole_margin=min_pole_margin,
                                  raise_on_violation=False)
            reports[n] = rep
            problems += [f"{n}: {v}" for v in rep.violations]
        if problems:
            raise ExportError(f"fixed-point export ({fmt.label}, {form}) exceeds limits: "
                              + "; ".join(problems))
        texts["coefficients_fixed.json"] = render_fixed(cs, reports)
        got = parse_fixed(texts["coefficients_fixed.json"])

        errs = []
        for n, (fs, table) in got["loops"].items():
            q = reports[n].quantized
            if not np.array_equal(table, q.table):
                raise ExportError(
                    f"round trip fixed: loop {n}: integer table does not rebuild the values"
                )
            f = _grid(fs)
            errs.append(_rel_err(form_response(table, got["form"], f, fs), q.response(f, fs)))
        round_trip["fixed"] = max(errs)
    out = Path(out_dir)
    files: dict[str, list[Path]] = {}
    for fm in fmts:
        files[fm] = [atomic_write_text(out / fn, texts[fn]) for fn in FILE_NAMES[fm]]
    return ExportResult(out, files, cs, round_trip, reports)
