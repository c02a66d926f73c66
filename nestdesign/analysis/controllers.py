"""The controllers of a spec's loops at given parameter values: zpk, prewarp, discretisation.

The controller side of :class:`~nestdesign.analysis.loops.NestedSystem` (which owns one and
delegates to it): the continuous compensator ``C(s)`` built from the compensator registry, the
Tustin prewarp frequency, the discrete controller ``C_d(z)`` run at ``fs_hz``, and the controller's
response in the ``continuous`` and ``sampled`` views, hold and computation delay included.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from nestdesign.analysis.params import block_labels, loop_key, param_key, param_value
from nestdesign.errors import AnalysisError, error_context
from nestdesign.lti.c2d import discretize
from nestdesign.lti.discrete import DiscreteController
from nestdesign.lti.hold import hold_and_delay
from nestdesign.lti.zpk import Zpk
from nestdesign.spec.compensators import block_zpk
from nestdesign.spec.schema import Spec

__all__ = ["LoopControllers"]


class LoopControllers:
    """Compensators of every loop of a spec at fixed parameter values (cached per loop).

    Parameters
    ----------
    spec : Spec
        The validated spec.
    params : mapping
        Compensator parameter values by dotted key (``h.dws.gain.k``), overriding the spec's
        start values; checked by the owner (:class:`~nestdesign.analysis.loops.NestedSystem`).
    crossover_hz : callable
        ``crossover_hz(lname) -> float | None``: the continuous loop's gain crossover, the prewarp
        frequency of a ``tustin_prewarp`` loop that has neither ``prewarp_hz`` nor a UGF goal
        below Nyquist (it needs the plant, which the owner has).
    """

    def __init__(self, spec: Spec, params: Mapping[str, float], crossover_hz: Callable[[str], float | None]):
        self.spec = spec
        self.params = params
        self._crossover_hz = crossover_hz
        self._comp: dict[str, Zpk] = {}
        self._dcomp: dict[str, DiscreteController] = {}
        self._prewarp: dict[str, float | None] = {}

    def compensator_values(self, lname: str) -> list[tuple[str, str, dict[str, Any]]]:
        """(label, type, values) of each block of a loop's compensator with current parameters."""
        loop = self.spec.loop(lname)
        out = []
        for label, b in zip(block_labels(loop.compensator), loop.compensator, strict=True):
            vals = {}
            for pname, v in b.params.items():
                key = param_key(lname, label, pname)
                vals[pname] = self.params.get(key, param_value(v))
            out.append((label, b.type, vals))
        return out

    def compensator(self, lname: str) -> Zpk:
        """Continuous compensator of a loop as zpk (rad/s); cached (parameters are fixed)."""
        if lname not in self._comp:
            z = Zpk([], [], 1.0)
            for i, (_, btype, vals) in enumerate(self.compensator_values(lname)):
                with error_context(self.spec.source_path, f"{loop_key(lname)}.compensator.{i}"):
                    z = z * block_zpk(btype, vals)
            self._comp[lname] = z
        return self._comp[lname]

    def ugf_goal_centre_hz(self, lname: str) -> float | None:
        """Geometric centre of a loop's UGF goal (its target), or None."""
        ugf = self.spec.loop(lname).goals.ugf_hz
        if ugf is None:
            return None
        lo, hi = ugf.bounds()
        return float(np.sqrt(lo * hi)) if np.isfinite(hi) and lo > 0 else (lo or None)

    def prewarp_hz(self, lname: str) -> float | None:
        """Tustin prewarp frequency of a loop's controller.

        The spec's ``discretization.prewarp_hz`` when given; otherwise the centre of the loop's
        UGF goal (geometric centre of a range, or the target), which does not depend on the
        compensator parameters, so the tuner optimises exactly the discrete controller that
        verification and export use; a loop without a UGF goal prewarps at the crossover of its
        continuous view (None when it has none below Nyquist).
        """
        loop = self.spec.loop(lname)
        if loop.discretization.prewarp_hz:
            return loop.discretization.prewarp_hz
        goal = self.ugf_goal_centre_hz(lname)
        if goal is not None and (loop.fs_hz is None or goal < 0.5 * loop.fs_hz):
            return goal
        if lname not in self._prewarp:
            self._prewarp[lname] = self._crossover_hz(lname)
        return self._prewarp[lname]

    def discretization(self, lname: str) -> tuple[str, float | None]:
        """The method and prewarp frequency the loop's controller is discretised with.

        The spec's ``discretization.method``, except that ``tustin_prewarp`` without a prewarp
        frequency (:meth:`prewarp_hz` is None) is plain ``tustin``; the prewarp frequency is
        None for every other method.
        """
        method = self.spec.loop(lname).discretization.method
        if method != "tustin_prewarp":
            return method, None
        pw = self.prewarp_hz(lname)
        return ("tustin", None) if pw is None else (method, pw)

    def use_discrete_compensator(self, lname: str, controller: DiscreteController) -> None:
        """Use ``controller`` as loop ``lname``'s discrete compensator instead of the spec's
        discretisation (e.g. coefficients exported with another method, to verify them).

        Call it before the loop is analysed: stability verdicts already computed on the system are
        memoised and would not see the new controller.

        Parameters
        ----------
        lname : str
            Dotted loop name.
        controller : DiscreteController
            Its rate must be the loop's ``fs_hz``.
        """
        loop = self.spec.loop(lname)
        if loop.fs_hz is None or controller.fs_hz != loop.fs_hz:
            raise AnalysisError(f"{self.spec.source_path or 'spec'}: {loop_key(lname)}: a controller at "
                                f"{controller.fs_hz} Hz given for a loop at fs_hz = {loop.fs_hz}")
        self._dcomp[lname] = controller

    def discrete_compensator(self, lname: str) -> DiscreteController:
        """The loop's compensator discretised at its ``fs_hz``; cached."""
        if lname not in self._dcomp:
            loop = self.spec.loop(lname)
            if loop.fs_hz is None:
                raise AnalysisError(f"{self.spec.source_path or 'spec'}: {loop_key(lname)}: loop {lname} has no "
                                    "fs_hz: it has no discrete controller")
            method, pw = self.discretization(lname)
            c = self.compensator(lname)
            with error_context(self.spec.source_path, f"{loop_key(lname)}.discretization"):
                self._dcomp[lname] = discretize(c, loop.fs_hz, method, prewarp_hz=pw)
        return self._dcomp[lname]

    def controller_response(self, lname: str, f_hz: NDArray, view: str = "sampled") -> NDArray:
        """Controller response incl. hold and computation delay, in the given view."""
        loop = self.spec.loop(lname)
        f = np.asarray(f_hz, dtype=float)
        if view == "sampled" and loop.fs_hz is not None:
            c = self.discrete_compensator(lname).response(f)
        else:
            c = self.compensator(lname).response(f)
        return c * hold_and_delay(f, loop.fs_hz, loop.computation_delay_samples, loop.hold)
