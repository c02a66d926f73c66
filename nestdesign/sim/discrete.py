"""The closed DWS-FSM loop at the DWS rate and the CIC decimator (discrete models of the simulation).

The inner ASS-FSM closed loop is discretised exactly (:func:`nestdesign.lti.plant_c2d.discretize_plant`:
ZOH, fractional delay exact); the DWS loop is closed on it and split into the three SOS channels
into the pointing error that both engines (:mod:`nestdesign.sim.engines`) filter with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from nestdesign.errors import SimulationError
from nestdesign.lti.plant_c2d import discretize_plant
from nestdesign.lti.sos import sos_response
from nestdesign.lti.stability import DiscreteZpk, closed_loop_poles, polish_feedback_roots
from nestdesign.lti.zpk import Zpk

__all__ = ["ClosedDwsLoop", "build_closed_dws_loop", "cic_kernel", "cic_decimate", "sos_at_real"]



def _conj_clean(r: NDArray) -> NDArray:
    """Make nearly real roots real and nearly conjugate pairs exact."""
    r = np.asarray(r, complex)
    out = []
    used = np.zeros(r.size, bool)
    for i, x in enumerate(r):
        if used[i]:
            continue
        used[i] = True
        if abs(x.imag) <= 1e-9 * max(1.0, abs(x)):
            out.append(complex(x.real, 0.0))
            continue
        cand = [j for j in range(r.size) if not used[j]]
        j = min(cand, key=lambda j: abs(r[j] - np.conj(x))) if cand else None
        if j is None or abs(r[j] - np.conj(x)) > 1e-6 * max(1.0, abs(x)):
            raise SimulationError(f"discretised plant: complex root {x} without conjugate partner")
        used[j] = True
        m = 0.5 * (x + np.conj(r[j]))
        out.extend([m, np.conj(m)])
    return np.array(out, complex)


def _sos_zpk(sos: NDArray) -> tuple[NDArray, NDArray, float]:
    z, p, k = signal.sos2zpk(sos)
    return np.asarray(z, complex), np.asarray(p, complex), float(k)


@dataclass(frozen=True)
class ClosedDwsLoop:
    """The closed DWS-FSM loop at the DWS rate as three SOS channels into the pointing error.

    ``eps = Sa alpha + Tn n_dws + SP n_ass_beam`` with ``Tn = -T`` and ``Sa = S - kappa T`` (``kappa``:
    DWS offset per rad of SAA, the paper's SAA-dependent DWS offset; ``Sa = S`` for ``kappa = 0``);
    ``phi_m = alpha - eps + n_ass_beam``.
    """

    fs_hz: float
    Sa: NDArray[np.float64]
    Tn: NDArray[np.float64]
    SP: NDArray[np.float64]
    poles_z: NDArray[np.complex128]
    loop_zeros: NDArray[np.complex128]
    loop_poles: NDArray[np.complex128]
    loop_k: float
    offset_coupling: float = 0.0

    def open_loop(self, f_hz: NDArray) -> NDArray[np.complex128]:
        """Open-loop response L at ``f_hz`` (root factors)."""
        z = np.exp(2j * np.pi * np.asarray(f_hz, float) / self.fs_hz)
        h = np.full(z.shape, complex(self.loop_k))
        for r in self.loop_zeros:
            h = h * (z - r)
        for r in self.loop_poles:
            h = h / (z - r)
        return h

    def settle_samples(self, tol: float = 1e-18) -> int:
        """Samples after which every closed-loop mode has decayed below ``tol``."""
        rmax = float(np.max(np.abs(self.poles_z))) if self.poles_z.size else 0.0
        if rmax >= 1.0:
            raise SimulationError(f"closed DWS loop is unstable (pole radius {rmax:.12g} >= 1)")
        if rmax < 1e-300:
            return 8
        # a multiplicity margin: modes n^k r^n; add 50 % and a constant
        return int(math.ceil(1.5 * math.log(tol) / math.log(rmax))) + 64


def build_closed_dws_loop(
    ass_closed_loop: Zpk,
    controller_sos: NDArray,
    fs_hz: float,
    computation_delay_samples: int,
    offset_coupling: float = 0.0,
) -> ClosedDwsLoop:
    """Discretise the inner loop (ZOH, exact fractional delay) and close the DWS loop.

    The plant is discretised by :func:`nestdesign.lti.plant_c2d.discretize_plant` (exact ZOH
    equivalent, well-conditioned modal realisation).  Closed-loop poles are the eigenvalues of the
    closed-loop state matrix (:func:`nestdesign.lti.stability.closed_loop_poles`, no polynomial is
    expanded), Newton-polished on the factored characteristic function
    (:func:`nestdesign.lti.stability.polish_feedback_roots`); zeros are known exactly (S: open-loop poles; T: open-loop zeros; SP: plant zeros
    and controller poles).
    """
    plant = discretize_plant(ass_closed_loop, fs_hz)
    zp, pp, kp = plant.zeros_z, plant.poles_z, plant.k
    zc, pc, kc = _sos_zpk(np.atleast_2d(np.asarray(controller_sos, float)))
    pc = np.concatenate([pc, np.zeros(int(computation_delay_samples))])
    zl = np.concatenate([zp, zc])
    pl = np.concatenate([pp, pc])
    kl = kp * kc
    # eigenvalues, polished on the factored characteristic function (a root next to the integrator
    # at z = 1 is otherwise good to ~1e-7 only)
    roots = _conj_clean(polish_feedback_roots(closed_loop_poles(DiscreteZpk(zl, pl, kl, fs_hz))[0], zl, pl, kl))
    if offset_coupling:
        ka = -offset_coupling * kl
        za = _conj_clean(polish_feedback_roots(closed_loop_poles(DiscreteZpk(zl, pl, ka, fs_hz))[0], zl, pl, ka))
        sos_s = _to_sos(za, roots, 1.0)
    else:
        sos_s = _to_sos(pl, roots, 1.0)
    sos_t = _to_sos(zl, roots, -kl)
    sos_sp = _to_sos(np.concatenate([zp, pc]), roots, kp)
    loop = ClosedDwsLoop(fs_hz, sos_s, sos_t, sos_sp, roots, zl, pl, kl, float(offset_coupling))
    # self-check against the open loop evaluated from its factors
    f = np.geomspace(1e-3, 0.45 * fs_hz, 57)
    lr = loop.open_loop(f)
    s_ref = (1.0 - offset_coupling * lr) / (1.0 + lr)
    err = 0.0
    for sos, ref in ((sos_s, s_ref), (sos_t, -lr / (1.0 + lr))):
        got = sos_response(sos, f, fs_hz)
        err = max(err, float(np.max(np.abs(got - ref) / np.maximum(np.abs(ref), 1e-300))))
    if not err < 1e-7:
        raise SimulationError(f"closing the DWS loop lost accuracy (relative S/T error {err:.3g})")
    loop.settle_samples()
    return loop


def _to_sos(z: NDArray, p: NDArray, k: float) -> NDArray[np.float64]:
    """SOS of ``k prod(z - z_i) / prod(z - p_j)`` (causal, relative degree ``r >= 0``).

    ``scipy.signal.zpk2sos`` pads missing zeros at the origin, i.e. returns ``H z^r``; the ``r``
    samples of delay are put back as pure-delay sections.
    """
    r = len(p) - len(z)
    if r < 0:
        raise SimulationError(f"non-causal channel: {len(z)} zeros > {len(p)} poles")
    sos = signal.zpk2sos(z, p, k, pairing="nearest")
    delays = [[0.0, 0.0, 1.0, 1.0, 0.0, 0.0]] * (r // 2) + [[0.0, 1.0, 0.0, 1.0, 0.0, 0.0]] * (r % 2)
    return np.vstack([sos] + ([np.array(delays)] if delays else []))


def cic_kernel(R: int, order: int) -> NDArray[np.float64]:
    """Impulse response of an order-``order`` CIC decimator of ratio ``R`` with DC gain 1."""
    if R < 1 or order < 1:
        raise SimulationError(f"CIC: expected R >= 1 and order >= 1, got R={R}, order={order}")
    h = np.ones(R)
    box = np.ones(R)
    for _ in range(order - 1):
        h = np.convolve(h, box)
    return h / float(R) ** order


def cic_decimate(x: NDArray, h: NDArray, R: int, K: int) -> NDArray[np.float64]:
    """``y_k = sum_j h[j] x[kR - j]`` for ``k = 0..K-1`` (``x[n < 0] = 0``), polyphase by blocks."""
    nb = -(-h.size // R)
    hp = np.zeros(nb * R)
    hp[: h.size] = h
    hrev = hp.reshape(nb, R)[:, ::-1].T  # (R, nb): column b = h[bR + R-1-s]
    need = (K - 1) * R + 1
    xp = np.zeros(K * R)
    xp[R - 1 : R - 1 + min(need, x.size)] = x[:need]
    q = xp.reshape(K, R) @ hrev
    y = np.zeros(K)
    for b in range(nb):
        y[b:] += q[: K - b, b]
    return y


def sos_at_real(sos: NDArray, z: float) -> float:
    """Real SOS response at a real point (for the lag mode gains).

    Parameters
    ----------
    sos : ndarray, shape (n, 6)
        Sections ``[b0, b1, b2, a0, a1, a2]``.
    z : float
        Real evaluation point (non-zero).
    """
    h = 1.0
    zi = 1.0 / z
    for b0, b1, b2, a0, a1, a2 in sos:
        h *= (b0 + b1 * zi + b2 * zi * zi) / (a0 + a1 * zi + a2 * zi * zi)
    return h
