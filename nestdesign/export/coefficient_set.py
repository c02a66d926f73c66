"""The discrete controllers of a design: one :class:`~nestdesign.lti.discrete.DiscreteController`
per sampled loop, with the loop facts that travel with them (UGF, computation delay) and the
provenance every coefficient file carries."""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from numpy.typing import ArrayLike

from nestdesign._version import __version__
from nestdesign.errors import ExportError
from nestdesign.export.design import Design, load_design
from nestdesign.lti.c2d import METHODS, discretize
from nestdesign.lti.discrete import DiscreteController
from nestdesign.lti.zpk import Zpk
from nestdesign.provenance import now_utc

__all__ = ["CoefficientSet", "coefficients_from_design", "module_name", "LoopCoefficients"]

#: method used when neither the caller nor the design names one
DEFAULT_METHOD = "tustin_prewarp"


@dataclass(frozen=True)
class CoefficientSet:
    """All sampled loops of a design (the content of ``coefficients.json``).

    Attributes
    ----------
    loops : dict of str to DiscreteController
        Loop -> discrete controller (``continuous`` set to the design it came from).
    provenance : dict
    ugf_hz, computation_delay_samples : dict of str to float or None
        Carried from the design (the delay is *not* in the controllers).
    """

    loops: dict[str, DiscreteController]
    provenance: dict[str, Any]
    ugf_hz: dict[str, float | None] = field(default_factory=dict)
    computation_delay_samples: dict[str, float | None] = field(default_factory=dict)

    def identifiers(self) -> dict[str, str]:
        """Loop -> C / foton identifier (``h.dws`` -> ``H_DWS``); clashes are an error."""
        ids = {name: module_name(name) for name in self.loops}
        if len(set(ids.values())) != len(ids):
            raise ExportError(f"loop names map to clashing identifiers: {ids}")
        return ids


def module_name(loop: str) -> str:
    """Identifier for C / foton: ``h.dws`` -> ``H_DWS``."""
    ident = re.sub(r"[^0-9A-Za-z]+", "_", loop).strip("_").upper()
    if not ident or ident[0].isdigit():
        ident = "L_" + ident
    return ident


def LoopCoefficients(name: str, fs_hz: float, method: str, prewarp_hz: float | None,  # noqa: N802
                     sos: ArrayLike, continuous: Zpk | None = None, *_: Any) -> DiscreteController:
    """Deprecated: the export's loop type is :class:`DiscreteController` (``from_sos``).

    Parameters
    ----------
    name : str
        Loop name.
    fs_hz : float
        Controller rate in Hz.
    method : str
        Discretisation method.
    prewarp_hz : float or None
        Tustin prewarp frequency in Hz.
    sos : array_like, shape (n, 6)
        Second-order sections.
    continuous : Zpk, optional
        The continuous design.

    Returns
    -------
    DiscreteController
    """
    warnings.warn("LoopCoefficients is deprecated; use DiscreteController.from_sos(sos, fs_hz, "
                  "method=..., continuous=..., name=...)", DeprecationWarning, stacklevel=2)
    return DiscreteController.from_sos(sos, fs_hz, method=method, prewarp_hz=prewarp_hz,
                                       continuous=continuous, name=name)


def _discretise_loop(d: Design, name: str, method: str | None, options: Mapping[str, Any]
                     ) -> DiscreteController:
    c = d.compensators[name]
    where = f"{d.source}: compensators.{name}"
    m = method or c.method or DEFAULT_METHOD
    if m not in METHODS:
        raise ExportError(f"{where}: method {m!r}: expected one of {METHODS}")
    pw = c.prewarp_hz if c.prewarp_hz is not None else c.ugf_hz
    if m in ("tustin_prewarp", "lsq") and pw is None:
        raise ExportError(f"{where}.ugf_hz: missing (needed to prewarp at the UGF)")
    kw: dict[str, Any] = {"prewarp_hz": pw} if m in ("tustin_prewarp", "lsq") else {}
    if m == "lsq":
        kw.update(options)
    try:
        dc = discretize(c.zpk, c.fs_hz, m, **kw)
    except ExportError as exc:
        raise ExportError(f"{where}: {exc}") from None
    return DiscreteController(dc.zeros_z, dc.poles_z, dc.k, dc.fs_hz, method=dc.method,
                              prewarp_hz=dc.prewarp_hz, sos=dc.sos, continuous=c.zpk, name=name)


def coefficients_from_design(
    design: Design | Mapping | str | Path, *, method: str | None = None,
    lsq_options: Mapping[str, Any] | None = None,
) -> CoefficientSet:
    """Discretise every compensator of a design at its own ``fs_hz``.

    ``method`` overrides every loop's; by default each compensator's own ``method`` key is used,
    else ``"tustin_prewarp"``.  The prewarp frequency is the compensator's ``prewarp_hz`` when
    given (the tuner records what it analysed), else the loop's ``ugf_hz``.  ``lsq_options`` go
    to :func:`~nestdesign.lti.c2d.discretize` for ``method="lsq"`` (``f_max_fraction``,
    ``weight_band``; the crossover weight is centred on the loop's ``ugf_hz``).  Compensators
    with ``fs_hz: null`` (continuous loops) have no coefficients and are skipped.
    """
    d = load_design(design)
    loops: dict[str, DiscreteController] = {}
    opts = dict(lsq_options or {})
    for name, c in d.sampled().items():
        loop_opts = opts
        if method == "lsq" or (method is None and c.method == "lsq"):
            loop_opts = {"ugf_hz": c.ugf_hz, **opts}
        loops[name] = _discretise_loop(d, name, method, loop_opts)
    if not loops:
        raise ExportError(f"{d.source}: compensators: no sampled loop (every fs_hz is null)")
    design_prov = dict(d.provenance)
    prov = {
        "design": design_prov,
        "design_source": d.source,
        "design_sha256": d.digest(),
        "nestdesign_version": __version__,
        "date": now_utc(),
        "seed": design_prov.get("seed"),
        "continuous_loops_skipped": [n for n in d.compensators if n not in loops],
    }
    return CoefficientSet(
        loops, prov,
        {n: d.compensators[n].ugf_hz for n in loops},
        {n: d.compensators[n].computation_delay_samples for n in loops},
    )

