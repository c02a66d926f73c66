"""The open loop given to :func:`nestdesign.analysis.margins.compute_margins`, in any of the forms
a user has at hand: arrays ``(f_hz, L)``, a python-control ``FrequencyResponseData`` (FRD), or a
python-control ``TransferFunction`` / ``StateSpace`` (continuous or discrete).

An LTI system is sampled on an analysis grid (:func:`nestdesign.lti.grid.loop_grid`, clustered at
its root frequencies, from 1/100 of the lowest to 100x the highest root frequency, or to Nyquist
for a discrete system), its response function refines the grid, its rational form (zeros, poles,
gain; whole-sample delays of a discrete system) gives the closed-loop-pole verdict, and its poles
at ``s = 0`` (``z = 1``) and in the right half-plane (outside the unit circle) set
``integrators`` and ``open_loop_rhp_poles`` unless they are given.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike

from nestdesign.errors import AnalysisError
from nestdesign.lti.discrete import DiscreteController
from nestdesign.lti.grid import loop_grid
from nestdesign.lti.zpk import Zpk
from nestdesign.units import TWO_PI

__all__ = ["OpenLoopInput", "open_loop_input"]


@dataclass(frozen=True)
class OpenLoopInput:
    """Arrays and model facts for ``compute_margins`` (``None`` where the caller's value stands)."""

    f_hz: Any
    L: Any
    L_func: Callable | None = None
    rational: Any = None
    discrete_fs_hz: float | None = None
    integrators: int | None = None
    open_loop_rhp_poles: int | None = None


def _is_frd(obj: Any) -> bool:
    return hasattr(obj, "fresp") and hasattr(obj, "omega")


def _is_lti(obj: Any) -> bool:
    return hasattr(obj, "poles") and hasattr(obj, "zeros") and hasattr(obj, "dt") and callable(obj)


def open_loop_input(f_hz: ArrayLike | Any, L: ArrayLike | None) -> OpenLoopInput:
    """Coerce the first two arguments of ``compute_margins``.

    Parameters
    ----------
    f_hz : array_like, FRD or LTI
        Frequencies (with ``L``), or a python-control object (then ``L`` must be ``None``).
    L : array_like or None
    """
    if _is_frd(f_hz) or _is_lti(f_hz):
        if L is not None:
            raise AnalysisError("compute_margins: give a python-control system alone, without L")
    elif L is None:
        raise AnalysisError("compute_margins: expected (f_hz, L) arrays, a python-control FRD or a "
                            "python-control TransferFunction/StateSpace")
    else:
        return OpenLoopInput(f_hz, L)
    sys = f_hz
    if getattr(sys, "ninputs", 1) != 1 or getattr(sys, "noutputs", 1) != 1:
        raise AnalysisError(f"compute_margins: expected a SISO loop, got {sys.noutputs}x{sys.ninputs}")
    if _is_frd(sys):
        om = np.asarray(sys.omega, float)
        h = np.asarray(sys.fresp, complex).reshape(-1)
        keep = om > 0
        dt = getattr(sys, "dt", 0) or 0
        fs = 1.0 / dt if dt and dt is not True else None
        return OpenLoopInput(om[keep] / TWO_PI, h[keep], discrete_fs_hz=fs)
    dt = sys.dt
    discrete = dt is not None and dt is not False and dt != 0
    try:
        if discrete:
            rat: Any = DiscreteController.from_control(sys)
            # integrators computed from polynomials land within rounding of z = 1: make them exact
            near = np.abs(rat.poles_z - 1.0) < 1e-8
            if np.any(near):
                p = rat.poles_z.copy()
                p[near] = 1.0
                rat = DiscreteController(rat.zeros_z, p, rat.k, rat.fs_hz, rat.delay_samples)
            fs = rat.fs_hz
            roots = np.concatenate([rat.zeros_z, rat.poles_z])
            roots = roots[(roots != 0) & (roots != 1)]
            w = np.abs(np.log(roots.astype(complex))) * fs if roots.size else np.zeros(0)
            n_int = int(np.sum(rat.poles_z == 1.0))
            n_rhp = int(np.sum(np.abs(rat.poles_z) > 1.0))
        else:
            rat = Zpk.from_control(sys)
            scale = float(np.max(np.abs(rat.poles))) if rat.poles.size else 1.0
            near = np.abs(rat.poles) < 1e-12 * max(scale, 1.0)
            if np.any(near & (rat.poles != 0)):
                p = rat.poles.copy()
                p[near] = 0.0
                rat = Zpk(rat.zeros, p, rat.k, rat.delay_s)
            fs = None
            roots = np.concatenate([rat.zeros, rat.poles])
            w = np.abs(roots[roots != 0])
            n_int = int(np.sum(rat.poles == 0))
            n_rhp = int(np.sum(rat.poles.real > 0))
    except ValueError as exc:
        raise AnalysisError(f"compute_margins: {exc}") from None
    feats = w[w > 0] / TWO_PI
    lo = float(feats.min()) / 100.0 if feats.size else 1e-3
    if fs is not None:
        lo = min(lo, fs * 1e-6)
        f = loop_grid(lo, None, nyquist_hz=fs / 2.0, features_hz=tuple(feats[feats < fs / 2]))
    else:
        hi = float(feats.max()) * 100.0 if feats.size else 1e3
        f = loop_grid(lo, hi, features_hz=tuple(feats))

    def L_func(ff: Any) -> Any:
        x = np.atleast_1d(np.asarray(ff, float))
        arg = np.exp(1j * TWO_PI * x / fs) if fs is not None else 1j * TWO_PI * x
        return np.asarray(sys(arg), complex).reshape(-1)

    return OpenLoopInput(f, L_func(f), L_func, rat, fs, n_int, n_rhp)
