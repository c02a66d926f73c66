"""Tuner: optimise nested compensators against UGF, margin, sensitivity and pointing goals.

``tune(spec)`` compiles the spec (:mod:`.problem`), solves it with the casadi/IPOPT backend
(:mod:`.casadi_backend`) or the data-driven convex backend on raw FRD (:mod:`.cvxpy_backend`),
re-checks every candidate with :mod:`nestdesign.analysis` (:mod:`.verify`) and returns a
:class:`TuningResult` (:mod:`.result`); :mod:`.output` writes ``design.json`` and ``tuned.yaml``.
"""

from __future__ import annotations

from nestdesign.tuning.core import tune
from nestdesign.tuning.result import Diagnosis, GoalResult, StartRecord, TuningResult

__all__ = ["tune", "TuningResult", "GoalResult", "StartRecord", "Diagnosis"]


