"""Closed-loop stability of a stage whose axes are coupled by matrices (generalised Nyquist).

A loop of a coupled stage is analysed broken at its own channel with the other axes' loops closed,
``L_k = 1/((I + L)^-1)_kk - 1``.  Its Nyquist count needs the open-loop unstable poles of ``L_k``,
which include the unstable closed-loop poles of the *other* axes' loops with axis ``k`` open:
they are not counted block by block, so the per-loop count alone can call a loop stable while
the stage (one closed-loop system for all axes) has an unstable pole.  The stage verdict is the
multivariable Nyquist criterion on ``det(I + L(f))`` over the loop grid::

    Z = P - N,   P = sum over axes of the open-loop unstable poles of each axis's blocks,
                 N = ccw encirclements of 0 by det(I + L) along the Nyquist contour,

with the contour indented around the ``sum`` of the axes' integrators (``det L`` falls like their
product).  Every loop of the stage is then reported stable only when both its own verdict and the
stage's say so, except that where the loop's own count lacks ``P`` (open-loop unstable blocks in a
coupled stage) a stage count that is a proof decides alone (:func:`apply_stage_verdict`); the
raw-data view gets the same count on the stage's
merged measurement grid.  A test compares this with the eigenvalues of the
lifted multirate model of the shipped AOCS stage (``tests/multirate_oracle.py``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from nestdesign.analysis.margins import Margins
from nestdesign.analysis.open_loop_poles import integrators, open_loop_unstable_poles
from nestdesign.analysis.stability_verdict import _grid_count

__all__ = ["StageVerdict", "stage_verdict", "apply_stage_verdict"]


@dataclass(frozen=True)
class StageVerdict:
    """Outcome of :func:`stage_verdict`.

    Attributes
    ----------
    stage : str
        Loop name shared by the axes (e.g. ``aocs``).
    stable : bool
        ``Z == 0`` and the count reliable and ``P`` known.
    unstable_poles : int or None
        ``Z = P - N`` (None when ``P`` is unknown).
    open_loop_rhp_poles : int or None
        ``P``.
    encirclements : int
        ``N``.
    detail : str
        One line: what the count found, or why it is not a proof.
    proof : bool
        ``P`` known and the count reliable: the verdict holds either way.
    """

    stage: str
    stable: bool
    unstable_poles: int | None
    open_loop_rhp_poles: int | None
    encirclements: int
    detail: str
    proof: bool = False


def stage_verdict(system: Any, stage: str, f_hz: NDArray, *, view: str, inner: Any,
                  source: str = "model") -> StageVerdict:
    """Generalised Nyquist verdict of a coupled ``stage`` on the grid ``f_hz``.

    Parameters
    ----------
    system : NestedSystem
    stage : str
        A stage whose chains hold non-diagonal matrices (every axis has the loop).
    f_hz : ndarray
        Increasing grid covering the stage's loops (their verification grids merged).
    view : {"sampled", "continuous"}
    inner : callable
        Inner-loop closed-loop unstable counter (:func:`~nestdesign.analysis.core._inner_counter`).
    source : {"model", "raw"}
        Plant data of the open-loop matrix (and of the pole count).
    """
    names = [f"{a}.{stage}" for a in system.axis_names]
    discrete = view == "sampled" and system.spec.loop(names[0]).fs_hz is not None
    P: int | None = 0
    unknown: list[str] = []
    for ln in names:
        c = open_loop_unstable_poles(system, ln, view=view, source=source, inner=inner, per_axis=True)
        if c.count is None:
            unknown.extend(f"{ln} {u}" for u in c.unknown)
        else:
            P += c.count
    if unknown:
        P = None
    n_int = sum(integrators(system, ln) for ln in names)
    Lm = system.stage_matrix(stage, f_hz, view=view, source=source)
    n = Lm.shape[1]
    d = np.linalg.det(np.eye(n)[None] + Lm)
    n_ccw, unreliable = _grid_count(np.asarray(f_hz, float), d - 1.0, n_int, discrete)
    if P is None:
        return StageVerdict(stage, False, None, None, n_ccw,
                            f"coupled stage {stage}: open-loop unstable poles unknown ({'; '.join(unknown)}): "
                            "the stage's stability is not established")
    Z = P - n_ccw
    text = f"coupled stage {stage}: det(I + L) Nyquist count P = {P}, {n_ccw} ccw encirclements, Z = {Z}"
    if Z < 0:
        unreliable.append("Z < 0 is impossible: the encirclement count is wrong")
    if unreliable:
        return StageVerdict(stage, False, Z, P, n_ccw, text + ": not a proof (" + "; ".join(unreliable) + ")")
    return StageVerdict(stage, Z == 0, Z, P, n_ccw, text, proof=True)


def apply_stage_verdict(m: Margins, sv: StageVerdict) -> Margins:
    """The loop's margins with the stage verdict folded in.

    Stable only if both say so -- except when the loop's own count has no ``P`` (a coupled stage
    with open-loop unstable blocks: the other axes' closed loops enter ``L_k``) and the stage's
    count is a proof either way (``P`` known, reliable): then the stage's count decides.
    """
    if not m.open_loop_poles_known and sv.proof:
        return replace(m, stable=sv.stable, stability_method="stage det(I + L)",
                       stability_detail=(f"{sv.detail}: decides (the loop's own count lacks P in a coupled "
                                         "stage)" + ("" if sv.stable else "; reporting unstable")))
    if sv.stable and m.stable:
        return m
    if not sv.stable and not m.stable:
        detail = m.stability_detail or sv.detail
        return replace(m, stability_detail=detail if sv.detail in detail else f"{detail}; {sv.detail}")
    if not sv.stable:
        detail = f"{sv.detail}: the loop's own count says stable; reporting unstable"
    else:
        detail = f"stability verdicts disagree: the loop's own count says unstable, {sv.detail}; reporting unstable"
    return replace(m, stable=False, stability_method=f"{m.stability_method} + stage",
                   stability_detail=(m.stability_detail + "; " if m.stability_detail else "") + detail)
