"""Discrete models and the two engines of the multirate nested-loop simulation (one axis).

Discrete semantics (shared by both engines; sample ``n`` at the DWS rate ``fs``, AOCS step ``k`` at
sample ``k R``, ``R`` the decimation ratio; every signal starts at rest at 0):

* hexapod targets change at event samples (jitter simulator: ``round((i T_j + delay_j) fs)``;
  AOCS hexapod: ``k R + d_h`` with ``d_h = round(delay_h fs) >= 1``); each lag output obeys
  ``theta[n+1] = rho theta[n] + (1 - rho) target[n]`` (exact sampling of ``1/(1 + s tau)``);
* the spacecraft attitude (RX incidence) is ``alpha = theta_jitter - theta_hexapod``;
* DWS-FSM loop, in beam-angle units ``phi = gamma / m`` (``m`` the Matrix2 element):
  ``e = (1 + kappa) alpha - phi_a + n_dws`` (``kappa``: optional SAA-dependent DWS offset), ``v = z^-dc C_dws(z) e``, ``phi_a = P(z) (v - n_ass / m)`` with
  ``P`` the zero-order-hold equivalent of the inner ASS closed loop (its delay, fractional part
  included, handled exactly); pointing error ``eps = alpha - phi_a`` (out of loop) and the ASS
  reading ``phi_m = phi_a + n_ass / m``; hence ``eps = (S - kappa T) alpha - T n_dws + S P n_ass / m``;
* every logged output is CIC-decimated (order ``N``, ratio ``R``, DC gain 1) and read at ``k R``;
  the AOCS reads ``y_k = g_meas CIC(phi_m)_k`` (``g_meas = aocs_gain * m``), runs its SOS
  controller, and the hexapod nonlinearity turns the command into the next target.

Engines.  :func:`run_fullrate` is the direct implementation: each AOCS interval of ``R`` inner
samples is pushed through the lags (``lfilter``) and the closed DWS loop (``sosfilt``) with carried
state, and the CIC is evaluated on the kept history -- every inner sample exists.

:func:`run_events` is exact superposition.  Between AOCS updates everything is linear and time
invariant, and the only inputs are (a) hexapod target steps and (b) sensor noise.  The CIC-decimated
response of any output to a unit target step at sample 0 is a fixed kernel ``K[m]`` (``m`` = read
sample minus step sample).  Once the closed DWS loop's transients have died out (``n_tr`` samples,
from the closed-loop pole radius, to 1e-18) and the CIC window has passed, the step response is
exactly ``c0 + c1 rho^n`` (the lag's mode: ``S(1)``, ``S(rho)`` etc.), so ``K[m] = c0 + c1' rho^m``
for ``m >= M0 = L_cic + n_tr``.  A decimated output is then ``sum_e Delta_e K[kR - n_e]``: explicit
kernel values for the few events younger than ``M0``, and two running sums (``sum Delta``,
``sum Delta rho^(kR - n_e)``, the latter updated by ``rho^R`` per step) for the rest.  The jitter
events are independent of the AOCS and are accumulated vectorised; the AOCS loop runs one scalar
step per update.  The tail formula is checked numerically against a longer explicit kernel (to
1e-12 of the kernel's scale) before use.  Noise enters additively: either full-rate white
noise filtered and decimated (sample-path identical to :func:`run_fullrate`), or synthesised
directly at the output rate from its exactly folded 2x2 PSD matrix (``sum`` over aliases of
``G diag(P) G^H |H_cic|^2``; the CIC envelope makes aliases beyond ``l_max = 32`` negligible),
which is exact in distribution and costs nothing per inner sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from nestdesign.errors import SimulationError
from nestdesign.sim.discrete import ClosedDwsLoop, cic_kernel, sos_at_real
from nestdesign.sim.hexapod import HexapodModel, HexapodNonlinearity

__all__ = ["AocsSetup", "AxisOutputs", "run_events", "run_fullrate"]


# --------------------------------------------------------------------------- kernels


@dataclass(frozen=True)
class _Kernel:
    """CIC-read response to a unit target step: explicit ``K[0:M0]``, then ``c0 + c1 rho^m``."""

    explicit: NDArray[np.float64]
    c0: float
    c1: float
    rho_log: float  # log(rho) (rho^m = exp(m * rho_log))

    @property
    def m0(self) -> int:
        return self.explicit.size

    def tail(self, m: NDArray) -> NDArray[np.float64]:
        return self.c0 + self.c1 * np.exp(np.asarray(m, float) * self.rho_log)


def step_kernels(loop: ClosedDwsLoop, h: NDArray, tau_s: float, fs: float, n_tr: int) -> dict[str, _Kernel]:
    """Kernels of theta (lag output), eps and phi_m (= alpha - eps) for alpha = +theta."""
    rho_log = -1.0 / (fs * tau_s)
    m0 = h.size + n_tr
    check = max(2048, n_tr)
    n = np.arange(m0 + check)
    theta = -np.expm1(n * rho_log)  # 1 - rho^n
    eps = signal.sosfilt(loop.Sa, theta)
    hw = float(np.sum(h * np.exp(-np.arange(h.size) * rho_log)))  # sum h[j] rho^-j
    rho = math.exp(rho_log)
    s1, srho = sos_at_real(loop.Sa, 1.0), sos_at_real(loop.Sa, rho)
    out = {}
    for name, x, c0, c1 in (
        ("theta", theta, 1.0, -hw),
        ("eps", eps, s1, -srho * hw),
        ("phi", theta - eps, 1.0 - s1, -(1.0 - srho) * hw),
    ):
        k_full = signal.fftconvolve(h, x)[: x.size]
        tail = c0 + c1 * np.exp(n[m0:] * rho_log)
        scale = max(1.0, float(np.max(np.abs(k_full))))
        err = float(np.max(np.abs(k_full[m0:] - tail))) / scale
        if not err < 1e-11:
            raise SimulationError(
                f"kernel tail check failed for {name} (relative error {err:.3g}); the DWS loop settles "
                "too slowly for the event engine, use engine='fullrate'"
            )
        out[name] = _Kernel(k_full[:m0].copy(), c0, c1, rho_log)
    return out


def accumulate(n_e: NDArray, delta: NDArray, ker: _Kernel, R: int, K: int) -> NDArray[np.float64]:
    """``y_k = sum_e delta_e K[kR - n_e]`` for ``k = 0..K-1`` (vectorised)."""
    y = np.zeros(K)
    keep = (delta != 0) & (n_e <= (K - 1) * R)
    n_e, delta = n_e[keep].astype(np.int64), delta[keep]
    if n_e.size == 0:
        return y
    m0 = ker.m0
    k_first = -(-n_e // R)
    span = -(-m0 // R) + 1
    kk = k_first[:, None] + np.arange(span)[None, :]
    mm = kk * R - n_e[:, None]
    ok = (mm < m0) & (kk < K)
    y += np.bincount(kk[ok], weights=(delta[:, None] * ker.explicit[np.minimum(mm, m0 - 1)])[ok], minlength=K)[:K]
    k_old = -(-(n_e + m0) // R)
    old = k_old < K
    if np.any(old):
        ko, no, do = k_old[old], n_e[old], delta[old]
        dsum = np.cumsum(np.bincount(ko, weights=do, minlength=K)[:K])
        g0 = do * np.exp((ko * R - no) * ker.rho_log)
        gin = np.bincount(ko, weights=g0, minlength=K)[:K]
        G = signal.lfilter([1.0], [1.0, -math.exp(R * ker.rho_log)], gin)
        y += ker.c0 * dsum + ker.c1 * G
    return y


# --------------------------------------------------------------------------- AOCS step


class SosStepper:
    """Direct-form-II-transposed SOS filter, one scalar sample at a time (as scipy.sosfilt)."""

    def __init__(self, sos: NDArray) -> None:
        self.rows = [tuple(float(v) for v in r) for r in np.atleast_2d(sos)]
        self.z = [[0.0, 0.0] for _ in self.rows]

    def step(self, x: float) -> float:
        for (b0, b1, b2, _a0, a1, a2), z in zip(self.rows, self.z, strict=True):
            y = b0 * x + z[0]
            z[0] = b1 * x - a1 * y + z[1]
            z[1] = b2 * x - a2 * y
            x = y
        return x


@dataclass(frozen=True)
class AocsSetup:
    """Everything the AOCS side needs: controller SOS, hexapod, measurement gain, delay samples."""

    controller_sos: NDArray[np.float64]
    hexapod: HexapodModel
    g_meas: float
    delay_samples: int


# --------------------------------------------------------------------------- outputs


@dataclass(frozen=True)
class AxisOutputs:
    """CIC-decimated outputs of one axis at the AOCS rate (beam / bench angles in rad)."""

    fs_hz: float
    pointing: NDArray[np.float64]
    phi_m: NDArray[np.float64]
    saa: NDArray[np.float64]
    hexapod: NDArray[np.float64]
    jitter: NDArray[np.float64]
    hexapod_target: NDArray[np.float64]
    aocs_reading: NDArray[np.float64] | None = None


# --------------------------------------------------------------------------- engines


def jitter_events(jitter: NDArray, update_s: float, delay_s: float, fs: float) -> tuple[NDArray, NDArray]:
    i = np.arange(1, jitter.size)
    n_e = np.round((i * update_s + delay_s) * fs).astype(np.int64)
    return n_e, np.diff(jitter)


def run_events(
    loop: ClosedDwsLoop,
    R: int,
    cic_order: int,
    K: int,
    jitter: NDArray,
    jitter_update_s: float,
    jitter_hex: HexapodModel,
    aocs: AocsSetup | None,
    noise_eps: NDArray | None,
    noise_phi: NDArray | None,
    aocs_injection: NDArray | None = None,
) -> AxisOutputs:
    """Exact superposition engine (see module docstring).  ``aocs=None``: FSM-only (hexapod fixed).

    ``aocs_injection`` (length ``K``) is added to the AOCS reading before the controller (the
    SR785's summing point of the SAA-AOCS loop); the readings are then returned in
    ``aocs_reading``.
    """
    fs = loop.fs_hz
    h = cic_kernel(R, cic_order)
    n_tr = loop.settle_samples()
    kj = step_kernels(loop, h, jitter_hex.tau_m_s, fs, n_tr)
    nj, dj = jitter_events(jitter, jitter_update_s, jitter_hex.delay_s, fs)
    th_j = accumulate(nj, dj, kj["theta"], R, K)
    eps = accumulate(nj, dj, kj["eps"], R, K)
    phi = accumulate(nj, dj, kj["phi"], R, K)
    if noise_eps is not None:
        eps = eps + noise_eps
        phi = phi + noise_phi
    targets = np.zeros(K)
    th_h = np.zeros(K)
    if aocs is not None:
        kh = step_kernels(loop, h, aocs.hexapod.tau_m_s, fs, n_tr)
        dh = aocs.delay_samples
        if dh < 1:
            raise SimulationError(f"hexapod delay of {dh} samples: expected >= 1 (causality)")
        kp = kh["phi"]
        jmax = (kp.m0 - 1 + dh) // R  # largest j with jR - dh < M0
        jmin = -(-dh // R)  # smallest j with jR - dh >= 0
        coef = [(-kp.explicit[j * R - dh]) if j >= jmin else 0.0 for j in range(jmax + 1)]
        w_old = math.exp(((jmax + 1) * R - dh) * kp.rho_log)
        qR = math.exp(R * kp.rho_log)
        c0, c1 = -kp.c0, -kp.c1
        ctrl = SosStepper(aocs.controller_sos)
        nl = HexapodNonlinearity(aocs.hexapod, R / fs)
        linear = aocs.hexapod.is_linear
        g = aocs.g_meas
        deltas = [0.0] * (jmax + 1)  # ring of the last jmax+1 deltas, newest at the end
        dsum = 0.0
        gsum = 0.0
        prev = 0.0
        phi_ext = phi.tolist()
        tg = [0.0] * K
        inj = [0.0] * K if aocs_injection is None else np.asarray(aocs_injection, float).tolist()
        reading = [0.0] * K
        for k in range(K):
            # events from steps <= k - jmax - 1 are in the tail
            gsum *= qR
            d_old = deltas[0]  # delta of step k - jmax - 1 enters the tail now
            dsum += d_old
            gsum += d_old * w_old
            acc = 0.0
            for j in range(1, jmax + 1):
                acc += coef[j] * deltas[-j]
            yk = g * (phi_ext[k] + acc + c0 * dsum + c1 * gsum)
            reading[k] = yk
            u = ctrl.step(yk + inj[k])
            tgt = u if linear else nl.step(u)
            d = tgt - prev
            prev = tgt
            tg[k] = tgt
            deltas.append(d)
            deltas.pop(0)
        targets = np.asarray(tg)
        nh = np.arange(K, dtype=np.int64) * R + dh
        dhx = np.diff(np.concatenate([[0.0], targets]))
        th_h = accumulate(nh, dhx, kh["theta"], R, K)
        eps = eps - accumulate(nh, dhx, kh["eps"], R, K)
        phi = phi - accumulate(nh, dhx, kh["phi"], R, K)
    rd = np.asarray(reading) if aocs is not None and aocs_injection is not None else None
    return AxisOutputs(fs / R, eps, phi, th_j - th_h, th_h, th_j, targets, rd)


def run_fullrate(
    loop: ClosedDwsLoop,
    R: int,
    cic_order: int,
    K: int,
    jitter: NDArray,
    jitter_update_s: float,
    jitter_hex: HexapodModel,
    aocs: AocsSetup | None,
    n_dws: NDArray | None = None,
    n_ass_beam: NDArray | None = None,
) -> AxisOutputs:
    """Direct full-rate engine: every inner sample through lfilter/sosfilt with carried state."""
    fs = loop.fs_hz
    h = cic_kernel(R, cic_order)
    L = h.size
    hr = h[::-1]
    # jitter targets at full rate (piecewise constant)
    nj, dj = jitter_events(jitter, jitter_update_s, jitter_hex.delay_s, fs)
    rj = math.exp(-1.0 / (fs * jitter_hex.tau_m_s))
    hist = {k: np.zeros(L) for k in ("eps", "phi", "saa", "hex", "jit")}
    out = {k: np.zeros(K) for k in hist}
    zi_j = np.zeros(1)
    zi_h = np.zeros(1)
    zs = np.zeros((loop.Sa.shape[0], 2))
    zt = np.zeros((loop.Tn.shape[0], 2))
    zp = np.zeros((loop.SP.shape[0], 2))
    tgt_j_now = 0.0
    ev_j = 0
    tgt_h_now = 0.0
    pending: list[tuple[int, float]] = []
    targets = np.zeros(K)
    rh = math.exp(-1.0 / (fs * aocs.hexapod.tau_m_s)) if aocs else 0.0
    ctrl = SosStepper(aocs.controller_sos) if aocs else None
    nl = HexapodNonlinearity(aocs.hexapod, R / fs) if aocs else None
    for k in range(K):
        lo = 0 if k == 0 else (k - 1) * R + 1
        hi = k * R + 1  # samples [lo, hi)
        idx = np.arange(lo, hi)
        # target sequences over the block (value in force at each sample)
        tj = np.full(idx.size, tgt_j_now)
        while ev_j < nj.size and nj[ev_j] < hi:
            tj[max(0, nj[ev_j] - lo) :] += dj[ev_j]
            tgt_j_now += dj[ev_j]
            ev_j += 1
        th = np.full(idx.size, tgt_h_now)
        while pending and pending[0][0] < hi:
            n_at, val = pending.pop(0)
            th[max(0, n_at - lo) :] = val
            tgt_h_now = val
        # lag: theta[n] = rho theta[n-1] + (1 - rho) target[n-1]
        theta_j, zi_j = signal.lfilter([0.0, 1.0 - rj], [1.0, -rj], tj, zi=zi_j)
        if aocs:
            theta_h, zi_h = signal.lfilter([0.0, 1.0 - rh], [1.0, -rh], th, zi=zi_h)
        else:
            theta_h = np.zeros(idx.size)
        alpha = theta_j - theta_h
        e, zs = signal.sosfilt(loop.Sa, alpha, zi=zs)
        nb = np.zeros(idx.size)
        if n_dws is not None:
            e2, zt = signal.sosfilt(loop.Tn, n_dws[lo:hi], zi=zt)
            e3, zp = signal.sosfilt(loop.SP, n_ass_beam[lo:hi], zi=zp)
            e = e + e2 + e3
            nb = n_ass_beam[lo:hi]
        phi = alpha - e + nb
        for key, x in (("eps", e), ("phi", phi), ("saa", alpha), ("hex", theta_h), ("jit", theta_j)):
            buf = np.concatenate([hist[key], x])[-L:]
            hist[key] = buf
            out[key][k] = float(np.dot(hr, buf))
        if aocs:
            yk = aocs.g_meas * out["phi"][k]
            u = ctrl.step(yk)
            tgt = u if aocs.hexapod.is_linear else nl.step(u)
            targets[k] = tgt
            pending.append((k * R + aocs.delay_samples, tgt))
    return AxisOutputs(fs / R, out["eps"], out["phi"], out["saa"], out["hex"], out["jit"], targets)
