"""Both axes through the full 2x2 Matrix2 (and its AOCS-side inverse): the coupled event engine.

Per axis ``i`` the DWS loop follows the beam angle its FSM axis has to take out, in that axis'
normalised units: ``alpha'_i = sum_j C_ij alpha_j`` with ``C = diag(M)^-1 M`` (``M`` = Matrix2,
FSM per bench rotation; ``C_ii = 1``), ``alpha_j = theta_jitter,j - theta_hexapod,j`` the bench
attitude.  The AOCS reads both FSM angles ``gamma_j = M_jj phi_m,j`` and commands hexapod ``i``
with ``y_i = sum_j G_ij phi_m,j``, ``G = diag(dc) B diag(M)`` (``B`` the AOCS-side matrix, ``dc``
the hexapods' DC gains).  ``C = I`` and ``G = diag(g_meas)`` is the decoupled simulation.

The exactness argument of :mod:`nestdesign.sim.engines` carries over: every path is linear
between AOCS updates, so each (DWS loop ``i``, hexapod ``l``) pair has its own CIC-read step
kernel with an exact ``c0 + c1 rho_l^m`` tail (a common explicit length for all pairs), and the
per-update AOCS step sums the few young events explicitly and the old ones by running sums.

The DWS side (Matrix1 times the optics) is taken as its diagonal: the fast loops are simulated per
axis (``AxisCoupling.dws_offdiag_max`` records the largest normalised off-diagonal of that
product so that a caller can warn when it is not negligible).
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from nestdesign.errors import SimulationError
from nestdesign.sim.discrete import ClosedDwsLoop, cic_kernel
from nestdesign.sim.engines import AocsSetup, AxisOutputs, SosStepper, accumulate, jitter_events, step_kernels
from nestdesign.sim.hexapod import HexapodModel, HexapodNonlinearity

__all__ = ["AxisCoupling", "CoupledAxis", "run_events_coupled"]


@dataclass(frozen=True)
class AxisCoupling:
    """Static 2x2 couplings of the two simulated axes (order ``axes``).

    Attributes
    ----------
    axes : tuple of str
        Axis names, the row/column order of the matrices.
    C : ndarray (2, 2)
        Bench attitude -> normalised DWS-loop input, ``diag(M)^-1 M`` (unit diagonal).
    G : ndarray (2, 2)
        Normalised FSM readings -> AOCS hexapod commands, ``diag(dc) B diag(M)``.
    dws_offdiag_max : float
        Largest ``|P_ij / P_ii|`` of the DWS-side matrix product (simulated as its diagonal).
    B : ndarray (2, 2) or None
        The AOCS-side matrix (the paper's Matrix2, FSM angles -> attitude); the measured attitude
        is ``B gamma``.  None: unknown (the diagonal is used).
    """

    axes: tuple[str, str]
    C: NDArray[np.float64]
    G: NDArray[np.float64]
    dws_offdiag_max: float = 0.0
    B: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        for name in ("C", "G"):
            m = np.asarray(getattr(self, name), float)
            if m.shape != (2, 2) or not np.all(np.isfinite(m)):
                raise SimulationError(f"axis coupling {name}: expected a finite 2x2 matrix, got {m.tolist()}")
            object.__setattr__(self, name, m)
        if self.B is not None:
            b = np.asarray(self.B, float)
            if b.shape != (2, 2) or not np.all(np.isfinite(b)):
                raise SimulationError(f"axis coupling B: expected a finite 2x2 matrix, got {b.tolist()}")
            object.__setattr__(self, "B", b)
        if not np.allclose(np.diag(self.C), 1.0, rtol=1e-12):
            raise SimulationError(f"axis coupling C: expected a unit diagonal, got {np.diag(self.C).tolist()}")

    @classmethod
    def from_matrices(cls, axes: tuple[str, str], m_fsm_from_hex: NDArray, aocs_matrix: NDArray,
                      dc_gain: NDArray | None = None, dws_product: NDArray | None = None) -> "AxisCoupling":
        """From Matrix2 ``M``, the AOCS-side matrix ``B`` (e.g. ``M^-1``) and the hexapod DC gains."""
        M = np.asarray(m_fsm_from_hex, float)
        B = np.asarray(aocs_matrix, float)
        dc = np.ones(2) if dc_gain is None else np.asarray(dc_gain, float)
        C = M / np.diag(M)[:, None]
        G = dc[:, None] * B * np.diag(M)[None, :]
        off = 0.0
        if dws_product is not None:
            P = np.asarray(dws_product, float)
            off = float(max(abs(P[0, 1] / P[0, 0]), abs(P[1, 0] / P[1, 1])))
        return cls(tuple(axes), C, G, off, B)

    def decoupled(self) -> "AxisCoupling":
        """The diagonal approximation (today's per-axis simulation)."""
        B = None if self.B is None else np.diag(np.diag(self.B))
        return AxisCoupling(self.axes, np.eye(2), np.diag(np.diag(self.G)), self.dws_offdiag_max, B)


@dataclass(frozen=True)
class CoupledAxis:
    """One axis' inputs to :func:`run_events_coupled`."""

    loop: ClosedDwsLoop
    jitter: NDArray[np.float64]
    aocs: AocsSetup | None
    noise_eps: NDArray | None = None
    noise_phi: NDArray | None = None


def run_events_coupled(
    axes: tuple[CoupledAxis, CoupledAxis],
    coupling: AxisCoupling,
    R: int,
    cic_order: int,
    K: int,
    jitter_update_s: float,
    jitter_hex: HexapodModel,
) -> tuple[AxisOutputs, AxisOutputs]:
    """Exact superposition engine for two coupled axes (see the module docstring).

    Parameters
    ----------
    axes : tuple of two CoupledAxis
        Closed DWS loop, jitter samples, AOCS set-up (None on both: FSM-only) and noise per axis,
        in ``coupling.axes`` order.  The ``g_meas`` of each ``AocsSetup`` is ignored: ``coupling.G``
        replaces it.
    coupling : AxisCoupling
        The 2x2 couplings.
    R : int
        CIC decimation ratio (common).
    cic_order : int
        CIC order (common).
    K : int
        Number of AOCS-rate output samples.
    jitter_update_s : float
        Jitter simulator update interval.
    jitter_hex : HexapodModel
        The jitter simulator (its linear part).

    Returns
    -------
    tuple of two AxisOutputs
    """
    fs = axes[0].loop.fs_hz
    if abs(axes[1].loop.fs_hz - fs) > 1e-9 * fs:
        raise SimulationError(f"coupled axes need one DWS rate, got {fs} and {axes[1].loop.fs_hz} Hz")
    nested = axes[0].aocs is not None
    if nested != (axes[1].aocs is not None):
        raise SimulationError("coupled axes: both nested or both FSM-only")
    C, G = coupling.C, coupling.G
    h = cic_kernel(R, cic_order)
    n_tr = max(a.loop.settle_samples() for a in axes)
    kj = [step_kernels(a.loop, h, jitter_hex.tau_m_s, fs, n_tr) for a in axes]
    ev = [jitter_events(a.jitter, jitter_update_s, jitter_hex.delay_s, fs) for a in axes]
    th_j = [accumulate(*ev[i], kj[i]["theta"], R, K) for i in range(2)]
    eps = [np.zeros(K), np.zeros(K)]
    phi = [np.zeros(K), np.zeros(K)]
    for i in range(2):
        for j in range(2):
            if C[i, j] != 0.0:
                eps[i] += C[i, j] * accumulate(*ev[j], kj[i]["eps"], R, K)
                phi[i] += C[i, j] * accumulate(*ev[j], kj[i]["phi"], R, K)
        if axes[i].noise_eps is not None:
            eps[i] = eps[i] + axes[i].noise_eps
            phi[i] = phi[i] + axes[i].noise_phi
    targets = [np.zeros(K), np.zeros(K)]
    th_h = [np.zeros(K), np.zeros(K)]
    if nested:
        aocs = [a.aocs for a in axes]
        # kernels of DWS loop j for a step of hexapod l (lag tau_l), one explicit length for all
        kh = [[step_kernels(axes[j].loop, h, aocs[l].hexapod.tau_m_s, fs, n_tr) for l in range(2)] for j in range(2)]
        dh = [a.delay_samples for a in aocs]
        if min(dh) < 1:
            raise SimulationError(f"hexapod delay of {min(dh)} samples: expected >= 1 (causality)")
        m0 = kh[0][0]["phi"].m0
        jmax = [(m0 - 1 + dh[l]) // R for l in range(2)]
        jmin = [-(-dh[l] // R) for l in range(2)]
        # y_i = sum_j G_ij phi_j ; phi_j gets -C_jl * (kernel_jl * delta_l): fold G C into per-(i, l) terms
        W = np.zeros((2, 2, 2))  # W[i, j, l] = G_ij C_jl
        for i in range(2):
            for j in range(2):
                for l in range(2):
                    W[i, j, l] = G[i, j] * C[j, l]
        coef = [[[0.0] * (jmax[l] + 1) for l in range(2)] for i in range(2)]
        c0 = [[0.0, 0.0], [0.0, 0.0]]
        c1 = [[0.0, 0.0], [0.0, 0.0]]
        for i in range(2):
            for l in range(2):
                for j in range(2):
                    kp = kh[j][l]["phi"]
                    for r in range(jmin[l], jmax[l] + 1):
                        coef[i][l][r] -= W[i, j, l] * kp.explicit[r * R - dh[l]]
                    c0[i][l] -= W[i, j, l] * kp.c0
                    c1[i][l] -= W[i, j, l] * kp.c1
        # python floats in the per-update loop (numpy scalars cost ~10x per operation)
        coef = [[[float(v) for v in coef[i][l]] for l in range(2)] for i in range(2)]
        c0 = [[float(v) for v in row] for row in c0]
        c1 = [[float(v) for v in row] for row in c1]
        rho_log = [float(kh[0][l]["phi"].rho_log) for l in range(2)]
        w_old = [math.exp(((jmax[l] + 1) * R - dh[l]) * rho_log[l]) for l in range(2)]
        qR = [math.exp(R * rho_log[l]) for l in range(2)]
        ctrl = [SosStepper(a.controller_sos) for a in aocs]
        nl = [HexapodNonlinearity(a.hexapod, R / fs) for a in aocs]
        linear = [a.hexapod.is_linear for a in aocs]
        deltas = [[0.0] * (jmax[l] + 1) for l in range(2)]
        dsum = [0.0, 0.0]
        gsum = [0.0, 0.0]
        prev = [0.0, 0.0]
        ext = [(G[i, 0] * phi[0] + G[i, 1] * phi[1]).tolist() for i in range(2)]
        tg = [[0.0] * K, [0.0] * K]
        # explicit part as one dot product per (i, l): cf[r] * delta(k - r), r = 1..jmax, with the
        # ring deltas[l][1:] holding delta(k - jmax) .. delta(k - 1)
        cf_rev = [[[coef[i][l][jmax[l] + 1 - q] for q in range(1, jmax[l] + 1)] for l in range(2)] for i in range(2)]
        mul = operator.mul
        ext0, ext1 = ext
        for k in range(K):
            tg_k = [0.0, 0.0]
            for l in range(2):
                d_old = deltas[l][0]
                dsum[l] += d_old
                gsum[l] = gsum[l] * qR[l] + d_old * w_old[l]
            tails = [deltas[0][1:], deltas[1][1:]]
            for i in range(2):
                acc = ext0[k] if i == 0 else ext1[k]
                ci, c0i, c1i = cf_rev[i], c0[i], c1[i]
                acc += (sum(map(mul, ci[0], tails[0])) + sum(map(mul, ci[1], tails[1]))
                        + c0i[0] * dsum[0] + c1i[0] * gsum[0] + c0i[1] * dsum[1] + c1i[1] * gsum[1])
                u = ctrl[i].step(acc)
                tg_k[i] = float(u if linear[i] else nl[i].step(u))
            for i in range(2):
                tg[i][k] = tg_k[i]
                dl = deltas[i]
                dl.append(tg_k[i] - prev[i])
                del dl[0]
                prev[i] = tg_k[i]
        for l in range(2):
            targets[l] = np.asarray(tg[l])
        nh = [np.arange(K, dtype=np.int64) * R + dh[l] for l in range(2)]
        dhx = [np.diff(np.concatenate([[0.0], targets[l]])) for l in range(2)]
        for l in range(2):
            th_h[l] = accumulate(nh[l], dhx[l], kh[l][l]["theta"], R, K)
        for i in range(2):
            for l in range(2):
                if C[i, l] != 0.0:
                    eps[i] = eps[i] - C[i, l] * accumulate(nh[l], dhx[l], kh[i][l]["eps"], R, K)
                    phi[i] = phi[i] - C[i, l] * accumulate(nh[l], dhx[l], kh[i][l]["phi"], R, K)
    return tuple(
        AxisOutputs(fs / R, eps[i], phi[i], th_j[i] - th_h[i], th_h[i], th_j[i], targets[i]) for i in range(2)
    )
