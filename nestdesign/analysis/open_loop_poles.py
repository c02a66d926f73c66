"""Open-loop pole bookkeeping of a spec's loops, for the Nyquist criterion and exact poles.

For a loop ``axis.loop`` of a :class:`~nestdesign.analysis.loops.NestedSystem`:

* :func:`open_loop_unstable_poles` counts the open-loop poles in the RHP (outside the unit circle
  for the discrete controller of a sampled view), block by block: compensator (continuous roots,
  or the discrete controller's z-poles in the sampled view), fitted models, ``zpk`` and analytic
  blocks, and the **closed-loop** unstable poles of inner loops entering through ``closed_loop``
  blocks (by the plant-block registry's role: ``lti`` blocks through their ``rational`` zpk, holds
  and decimators without one add none, nor do matrices).  A ``data`` block (raw FRD) has no pole
  count: the result is then ``None`` with the block named.
* :func:`rational_plant` / :func:`rational_open_loop` give the chain as one zpk + delay when every
  block is rational; :func:`sampled_loop_model` the exact sampled-loop model (discrete controller,
  ZOH, fractional computation delay, continuous plant) whose closed-loop z-poles back up the
  Nyquist count of a sampled loop.
* :func:`integrators` counts the net open-loop poles at ``s = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from nestdesign.lti.sampled_poles import UNIT_CIRCLE_TOL, SampledLoopModel
from nestdesign.lti.zpk import Zpk

__all__ = [
    "PoleCount",
    "open_loop_unstable_poles",
    "rational_plant",
    "rational_open_loop",
    "sampled_loop_model",
    "integrators",
]

InnerCount = Callable[[str, str, str], "int | None"]


@dataclass(frozen=True)
class PoleCount:
    """Open-loop unstable poles of a loop and where they come from.

    Attributes
    ----------
    count : int or None
        Total, or None when some block's count is unknown.
    sources : tuple of (str, int)
        ``(block, n)`` for every block contributing ``n > 0``.
    unknown : tuple of str
        Blocks whose count could not be established (raw FRD, coupled stages).
    """

    count: int | None
    sources: tuple[tuple[str, int], ...]
    unknown: tuple[str, ...]

    def describe(self) -> str:
        """One line for warnings and reports."""
        if self.count is None:
            return f"open-loop unstable poles unknown ({', '.join(self.unknown)})"
        if not self.sources:
            return "no open-loop unstable poles"
        return f"{self.count} open-loop unstable pole(s): " + ", ".join(f"{b} {n}" for b, n in self.sources)


def _rhp(z: Zpk) -> int:
    return int(np.sum(np.real(z.poles) > 0))


def _block_rational(system: Any, b: Any) -> Zpk | None:
    """An ``lti`` plant block as zpk + delay from its registry entry (None when not rational)."""
    return b.block_type.rational(b, system) if b.role == "lti" else None


def open_loop_unstable_poles(system: Any, lname: str, *, view: str, source: str = "model",
                             inner: InnerCount | None = None, per_axis: bool = False) -> PoleCount:
    """Count the open-loop unstable poles of ``lname`` in a view (see the module docstring).

    Parameters
    ----------
    system : NestedSystem
    lname : str
        Dotted loop name.
    view : {"sampled", "continuous"}
        The sampled view counts the discrete controller's poles outside the unit circle.
    source : {"model", "raw"}
        In the raw view a measurement-only block has no count; a model block stands for its
        measurement (the model was fitted to it).
    inner : callable, optional
        ``inner(inner_loop_name, view, source) -> int | None``: closed-loop unstable poles of an
        inner loop; without it a ``closed_loop`` block counts as unknown.
    per_axis : bool
        Count this axis's blocks only, also in a coupled stage (for the stage's generalised Nyquist
        count, :mod:`nestdesign.analysis.stage_stability`); otherwise a coupled stage with unstable
        blocks has an unknown per-loop count.
    """
    loop = system.spec.loop(lname)
    axis = lname.partition(".")[0]
    sources: list[tuple[str, int]] = []
    unknown: list[str] = []
    if view == "sampled" and loop.fs_hz is not None:
        pz = np.asarray(system.discrete_compensator(lname).poles_z)
        n_c = int(np.sum(np.abs(pz) > 1.0 + UNIT_CIRCLE_TOL))
    else:
        n_c = _rhp(system.compensator(lname))
    if n_c:
        sources.append(("compensator", n_c))
    for i, b in enumerate(loop.plant):
        label = f"plant.{i} ({b.type})"
        if b.role == "matrix":
            continue
        if b.role == "data":
            unknown.append(f"{label}: measured data {getattr(b, 'path', '?')}")
            continue
        if b.role == "inner_loop":
            name = f"{axis}.{b.loop}"
            n = None if inner is None else inner(name, view, source)
            if n is None:
                unknown.append(f"{label}: inner loop {name}")
            elif n:
                sources.append((f"{label}: inner loop {name} closed", n))
            continue
        z = _block_rational(system, b)  # None: a hold or decimator (finite memory, no poles)
        n = _rhp(z) if z is not None else 0
        if n:
            sources.append((label, n))
    if not per_axis and system._stage_is_coupled(lname.partition(".")[2]) and sources:
        unknown.append("coupled stage: the other axes' loops change the count")
    count = None if unknown else sum(n for _, n in sources)
    return PoleCount(count, tuple(sources), tuple(unknown))


def rational_plant(system: Any, lname: str) -> Zpk | None:
    """The plant chain as one zpk + delay (matrices as their own-axis gain), or None.

    None when a block is not rational (measurement, closed loop, decimator, zoh) or the stage is
    coupled by non-diagonal matrices.
    """
    loop = system.spec.loop(lname)
    if system._stage_is_coupled(lname.partition(".")[2]):
        return None
    z = Zpk([], [], 1.0)
    for b in loop.plant:
        if b.role == "matrix":
            continue  # merged below
        bz = _block_rational(system, b)
        if bz is None:
            return None
        z = z * bz
    i = system.axis_names.index(lname.partition(".")[0])
    for M in system._merged_matrices(lname):
        z = z * Zpk([], [], M[i, i])
    return z


def rational_open_loop(system: Any, lname: str) -> Zpk | None:
    """The continuous open loop as one zpk + delay when every plant block is rational (else None).

    For a sampled loop this is the continuous design model with the hold replaced by its mean
    delay ``T/2``: an approximation (use :func:`sampled_loop_model` for exact poles).
    """
    plant = rational_plant(system, lname)
    if plant is None:
        return None
    loop = system.spec.loop(lname)
    z = system.compensator(lname) * plant
    if loop.fs_hz is not None:
        hold_s = 0.5 / loop.fs_hz if loop.hold == "zoh" else 0.0
        z = z * Zpk([], [], 1.0, loop.computation_delay_samples / loop.fs_hz + hold_s)
    return z


def sampled_loop_model(system: Any, lname: str) -> SampledLoopModel | None:
    """Exact model of a sampled loop with a rational, proper plant and a ZOH (else None)."""
    loop = system.spec.loop(lname)
    if loop.fs_hz is None or loop.hold != "zoh":
        return None
    plant = rational_plant(system, lname)
    if plant is None or plant.zeros.size > plant.poles.size:
        return None
    return SampledLoopModel.from_controller(plant, system.discrete_compensator(lname),
                                            loop.computation_delay_samples)


def _origin_excess(z: Zpk) -> int:
    return int(np.sum(np.abs(z.poles) == 0) - np.sum(np.abs(z.zeros) == 0))


def integrators(system: Any, lname: str) -> int:
    """Net number of open-loop poles at s = 0 (compensator and rational plant blocks)."""
    n = _origin_excess(system.compensator(lname))
    for b in system.spec.loop(lname).plant:
        z = _block_rational(system, b)
        if z is not None:
            n += _origin_excess(z)
    return max(n, 0)
