"""Exact closed-loop poles of a sampled loop: discrete controller, ZOH, fractional delay, plant.

The loop is ``u[k] = C_d(z) e[k]``, held by a zero-order hold, delayed by ``tau = (d + eps) T``
(``d`` whole samples, ``0 <= eps < 1``) and applied to a continuous rational plant ``P(s)``
sampled at ``t = k T``.  With ``P`` realised as a real modal cascade ``(A, B, C, D)``
(:func:`nestdesign.lti.plant_c2d.zoh_state_space`, no polynomial expanded), one sample period
gives exactly (the input changes at ``t = k T + eps T``)::

    x[k+1] = Phi x[k] + G2 w[k] + G1 q[k],   q[k+1] = w[k],   w[k] = u[k - d]
    y[k]   = C x[k] + D (q[k] if eps > 0 else w[k])

with ``Phi = e^{A T}``, ``G2 = int_0^{(1-eps) T} e^{A s} ds B``,
``G1 = e^{A (1-eps) T} int_0^{eps T} e^{A s} ds B`` (each from one block-matrix exponential).
The ``d`` whole samples are a shift register, the controller a cascade of first-order complex
sections; the closed loop ``e = -y`` is one state matrix whose eigenvalues are the poles.  Its
open-loop unstable poles are the plant's RHP poles (``|e^{p T}| > 1``) and the controller's poles
outside the unit circle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from nestdesign.errors import AnalysisError
from nestdesign.lti.plant_c2d import zoh_state_space
from nestdesign.lti.stability import _cascade_ss as complex_cascade_ss
from nestdesign.lti.zpk import Zpk

__all__ = ["SampledLoopModel", "zoh_fractional_ss", "UNIT_CIRCLE_TOL"]

#: a closed-loop pole with |z| >= 1 - UNIT_CIRCLE_TOL counts as unstable (marginal included)
UNIT_CIRCLE_TOL = 1e-10


def zoh_fractional_ss(plant: Zpk, fs_hz: float, delay_samples: float = 0.0):
    """Exact discrete state space of ``ZOH -> delay -> plant`` sampled at ``fs_hz``.

    The core (modal real cascade, fractional delay exact) is
    :func:`nestdesign.lti.plant_c2d.zoh_state_space`; the ``d`` whole samples are added here as
    a shift register in front of it, so the result maps ``u[k] -> y[k]`` with no separate delay.

    Parameters
    ----------
    plant : Zpk
        Proper continuous plant (rad/s); its own ``delay_s`` adds to ``delay_samples / fs_hz``.
    fs_hz : float
        Sample rate (Hz).
    delay_samples : float
        Extra delay in samples (e.g. a fractional computation delay), >= 0.

    Returns
    -------
    (Ad, Bd, Cd, Dd) : real ndarrays
    """
    fs = float(fs_hz)
    extra = float(delay_samples) / fs
    if not (math.isfinite(extra) and extra >= 0):
        raise AnalysisError(f"sampled loop delay = {delay_samples!r} samples: expected a finite value >= 0")
    Ad, Bd, Cd, Dd, d, _ = zoh_state_space(plant, fs, delay_s=extra)
    for _ in range(d):  # one sample of delay in front: a new state holds the previous input
        m = Ad.shape[0]
        Ad = np.block([[Ad, Bd], [np.zeros((1, m + 1))]])
        Bd = np.vstack([np.zeros((m, 1)), [[1.0]]])
        Cd = np.hstack([Cd, Dd])
        Dd = np.zeros((1, 1))
    return Ad, Bd, Cd, Dd


@dataclass(frozen=True)
class SampledLoopModel:
    """A sampled loop with a rational plant, for exact closed-loop poles.

    Attributes
    ----------
    plant : Zpk
        Continuous plant chain (rad/s, its delay included), proper.
    zeros_z, poles_z, k : controller roots and gain (``k prod(z - z_i) / prod(z - p_j)``).
    fs_hz : float
        Controller rate (Hz).
    delay_samples : float
        Computation delay (samples, may be fractional).
    """

    plant: Zpk
    zeros_z: NDArray[np.complex128]
    poles_z: NDArray[np.complex128]
    k: float
    fs_hz: float
    delay_samples: float = 0.0

    @classmethod
    def from_controller(cls, plant: Zpk, controller, delay_samples: float = 0.0) -> "SampledLoopModel":
        """From a plant and any object with ``zeros_z, poles_z, k, fs_hz``."""
        return cls(plant, np.asarray(controller.zeros_z, complex), np.asarray(controller.poles_z, complex),
                   float(controller.k), float(controller.fs_hz), float(delay_samples))

    def open_loop_unstable_poles(self) -> int:
        """Plant poles with ``Re p > 0`` plus controller poles with ``|z| > 1``."""
        n_p = int(np.sum(np.real(self.plant.poles) > 0))
        n_c = int(np.sum(np.abs(self.poles_z) > 1.0 + UNIT_CIRCLE_TOL))
        return n_p + n_c

    def closed_loop_poles(self) -> NDArray[np.complex128]:
        """z-plane poles of the unity negative-feedback loop, largest modulus first."""
        Ap, Bp, Cp, Dp = zoh_fractional_ss(self.plant, self.fs_hz, self.delay_samples)
        if np.size(self.zeros_z) > np.size(self.poles_z):
            raise AnalysisError(
                f"sampled loop: controller has {np.size(self.zeros_z)} zeros > "
                f"{np.size(self.poles_z)} poles (not causal)"
            )
        if np.size(self.poles_z):
            Ac, Bc, Cc, Dc = complex_cascade_ss(self.zeros_z, self.poles_z, self.k)
        else:
            Ac, Bc, Cc = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0))
            Dc = self.k + 0j
        Dc = complex(np.asarray(Dc).ravel()[0])
        # series C -> P:  e -> u = Cc xc + Dc e -> y = Cp xp + Dp u
        nc, npl = Ac.shape[0], Ap.shape[0]
        dp = float(Dp[0, 0])
        A = np.block([[Ac, np.zeros((nc, npl))], [Bp @ Cc, Ap.astype(complex)]])
        B = np.vstack([Bc, Bp * Dc])
        C = np.hstack([dp * Cc, Cp.astype(complex)])
        D = dp * Dc
        if abs(1.0 + D) < 1e-14:
            raise AnalysisError(f"sampled closed loop is ill-posed: 1 + L(inf) = {1 + D:.3g}")
        ev = np.linalg.eigvals(A - (B @ C) / (1.0 + D))
        return ev[np.lexsort((ev.imag, -np.abs(ev)))]

    def n_unstable_closed_loop(self) -> int:
        """Closed-loop poles with ``|z| >= 1 - UNIT_CIRCLE_TOL``."""
        return int(np.sum(np.abs(self.closed_loop_poles()) >= 1.0 - UNIT_CIRCLE_TOL))
