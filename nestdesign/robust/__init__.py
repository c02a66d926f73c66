"""Robustness: plant draws from what the measurements do not pin down, Monte-Carlo analysis and
simulation of every draw, robust tuning over scenarios, on dask.distributed (or a process pool).

Public entry points: :func:`montecarlo` (run N draws, return a :class:`MonteCarloResult`),
:func:`build_uncertainty` (the spec's uncertain plants and matrices), :func:`robust_tune`.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_EXPORTS = {
    "build_uncertainty": "nestdesign.robust.uncertainty",
    "Uncertainty": "nestdesign.robust.uncertainty",
    "PlantSet": "nestdesign.robust.uncertainty",
    "montecarlo": "nestdesign.robust.montecarlo",
    "MonteCarloResult": "nestdesign.robust.montecarlo",
    "robust_tune": "nestdesign.robust.tuning",
}

__all__ = sorted(_EXPORTS)

if TYPE_CHECKING:
    from nestdesign.robust.montecarlo import MonteCarloResult, montecarlo
    from nestdesign.robust.tuning import robust_tune
    from nestdesign.robust.uncertainty import PlantSet, Uncertainty, build_uncertainty


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'nestdesign.robust' has no attribute {name!r}")
