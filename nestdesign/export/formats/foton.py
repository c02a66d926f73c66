"""foton / RCG filter files (LIGO CDS): the files foton, python-foton and the RCG front ends load.

Writing (:func:`render_foton_files`)
    One file per sample rate, ``foton_<rate>Hz.txt``, since a foton file has one global rate
    (``# SAMPLING RATE <int>``; foton reads no per-module rate).  Each loop is a module
    (``h.dws`` -> ``H_DWS``) with its whole cascade in filter section 0 (FM1)::

        # MODULES H_DWS V_DWS
        # SAMPLING RATE 19531
        # DESIGN   H_DWS 0 sos(g, [b1; b2; a1; a2; ...])
        H_DWS    0 22 2      19531      0 nd_h_dws g a1 a2 b1 b2
                                                  a1 a2 b1 b2

    The ``# DESIGN`` string is foton's ``sos(...)`` form of exactly the written coefficients, so
    foton's own conversion reproduces them bit for bit and it prints no "mismatch between design
    and coefficients" warning.  The continuous design (rad/s zpk) and the exact rate go into
    ``# NESTDESIGN ...`` comment lines, which foton ignores.

    Section line: ``NAME idx STYPE nSOS RAMP TIMEOUT secname gain a1 a2 b1 b2``, ``H(z) = gain *
    prod (1 + b1/z + b2/z^2) / (1 + a1/z + a2/z^2)``.  ``STYPE = 10 * input + output``:

    =======================  ===========================================================
    ``input_switch``         ``"zero_history"`` (2, default: history cleared when the filter
                             is switched on) or ``"always_on"`` (1)
    ``output_switch``        ``"ramp"`` (2, default: the output is ramped over ``ramp_s``, so an
                             integrator switched in does not step the actuator),
                             ``"immediately"`` (1), ``"input_crossing"`` (3) or
                             ``"zero_crossing"`` (4)
    ``ramp_s``               ramp time (s, default 1.0) for ``"ramp"``; written in samples
                             (``RAMP = round(ramp_s * rate)``, at least 1)
    ``timeout_s``            for the crossing modes: switch anyway after this time (s); their
                             RAMP field is the crossing tolerance (``tolerance``)
    =======================  ===========================================================

Integer rates
    foton stores the rate as an integer.  A loop at a non-integer rate (19531.25 Hz) is written
    at ``round(fs)`` with a :class:`~nestdesign.errors.DiscretizationWarning` that states the
    resulting relative response error ``max |H(f; round(fs)) / H(f; fs) - 1|`` on
    :func:`foton_grid` (the same coefficients read at the rounded rate); the error is also
    returned by :func:`foton_rate_error`.

Reading (:func:`parse_foton`, in :mod:`nestdesign.export.formats.foton_read`)
    Real foton files: the global ``# SAMPLING RATE``, ``# MODULES`` lines, ``# DESIGN`` lines of any
    section, section lines with continuation lines, several sections per module; also the older
    per-module ``# SAMPLING <MODULE> <rate>`` line nestdesign used to write.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from nestdesign.errors import DiscretizationWarning, ExportError
from nestdesign.export.coefficient_set import CoefficientSet
from nestdesign.export.formats.foton_read import (
    FOTON_INPUT_SWITCH,
    FOTON_MAX_SOS,
    FOTON_OUTPUT_SWITCH,
    FotonFile,
    FotonModule,
    FotonSection,
    parse_foton,
)
from nestdesign.lti.discrete import DiscreteController
from nestdesign.lti.sos import sos_response
from nestdesign.lti.zpk import Zpk

# the reader's names are importable from here too (one module for the format's users)
__all__ = [
    "FOTON_INPUT_SWITCH",
    "FOTON_OUTPUT_SWITCH",
    "FotonOptions",
    "FotonSection",
    "FotonModule",
    "FotonFile",
    "foton_file_name",
    "foton_grid",
    "foton_rate_error",
    "render_foton",
    "render_foton_files",
    "parse_foton",
]

@dataclass(frozen=True)
class FotonOptions:
    """Switching of the written sections (see the module docstring for the meaning)."""

    input_switch: str = "zero_history"
    output_switch: str = "ramp"
    ramp_s: float = 1.0
    timeout_s: float = 0.0
    tolerance: float = 0.0

    def __post_init__(self) -> None:
        if self.input_switch not in FOTON_INPUT_SWITCH:
            raise ExportError(f"foton input_switch={self.input_switch!r}: expected one of "
                              f"{tuple(FOTON_INPUT_SWITCH)}")
        if self.output_switch not in FOTON_OUTPUT_SWITCH:
            raise ExportError(f"foton output_switch={self.output_switch!r}: expected one of "
                              f"{tuple(FOTON_OUTPUT_SWITCH)}")
        for key in ("ramp_s", "timeout_s", "tolerance"):
            v = getattr(self, key)
            if not np.isfinite(v) or v < 0:
                raise ExportError(f"foton {key}={v!r}: expected a number >= 0")
        if self.output_switch == "ramp" and self.ramp_s <= 0:
            raise ExportError("foton output_switch='ramp' needs ramp_s > 0 (foton rejects a zero ramp)")

    def fields(self, rate: int) -> tuple[int, str, str]:
        """``STYPE``, ``RAMP`` and ``TIMEOUT`` fields at an integer file rate."""
        stype = 10 * FOTON_INPUT_SWITCH[self.input_switch] + FOTON_OUTPUT_SWITCH[self.output_switch]
        if self.output_switch == "ramp":
            return stype, str(max(1, round(self.ramp_s * rate))), "0"
        if self.output_switch == "immediately":
            return stype, "0", "0"
        return stype, repr(float(self.tolerance)), str(round(self.timeout_s * rate))


# ----------------------------------------------------------------------------- rates


def foton_grid(fs_hz: float, rate: float | None = None, n: int = 2000) -> NDArray[np.float64]:
    """Frequencies (Hz) on which foton responses are compared: ``fs * 1e-5`` to 0.45 of the
    lower of ``fs`` and the file rate.

    Parameters
    ----------
    fs_hz : float
        The loop's rate in Hz.
    rate : float, optional
        The rate written to the foton file (default ``fs_hz``).
    n : int
        Number of log-spaced points.

    Returns
    -------
    ndarray
    """
    top = 0.45 * min(fs_hz, fs_hz if rate is None else rate)
    return np.geomspace(fs_hz * 1e-5, top, n)


def foton_rate_error(sos: NDArray, fs_hz: float, rate: float) -> float:
    """Largest relative response error of ``sos`` read at ``rate`` instead of ``fs_hz``.

    Parameters
    ----------
    sos : ndarray, shape (n, 6)
        Second-order sections designed at ``fs_hz``.
    fs_hz : float
        Design rate in Hz.
    rate : float
        Rate foton reads them at, in Hz.

    Returns
    -------
    float
    """
    f = foton_grid(fs_hz, rate)
    h = sos_response(sos, f, fs_hz)
    return float(np.max(np.abs(sos_response(sos, f, rate) / h - 1.0)))


def _file_rate(fs: float) -> int:
    r = int(round(fs))
    if r < 1:
        raise ExportError(f"foton: rate {fs} Hz rounds to {r}; foton needs an integer rate >= 1 Hz")
    return r


def foton_file_name(rate: int) -> str:
    """``foton_<rate>Hz.txt``.

    Parameters
    ----------
    rate : int
        The file's integer rate in Hz.

    Returns
    -------
    str
    """
    return f"foton_{rate}Hz.txt"


# ----------------------------------------------------------------------------- writing


def _foton_roots(roots: NDArray) -> str:
    parts = []
    for r in np.atleast_1d(roots):
        re_, im = float(np.real(r)), float(np.imag(r))
        parts.append(repr(re_) if im == 0 else f"{re_!r}{'+' if im >= 0 else '-'}i*{abs(im)!r}")
    return "[" + ";".join(parts) + "]"


def _zpk_string(z: Zpk) -> str:
    return f'zpk({_foton_roots(z.zeros)},{_foton_roots(z.poles)},{z.k!r},"s")'


def _check_cascade(name: str, lc: DiscreteController) -> None:
    sos = lc.sos
    if len(sos) > FOTON_MAX_SOS:
        raise ExportError(f"foton: loop {name} has {len(sos)} sections; a filter section holds "
                          f"at most {FOTON_MAX_SOS}")
    if np.any(sos[:, 0] == 0):
        raise ExportError(
            f"foton: loop {name} ({lc.method}) has a section with b0 = 0 (a pure one-sample delay), "
            "which the foton form (b0 normalised to 1) cannot hold; use method tustin_prewarp, "
            "tustin, matched or lsq"
        )


def _quads(sos: NDArray) -> tuple[float, list[tuple[float, float, float, float]]]:
    gain = float(np.prod(sos[:, 0]))
    quads = [(float(a1), float(a2), float(b1 / b0), float(b2 / b0))
             for b0, b1, b2, _a0, a1, a2 in sos]
    return gain, quads


def render_foton(cs: CoefficientSet, rate: int | None = None,
                 options: FotonOptions | None = None) -> str:
    """Text of the foton file of the loops that run at integer rate ``rate`` (see module doc).

    No rate-rounding warning here: see :func:`render_foton_files`.

    Parameters
    ----------
    cs : CoefficientSet
    rate : int, optional
        The file's rate; may be omitted when every loop rounds to the same rate.
    options : FotonOptions, optional
        Switching of the sections (default zero-history input, 1 s output ramp).
    """
    opt = options or FotonOptions()
    ids = cs.identifiers()
    rates = {n: _file_rate(lc.fs_hz) for n, lc in cs.loops.items()}
    if rate is None:
        if len(set(rates.values())) != 1:
            raise ExportError(f"foton: loops run at {sorted(set(rates.values()))} Hz; a foton file has one "
                              "rate (use render_foton_files)")
        rate = next(iter(rates.values()))
    names = [n for n in cs.loops if rates[n] == rate]
    if not names:
        raise ExportError(f"foton: no loop at {rate} Hz")
    exact = {cs.loops[n].fs_hz for n in names}
    if len(exact) > 1:
        raise ExportError(f"foton: loops {names} run at different rates {sorted(exact)} Hz that all "
                          f"round to {rate} Hz; one foton file cannot hold them")
    p = cs.provenance
    stype, ramp, timeout = opt.fields(rate)
    out = [
        "# FILTERS FOR ONLINE SYSTEM",
        "#",
        f"# Computer generated by nestdesign {p.get('nestdesign_version')} on {p.get('date')}",
        f"# design sha256 {p.get('design_sha256')}",
        "# controller alone (no computation delay, no hold); switching "
        f"{opt.input_switch}/{opt.output_switch}",
        "#",
        "# MODULES " + " ".join(ids[n] for n in names),
        "#",
        f"# SAMPLING RATE {rate}",
        "#",
    ]
    bar = "#" * 80
    for name in names:
        lc, ident = cs.loops[name], ids[name]
        _check_cascade(name, lc)
        gain, quads = _quads(lc.sos)
        flat = "; ".join(repr(v) for a1, a2, b1, b2 in quads for v in (b1, b2, a1, a2))
        out += [bar, f"### {ident:<72} ###", bar,
                f"# NESTDESIGN-LOOP {ident} {name} {lc.fs_hz!r}"]
        if lc.continuous is not None:
            out.append(f"# NESTDESIGN-CONTINUOUS {ident} 0 {_zpk_string(lc.continuous)}")
        out.append(f"# DESIGN   {ident} 0 sos({gain!r}, [{flat}])")
        out.append("###" + " " * 74 + "###")
        secname = "nd_" + ident.lower()[:16]
        for i, (a1, a2, b1, b2) in enumerate(quads):
            coeffs = "  ".join(repr(v) for v in (a1, a2, b1, b2))
            if i == 0:
                out.append(f"{ident:<8} 0 {stype} {len(quads):<6} {ramp:<6} {timeout:<6} {secname} "
                           f"{gain!r}  {coeffs}")
            else:
                out.append(" " * 40 + coeffs)
    return "\n".join(out) + "\n"


def render_foton_files(cs: CoefficientSet, options: FotonOptions | None = None, *,
                       warn: bool = True) -> tuple[dict[str, str], dict[str, float]]:
    """Texts of every foton file (one per rate) and each loop's rate-rounding error.

    Parameters
    ----------
    cs : CoefficientSet
        The coefficients.
    options : FotonOptions, optional
        Input/output switching and ramp (default: zero history, 1 s ramp).
    warn : bool
        Warn on non-integer rates.

    Returns
    -------
    (files, rounding_error)
        File name -> text; loop -> relative response error of its coefficients at the written
        integer rate (0.0 at integer rates).  With ``warn``, a DiscretizationWarning states
        every non-zero error.
    """
    rates: dict[int, list[str]] = {}
    errors: dict[str, float] = {}
    for n, lc in cs.loops.items():
        r = _file_rate(lc.fs_hz)
        rates.setdefault(r, []).append(n)
        errors[n] = 0.0 if r == lc.fs_hz else foton_rate_error(lc.sos, lc.fs_hz, r)
        if errors[n] and warn:
            warnings.warn(
                f"foton: loop {n} runs at {lc.fs_hz!r} Hz; foton stores integer rates, so it is "
                f"written at {r} Hz and foton's response of these coefficients differs from the "
                f"design by up to {errors[n]:.3g} (relative, up to {0.45 * min(r, lc.fs_hz):.4g} Hz)",
                DiscretizationWarning, stacklevel=2)
    files = {foton_file_name(r): render_foton(cs, r, options) for r in sorted(rates, reverse=True)}
    return files, errors
