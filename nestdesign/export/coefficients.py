"""Coefficient files for the real-time controllers: discretise a design, render every requested
format, read each back and compare it with the design, then write the files atomically.

Formats (``write_coefficients(design, out_dir, formats=...)``; writers and readers in
:mod:`nestdesign.export.formats`):

``json`` -> ``coefficients.json`` (primary, always written)
    schema ``nestdesign-coefficients`` v1, see :mod:`nestdesign.export.formats.json`.
``csv`` -> ``coefficients.csv``
    one row per section: ``loop,section,fs_hz,method,b0,b1,b2,a0,a1,a2``.
``c`` -> ``coefficients.h`` + ``nestdesign_df2t.c``
    ``static const double <LOOP>_SOS[n][6]`` arrays and a reference DF2T cascade routine.
``foton`` -> ``foton_<rate>Hz.txt``, one per integer sample rate
    foton / RCG filter files, see :mod:`nestdesign.export.formats.foton` (switching options in
    ``foton_options``; a non-integer rate is written rounded, with a warning stating the error).
``fixed`` -> ``coefficients_fixed.json``
    integer tables of a quantised realisation (see :mod:`nestdesign.export.fixedpoint`) with the
    quantisation report of every loop.

Nothing is written unless every file read back agrees with the design (relative response
difference at most :data:`ROUND_TRIP_RTOL`).
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np
from numpy.typing import NDArray

from nestdesign.atomic import atomic_write_text
from nestdesign.errors import DiscretizationWarning, ExportError
from nestdesign.export.coefficient_set import CoefficientSet, coefficients_from_design
from nestdesign.export.design import Design
from nestdesign.export.fixedpoint import form_response, parse_format
from nestdesign.export.formats.c import parse_c_header, render_c_header, render_c_source
from nestdesign.export.formats.csv import parse_csv, render_csv
from nestdesign.export.formats.fixed import parse_fixed, render_fixed
from nestdesign.export.formats.foton import FotonOptions, parse_foton, render_foton_files
from nestdesign.export.formats.json import parse_json, read_coefficients, render_json
from nestdesign.export.quantisation import check_quantised
from nestdesign.lti.discrete import DiscreteController
from nestdesign.lti.sos import sos_response

# CoefficientSet, coefficients_from_design and read_coefficients are also importable from here
# (their home before the split)
__all__ = ["FORMATS", "FILE_NAMES", "ROUND_TRIP_RTOL", "ExportResult", "write_coefficients",
           "CoefficientSet", "coefficients_from_design", "read_coefficients"]

FORMATS = ("json", "csv", "c", "foton", "fixed")
FILE_NAMES = {
    "json": ("coefficients.json",),
    "csv": ("coefficients.csv",),
    "c": ("coefficients.h", "nestdesign_df2t.c"),
    "foton": (),  # foton_<rate>Hz.txt, one per rate: see ExportResult.files
    "fixed": ("coefficients_fixed.json",),
}
#: relative response agreement required of every read-back file (text is exact to the last bit)
ROUND_TRIP_RTOL = 1e-9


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
    quantisation : dict
        Loop -> :class:`~nestdesign.export.quantisation.QuantisationReport` (``fixed`` only).
    foton_rate_error : dict
        Loop -> relative response error of its foton file from rounding the rate to an integer
        (``foton`` only; 0.0 at integer rates).
    """

    out_dir: Path
    files: dict[str, list[Path]]
    coefficients: CoefficientSet
    round_trip: dict[str, float]
    quantisation: dict[str, Any]
    foton_rate_error: dict[str, float] = field(default_factory=dict)

    @property
    def quantization(self) -> dict[str, Any]:
        """Deprecated spelling of :attr:`quantisation`."""
        warnings.warn("ExportResult.quantization is deprecated; use .quantisation", DeprecationWarning,
                      stacklevel=2)
        return self.quantisation


def _grid(fs: float) -> NDArray[np.float64]:
    return np.geomspace(fs * 1e-5, 0.49 * fs, 200)


def _rel_err(a: NDArray, b: NDArray) -> float:
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)))


def _check(fmt_name: str, name: str, fs: float, sos: NDArray, lc: DiscreteController) -> float:
    if fs != lc.fs_hz:
        raise ExportError(f"round trip {fmt_name}: loop {name}: fs_hz {fs} != {lc.fs_hz}")
    f = _grid(lc.fs_hz)
    err = _rel_err(sos_response(sos, f, fs), lc.sos_response(f))
    if not err <= ROUND_TRIP_RTOL:
        raise ExportError(f"round trip {fmt_name}: loop {name}: response differs by {err:.3g} "
                          f"(relative) from the design SOS")
    return err


def _normalise_formats(formats: str | Iterable[str]) -> list[str]:
    items = [formats] if isinstance(formats, str) else list(formats)
    out: list[str] = []
    for it in items:
        for part in str(it).split(","):
            f = part.strip()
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
    design: Design | Mapping | str | Path,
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
    lsq_options: Mapping[str, Any] | None = None,
    foton_options: FotonOptions | Mapping[str, Any] | None = None,
) -> ExportResult:
    """Discretise a design and write its coefficient files, each checked by reading it back.

    Parameters
    ----------
    design : dict or path
        A :class:`~nestdesign.export.design.Design`, its dict or a path to ``design.json``.
    out_dir : path
        Folder for the files (created; other files in it are left alone).
    formats : str or iterable of str
        Any of ``json, csv, c, foton, fixed`` or ``all`` (comma-separated strings accepted);
        ``json`` is always included.
    method : str, optional
        Discretisation method for every loop (default: each compensator's own, else
        ``tustin_prewarp`` at the loop's UGF).
    fixed_format, word_bits, frac_bits : optional
        Number format for ``fixed``: ``"Q2.30"``/``"float32"``, or word and fractional bits
        (default Q2.30).
    form : {"df2t", "biquad"}
        Realisation quantised by ``fixed``.
    max_dev_db, max_dev_deg, min_pole_margin : float, optional
        Limits for the quantised controllers (``fixed``); :class:`ExportError` beyond them, and
        nothing is written.  Without them, a quantised controller that fails the built-in checks
        (a pole on or outside the unit circle, an integrator moved off ``z = 1``, a denominator
        coefficient that does not fit the format; integrators,
        single or double, are kept exactly at 1) fails a ``fixed``-only export; among other
        formats ``coefficients_fixed.json`` is left out with a :class:`DiscretizationWarning`.
    lsq_options : mapping, optional
        Options of ``method="lsq"`` (see :func:`nestdesign.lti.c2d.discretize`).
    foton_options : FotonOptions or mapping, optional
        Switching of the foton sections (``input_switch``, ``output_switch``, ``ramp_s``,
        ``timeout_s``, ``tolerance``; default zero-history input, 1 s output ramp).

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
    cs = coefficients_from_design(design, method=method, lsq_options=lsq_options)
    texts: dict[str, str] = {}
    round_trip: dict[str, float] = {}
    reports: dict[str, Any] = {}
    ids = cs.identifiers()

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
    foton_names: list[str] = []
    foton_err: dict[str, float] = {}
    if "foton" in fmts:
        opts = foton_options if isinstance(foton_options, FotonOptions) else \
            FotonOptions(**dict(foton_options or {}))
        ftexts, foton_err = render_foton_files(cs, opts)
        texts.update(ftexts)
        foton_names = list(ftexts)
        round_trip["foton"] = max(_check_foton(fn, t, cs, ids) for fn, t in ftexts.items())
    if "fixed" in fmts:
        fmt = parse_format(fixed_format or (None if word_bits is not None else "Q2.30"),
                           word_bits=word_bits, frac_bits=frac_bits)
        problems = []
        for n, lc in cs.loops.items():
            try:
                rep = check_quantised(lc.sos, lc.fs_hz, fmt, form=form, max_dev_db=max_dev_db,
                                      max_dev_deg=max_dev_deg, min_pole_margin=min_pole_margin,
                                      raise_on_violation=False)
            except ExportError as exc:  # a denominator coefficient does not fit the format
                problems.append(f"{n}: {exc}")
                continue
            reports[n] = rep
            problems += [f"{n}: {v}" for v in rep.violations]
        limits_given = any(v is not None for v in (max_dev_db, max_dev_deg, min_pole_margin))
        if problems and (limits_given or set(fmts) <= {"json", "fixed"}):
            raise ExportError(f"fixed-point export ({fmt.label}, {form}) exceeds limits: "
                              + "; ".join(problems))
        if problems:
            # one format of several: the others are still right, so they are written
            warnings.warn(f"fixed-point export ({fmt.label}, {form}) not written: " + "; ".join(problems)
                          + " (the other formats are written; export --format fixed alone to fail on this)",
                          DiscretizationWarning, stacklevel=2)
            fmts = [x for x in fmts if x != "fixed"]
            reports = {}
    if "fixed" in fmts:
        texts["coefficients_fixed.json"] = render_fixed(cs, reports)
        got = parse_fixed(texts["coefficients_fixed.json"])

        errs = []
        for n, (fs, table) in got["loops"].items():
            q = reports[n].quantised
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
        names = foton_names if fm == "foton" else FILE_NAMES[fm]
        files[fm] = [atomic_write_text(out / fn, texts[fn]) for fn in names]
    return ExportResult(out, files, cs, round_trip, reports, foton_err)


_SOS_DESIGN = re.compile(r"sos\(([^,]+),\[(.*)\]\)")


def _check_foton(fname: str, text: str, cs: CoefficientSet, ids: Mapping[str, str]) -> float:
    """Read one foton file back: rate, loop, coefficients and that ``# DESIGN`` maps onto them."""
    got = parse_foton(text, fname)
    errs = []
    for n, lc in cs.loops.items():
        m = got.get(ids[n])
        if m is None:
            continue
        if 0 not in m.sections or m.loop != n:
            raise ExportError(f"round trip foton: {fname}: module {ids[n]} (loop {n}) not read back")
        if m.file_rate_hz != round(lc.fs_hz):
            raise ExportError(f"round trip foton: {fname}: rate {m.file_rate_hz} != round({lc.fs_hz})")
        sec = m.sections[0]
        errs.append(_check("foton", n, m.fs_hz, sec.sos, lc))
        d = _SOS_DESIGN.fullmatch(sec.design or "")
        if d is None:
            raise ExportError(f"round trip foton: {fname}: {ids[n]} has no sos(...) # DESIGN line")
        vals = [float(v) for v in d.group(2).split(";")]
        quads = np.array(vals).reshape(-1, 4)  # b1 b2 a1 a2 per section
        gain = float(d.group(1))
        back = np.column_stack([np.ones(len(quads)), quads[:, 0], quads[:, 1], np.ones(len(quads)),
                                quads[:, 2], quads[:, 3]])
        back[0, :3] *= gain
        if not np.array_equal(back, sec.sos):
            raise ExportError(f"round trip foton: {fname}: {ids[n]}: # DESIGN does not reproduce the "
                              "coefficients (foton would warn of a mismatch)")
        if lc.continuous is not None and 0 in m.continuous:
            f = _grid(lc.fs_hz)
            if _rel_err(m.continuous[0].response(f), lc.continuous.response(f)) > ROUND_TRIP_RTOL:
                raise ExportError(f"round trip foton: loop {n}: continuous zpk differs from the design")
    if not errs:
        raise ExportError(f"round trip foton: {fname}: no module read back")
    return max(errs)

