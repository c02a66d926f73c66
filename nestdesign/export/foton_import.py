"""Import the filters already running: a foton module's sections as a compensator for a spec.

:func:`import_foton` reads a foton file (:func:`nestdesign.export.formats.foton.parse_foton`),
cascades the chosen sections of one module into a
:class:`~nestdesign.lti.discrete.DiscreteController` at the file's rate, and maps it back to a
continuous zpk with the inverse of the plain Tustin map
(:func:`nestdesign.lti.c2d.inverse_tustin`).  In a spec loop with the same ``fs_hz`` and
``discretization: {method: tustin}`` that zpk discretises to the running filter again, so the
loop analysed is the one running today.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from nestdesign.errors import ExportError
from nestdesign.export.bridge import compensator_block
from nestdesign.export.formats.foton import FotonModule, parse_foton
from nestdesign.lti.c2d import discretize, inverse_tustin
from nestdesign.lti.discrete import DiscreteController
from nestdesign.lti.zpk import Zpk
from nestdesign.spec.compensators import block_zpk

__all__ = ["ImportedFilter", "import_foton"]


@dataclass(frozen=True)
class ImportedFilter:
    """A foton module's sections as nestdesign objects.

    Attributes
    ----------
    source, module : str
    fs_hz : float
        The file's rate.
    sections : tuple of int
        Filter modules used, 1-based (FM1 ... FM10).
    names : tuple of str
        Their section names.
    controller : DiscreteController
        The cascade as it runs.
    continuous : Zpk
        Its inverse-Tustin continuous equivalent.
    block : dict
        ``zpk`` compensator block (spec YAML form) of ``continuous``.
    block_error : float
        Largest relative difference between the block discretised with ``tustin`` at ``fs_hz``
        and the running filter (up to 0.45 fs; rounding, or the Q limit of notch zeros).
    """

    source: str
    module: str
    fs_hz: float
    sections: tuple[int, ...]
    names: tuple[str, ...]
    controller: DiscreteController
    continuous: Zpk
    block: dict[str, Any]
    block_error: float

    def spec_loop(self) -> dict[str, Any]:
        """The loop keys that reproduce the filter: ``fs_hz``, ``discretization``, ``compensator``."""
        return {"fs_hz": self.fs_hz, "discretization": {"method": "tustin"}, "compensator": [self.block]}


def _pick(mod: FotonModule, sections: Sequence[int] | None) -> list[int]:
    if sections is None:
        idx = sorted(mod.sections)
    else:
        bad = [s for s in sections if not isinstance(s, (int, np.integer)) or not 1 <= s <= 10]
        if bad:
            raise ExportError(f"sections {bad}: expected filter module numbers 1-10 (FM1 ... FM10)")
        idx = [int(s) - 1 for s in sections]
    missing = [i + 1 for i in idx if i not in mod.sections]
    if missing or not idx:
        have = [i + 1 for i in sorted(mod.sections)]
        raise ExportError(f"foton module {mod.name}: no FM{missing or ''} (it has FM{have})")
    return idx


def import_foton(path: str | Path, module: str, *, sections: Sequence[int] | None = None) -> ImportedFilter:
    """Read one module of a foton file as a compensator.

    Parameters
    ----------
    path : path
        The foton file.
    module : str
        Module name (``ETMX_TM_OPLEV_TILT_PIT``).
    sections : sequence of int, optional
        Filter modules to cascade, 1-based (FM1 = 1); default every non-empty one (engage
        exactly the ones that run).

    Returns
    -------
    ImportedFilter

    Raises
    ------
    ExportError
        Unreadable file, unknown module or section, a filter with no continuous equivalent.
    """
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise ExportError(f"{p}: cannot read ({exc.strerror})") from None
    ff = parse_foton(text, str(p))
    mod = ff[module]
    idx = _pick(mod, sections)
    dc = mod.controller(idx)
    cont = inverse_tustin(dc)
    block = compensator_block(cont)
    z = block_zpk("zpk", {k: v for k, v in block.items() if k != "type"})
    f = np.geomspace(dc.fs_hz * 1e-6, 0.45 * dc.fs_hz, 400)
    h = dc.response(f)
    back = discretize(z, dc.fs_hz, "tustin").response(f)
    ok = np.abs(h) > 1e-9 * np.max(np.abs(h))  # deep notches carry no relative information
    err = float(np.max(np.abs(back[ok] / h[ok] - 1.0)))
    return ImportedFilter(str(p), module, dc.fs_hz, tuple(i + 1 for i in idx),
                          tuple(mod.sections[i].name for i in idx), dc, cont, block, err)
