"""Reading foton / RCG filter files: the layout foton writes (global ``# SAMPLING RATE``,
``# MODULES``, ``# DESIGN`` lines of any section, section lines with continuation lines, several
sections per module), nestdesign's ``# NESTDESIGN-...`` comments, and the older per-module
``# SAMPLING <MODULE> <rate>`` line.  Writing: :mod:`nestdesign.export.formats.foton`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from nestdesign.errors import ExportError
from nestdesign.lti.discrete import DiscreteController
from nestdesign.lti.zpk import Zpk

__all__ = ["FOTON_MAX_SOS", "FOTON_INPUT_SWITCH", "FOTON_OUTPUT_SWITCH", "FotonSection", "FotonModule",
           "FotonFile", "parse_foton"]

FOTON_MAX_SOS = 10
FOTON_INPUT_SWITCH = {"always_on": 1, "zero_history": 2}
FOTON_OUTPUT_SWITCH = {"immediately": 1, "ramp": 2, "input_crossing": 3, "zero_crossing": 4}
INPUT_SWITCH_NAME = {v: k for k, v in FOTON_INPUT_SWITCH.items()}
OUTPUT_SWITCH_NAME = {v: k for k, v in FOTON_OUTPUT_SWITCH.items()}



@dataclass(frozen=True)
class FotonSection:
    """One filter section (FM ``index + 1``) of a module.

    ``sos`` rows ``[b0, b1, b2, 1, a1, a2]`` with the section gain in the first row;
    ``ramp_s`` (output ``"ramp"``), ``timeout_s`` and ``tolerance`` (crossing modes) converted from
    the file's sample counts with its rate.
    """

    index: int
    name: str
    sos: NDArray[np.float64] = field(repr=False)
    design: str | None = None
    input_switch: str | None = None
    output_switch: str | None = None
    ramp_s: float = 0.0
    timeout_s: float = 0.0
    tolerance: float = 0.0


@dataclass(frozen=True)
class FotonModule:
    """A filter module read from a foton file.

    Attributes
    ----------
    name : str
    fs_hz : float or None
        The exact rate when nestdesign wrote it (``# NESTDESIGN-LOOP``), else the file's rate.
    file_rate_hz : float or None
        The rate foton uses (``# SAMPLING RATE``).
    loop : str or None
        nestdesign loop name.
    sections : dict of int to FotonSection
    continuous : dict of int to Zpk
        The continuous designs nestdesign recorded (``# NESTDESIGN-CONTINUOUS``).
    """

    name: str
    fs_hz: float | None
    file_rate_hz: float | None
    loop: str | None
    sections: dict[int, FotonSection]
    continuous: dict[int, Zpk]

    def controller(self, indices: Any = None) -> DiscreteController:
        """The cascade of sections ``indices`` (0-based, default all) as a DiscreteController."""
        idx = sorted(self.sections) if indices is None else list(indices)
        missing = [i for i in idx if i not in self.sections]
        if missing or not idx:
            raise ExportError(f"foton module {self.name}: no section(s) {missing or idx} (has "
                              f"{sorted(self.sections)}, 0-based: FM1 is 0)")
        if self.fs_hz is None:
            raise ExportError(f"foton module {self.name}: no sampling rate in the file")
        sos = np.vstack([self.sections[i].sos for i in idx])
        return DiscreteController.from_sos(sos, self.fs_hz, method="foton", name=self.loop or self.name)


@dataclass(frozen=True)
class FotonFile:
    """A parsed foton file: its rate, module order and modules."""

    rate_hz: float | None
    module_names: tuple[str, ...]
    modules: dict[str, FotonModule]

    def __getitem__(self, name: str) -> FotonModule:
        try:
            return self.modules[name]
        except KeyError:
            raise ExportError(f"foton file: no module {name!r} (modules: {sorted(self.modules)})") from None

    def __contains__(self, name: object) -> bool:
        return name in self.modules

    def get(self, name: str, default: Any = None) -> Any:
        """Module ``name`` or ``default``."""
        return self.modules.get(name, default)


# ----------------------------------------------------------------------------- reading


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


_ZPK_S = re.compile(r'zpk\((\[.*?\]),(\[.*?\]),([^,]+),"s"\)')


class _Reader:
    """State of one pass over a foton file."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.rate: float | None = None
        self.order: list[str] = []
        self.exact: dict[str, float] = {}
        self.loops: dict[str, str] = {}
        self.designs: dict[tuple[str, int], str] = {}
        self.continuous: dict[str, dict[int, Zpk]] = {}
        self.sections: dict[str, dict[int, FotonSection]] = {}

    def comment(self, body: str, ln: int) -> None:
        tok = body.split()
        where = f"{self.source}:{ln}"
        if not tok:
            return
        head = tok[0]
        if head == "MODULES":
            self.order += [t for t in tok[1:] if t not in self.order]
        elif head == "SAMPLING" and len(tok) >= 3:
            try:
                value = float(tok[2])
            except ValueError:
                raise ExportError(f"{where}: SAMPLING: expected a number, got {tok[2]!r}") from None
            if tok[1] == "RATE":
                self.rate = value
            else:  # older per-module line (nestdesign before 0.2): kept as that module's rate
                self.exact.setdefault(tok[1], value)
        elif head == "DESIGN" and len(tok) >= 4:
            try:
                idx = int(tok[2])
            except ValueError:
                raise ExportError(f"{where}: DESIGN: expected a section index, got {tok[2]!r}") from None
            key = (tok[1], idx)
            self.designs[key] = self.designs.get(key, "") + "".join(tok[3:])
        elif head == "NESTDESIGN-LOOP" and len(tok) >= 3:
            self.loops[tok[1]] = tok[2]
            if len(tok) >= 4:
                self.exact[tok[1]] = float(tok[3])
        elif head == "NESTDESIGN-CONTINUOUS" and len(tok) >= 4:
            m = _ZPK_S.fullmatch("".join(tok[3:]))
            if m:
                self.continuous.setdefault(tok[1], {})[int(tok[2])] = Zpk(
                    _parse_foton_roots(m.group(1), where), _parse_foton_roots(m.group(2), where),
                    float(m.group(3)))
        elif head == "DESIGN" or head == "NESTDESIGN-LOOP":
            raise ExportError(f"{where}: {head}: too few fields")

    def section(self, tok: list[str], lines: list[str], i: int, ln: int) -> int:
        if len(tok) != 12:
            raise ExportError(
                f"{self.source}:{ln}: expected a 12-token section line (NAME idx STYPE nSOS RAMP "
                f"TIMEOUT secname gain a1 a2 b1 b2), got {len(tok)}"
            )
        try:
            idx, stype, nsos = int(tok[1]), int(tok[2]), int(tok[3])
            ramp, timeout = float(tok[4]), float(tok[5])
            gain = float(tok[7])
            quads = [[float(v) for v in tok[8:12]]]
        except ValueError:
            raise ExportError(f"{self.source}:{ln}: expected numbers in the section line") from None
        if not 0 <= idx < FOTON_MAX_SOS or not 1 <= nsos <= FOTON_MAX_SOS:
            raise ExportError(f"{self.source}:{ln}: section index {idx} / {nsos} SOS: expected "
                              f"0-9 and 1-{FOTON_MAX_SOS}")
        for _ in range(nsos - 1):
            if i >= len(lines):
                raise ExportError(f"{self.source}:{ln}: {tok[0]} section {idx}: expected {nsos} SOS lines")
            cont = lines[i].split()
            i += 1
            if len(cont) != 4:
                raise ExportError(f"{self.source}:{i}: expected 4 coefficients a1 a2 b1 b2, got {len(cont)}")
            try:
                quads.append([float(v) for v in cont])
            except ValueError:
                raise ExportError(f"{self.source}:{i}: expected numbers a1 a2 b1 b2") from None
        sos = np.array([[1.0, b1, b2, 1.0, a1, a2] for a1, a2, b1, b2 in quads])
        sos[0, :3] *= gain
        self.sections.setdefault(tok[0], {})[idx] = FotonSection(
            idx, tok[6], sos, None, INPUT_SWITCH_NAME.get(stype // 10), OUTPUT_SWITCH_NAME.get(stype % 10), ramp, timeout)
        return i

    def _switching(self, s: FotonSection, rate: float | None) -> FotonSection:
        """Sample counts of a raw section -> seconds (ramp, timeout) and the crossing tolerance."""
        r = rate or 1.0
        ramp, field5 = s.ramp_s, s.timeout_s  # raw RAMP and TIMEOUT fields here
        if s.output_switch == "ramp":
            return replace(s, ramp_s=ramp / r, timeout_s=field5 / r, tolerance=0.0)
        if s.output_switch in ("input_crossing", "zero_crossing"):
            return replace(s, ramp_s=0.0, timeout_s=field5 / r, tolerance=ramp)
        return replace(s, ramp_s=0.0, timeout_s=field5 / r, tolerance=0.0)

    def result(self) -> FotonFile:
        names = list(self.order) + [n for n in self.sections if n not in self.order]
        mods = {}
        for n in names:
            fs = self.exact.get(n, self.rate)
            rate = self.rate if self.rate is not None else fs
            secs = {i: replace(self._switching(s, rate), design=self.designs.get((n, i)))
                    for i, s in sorted(self.sections.get(n, {}).items())}
            mods[n] = FotonModule(n, fs, rate, self.loops.get(n), secs, self.continuous.get(n, {}))
        return FotonFile(self.rate, tuple(names), mods)


def parse_foton(text: str, source: str = "<foton file>") -> FotonFile:
    """Read a foton / RCG filter file (see the module docstring for what is understood).

    Parameters
    ----------
    text : str
        The file's text.
    source : str
        Name used in error messages (``source:line: ...``).

    Returns
    -------
    FotonFile
        ``file[name]`` is a :class:`FotonModule`; its sections' ``sos`` carry their gain in the
        first row; ``module.controller()`` is the cascade as a DiscreteController.
    """
    rd = _Reader(source)
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        ln, line = i + 1, lines[i].strip()
        i += 1
        if not line:
            continue
        if line.startswith("#"):
            rd.comment(line.lstrip("#").strip(), ln)
            continue
        i = rd.section(line.split(), lines, i, ln)
    return rd.result()
