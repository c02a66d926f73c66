"""Both ways between nestdesign and python-control / scipy.

Into nestdesign: :meth:`nestdesign.lti.zpk.Zpk.from_control`,
:meth:`nestdesign.plant.PlantModel.from_control` (``delay_s`` carried beside the rational part),
:meth:`nestdesign.lti.discrete.DiscreteController.from_control` and :func:`compensator_block`
(a ``zpk`` compensator block for a spec, from a python-control system or a Zpk).

Out of nestdesign: ``PlantModel.to_control(delay="pade"|"drop"|"error")``,
``Zpk.to_control()``, ``DiscreteController.to_scipy()`` (``(sos, fs_hz)``) and
``DiscreteController.to_control()`` (``ct.tf`` with ``dt``); :func:`controllers` gives the
discrete controllers of a design (``design.json``) by loop.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import numpy as np

from nestdesign.errors import SpecError
from nestdesign.export.coefficient_set import coefficients_from_design
from nestdesign.export.design import Design
from nestdesign.lti.discrete import DiscreteController
from nestdesign.lti.zpk import Zpk, pair_conjugates
from nestdesign.spec.params import LIMITS
from nestdesign.units import TWO_PI

__all__ = ["compensator_block", "controllers"]


def _roots_hz(roots: Any, what: str) -> list[Any]:
    out: list[Any] = []
    for r in pair_conjugates(np.asarray(roots, complex)):
        if r.imag < 0:
            continue
        if r.imag == 0:
            if r.real == 0:
                out.append(0.0)
            else:
                out.append(float(-r.real / TWO_PI))  # a real root at s = -2 pi f
            continue
        w = abs(r)
        q_max = LIMITS["q"][1]
        if r.real > 1e-9 * w:  # beyond rounding of a root on the imaginary axis
            raise SpecError(f"compensator_block: {what} {r} rad/s is a complex pair in the right "
                            "half-plane, which a {f_hz, q} entry cannot hold")
        # a pair on the imaginary axis (an ideal notch zero) takes the largest Q a spec accepts
        q = q_max if -2.0 * r.real * q_max <= w else w / (-2.0 * r.real)  # (real <= 0 here)
        out.append({"f_hz": float(w / TWO_PI), "q": float(q)})
    return out


def compensator_block(system: Any) -> dict[str, Any]:
    """A ``zpk`` compensator block (spec YAML form) equal to ``system``.

    Parameters
    ----------
    system : Zpk or python-control LTI (continuous, SISO)
        Its delay must be 0 (the loop's computation delay is a loop key, not a block).

    Returns
    -------
    dict
        ``{"type": "zpk", "zeros_hz": [...], "poles_hz": [...], "k": k}``: real roots as numbers
        ``f`` (root at ``s = -2 pi f``), complex pairs as ``{f_hz, q}``; ``k`` of the
        ``k prod(s - z) / prod(s - p)`` form (rad/s roots), as the block defines it.  A complex
        pair with Q above the spec's limit (1e6, e.g. a zero on the imaginary axis) is written
        with Q = 1e6.
    """
    if isinstance(system, Zpk):
        z = system
    else:
        try:
            z = Zpk.from_control(system)
        except ValueError as exc:
            raise SpecError(str(exc)) from None
    if z.delay_s:
        raise SpecError(f"compensator_block: delay_s = {z.delay_s} s; a compensator block has no delay")
    return {"type": "zpk", "zeros_hz": _roots_hz(z.zeros, "zero"), "poles_hz": _roots_hz(z.poles, "pole"),
            "k": float(z.k)}


def controllers(design: Design | Mapping | str | Path, *, method: str | None = None
                ) -> dict[str, DiscreteController]:
    """The discrete controller of every sampled loop of a design.

    Parameters
    ----------
    design : Design, dict or path
        The design (``design.json``).
    method : str, optional
        Discretisation method for every loop, as in :func:`nestdesign.export.write_coefficients`.

    Returns
    -------
    dict of str to DiscreteController
    """
    return dict(coefficients_from_design(design, method=method).loops)
