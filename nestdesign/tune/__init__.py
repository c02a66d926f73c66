"""Tuner: optimise nested compensators against UGF, margin, sensitivity and pointing goals.

``tune(spec)`` compiles the spec (:mod:`.problem`), solves it with the casadi/IPOPT backend
(:mod:`.casadi_backend`) or the data-driven convex backend on raw FRD (:mod:`.cvxpy_backend`),
re-checks every candidate with :mod:`nestdesign.analysis` (:mod:`.verify`) and returns a
:class:`TuningResult` (:mod:`.result`); :mod:`.output` writes ``design.json`` and ``tuned.yaml``.
"""

from __future__ import annotations

from .core import tune
from .result import Diagnosis, GoalResult, StartRecord, TuningResult

__all__ = ["tune", "TuningResult", "GoalResult", "StartRecord", "Diagnosis"]

from .._callable import make_module_callable as _make_callable  # noqa: E402

_make_callable(__name__, tune)

