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
from typing import Callable

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from nestdesign.errors import SimulationError
from nestdesign.lti.plant_c2d import discretize_plant
from nestdesign.lti.sos import sos_response
from nestdesign.lti.stability import DiscreteZpk, closed_loop_poles
from nestdesign.lti.spectra import gaussian_noise_from_psd
from nestdesign.lti.zpk import Zpk
from nestdesign.sim.hexapod import HexapodModel, HexapodNonlinearity

__all__ = [
    "NoiseFn",
    "ClosedDwsLoop",
    "build_closed_dws_loop",
    "cic_kernel",
    "cic_decimate",
    "white_noise_fullrate",
    "fullrate_noise_outputs",
    "synth_noise_outputs",
    "AxisOutputs",
    "run_events",
    "run_fullrate",
]


# --------------------------------------------------------------------------- discrete models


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
    expanded); zeros are known exactly (S: open-loop poles; T: open-loop zeros; SP: plant zeros
    and controller poles).
    """
    plant = discretize_plant(ass_closed_loop, fs_hz)
    zp, pp, kp = plant.zeros_z, plant.poles_z, plant.k
    zc, pc, kc = _sos_zpk(np.atleast_2d(np.asarray(controller_sos, float)))
    pc = np.concatenate([pc, np.zeros(int(computation_delay_samples))])
    zl = np.concatenate([zp, zc])
    pl = np.concatenate([pp, pc])
    kl = kp * kc
    roots = _conj_clean(closed_loop_poles(DiscreteZpk(zl, pl, kl, fs_hz))[0])
    if offset_coupling:
        za = _conj_clean(closed_loop_poles(DiscreteZpk(zl, pl, -offset_coupling * kl, fs_hz))[0])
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


def cic_response_sq(f_hz: NDArray, fs_hz: float, R: int, order: int) -> NDArray[np.float64]:
    """``|H_cic|^2`` at ``f_hz`` (input rate ``fs_hz``)."""
    x = np.pi * np.asarray(f_hz, float) / fs_hz
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.sin(R * x) / (R * np.sin(x))
    r = np.where(np.abs(np.sin(x)) < 1e-300, 1.0, r)
    return r ** (2 * order)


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


def _sos_at_real(sos: NDArray, z: float) -> float:
    """Real SOS response at a real point z (for the lag mode gains)."""
    h = 1.0
    zi = 1.0 / z
    for b0, b1, b2, a0, a1, a2 in sos:
        h *= (b0 + b1 * zi + b2 * zi * zi) / (a0 + a1 * zi + a2 * zi * zi)
    return h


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


def _step_kernels(loop: ClosedDwsLoop, h: NDArray, tau_s: float, fs: float, n_tr: int) -> dict[str, _Kernel]:
    """Kernels of theta (lag output), eps and phi_m (= alpha - eps) for alpha = +theta."""
    rho_log = -1.0 / (fs * tau_s)
    m0 = h.size + n_tr
    check = max(2048, n_tr)
    n = np.arange(m0 + check)
    theta = -np.expm1(n * rho_log)  # 1 - rho^n
    eps = signal.sosfilt(loop.Sa, theta)
    hw = float(np.sum(h * np.exp(-np.arange(h.size) * rho_log)))  # sum h[j] rho^-j
    rho = math.exp(rho_log)
    s1, srho = _sos_at_real(loop.Sa, 1.0), _sos_at_real(loop.Sa, rho)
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


def _accumulate(n_e: NDArray, delta: NDArray, ker: _Kernel, R: int, K: int) -> NDArray[np.float64]:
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


class _SosStepper:
    """Direct-form-II-transposed SOS filter, one scalar sample at a time (as scipy.sosfilt)."""

    def __init__(self, sos: NDArray) -> None:
        self.rows = [tuple(float(v) for v in r) for r in np.atleast_2d(sos)]
        self.z = [[0.0, 0.0] for _ in self.rows]

    def step(self, x: float) -> float:
        for (b0, b1, b2, _a0, a1, a2), z in zip(self.rows, self.z):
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


# --------------------------------------------------------------------------- noise


NoiseFn = Callable[[NDArray[np.float64]], NDArray[np.float64]]


def synth_noise_outputs(
    loop: ClosedDwsLoop,
    dws_asd: NoiseFn | None,
    ass_beam_asd: NoiseFn | None,
    R: int,
    order: int,
    K: int,
    rng: np.random.Generator,
    l_max: int = 32,
    n_alias_grid: int = 2048,
) -> tuple[NDArray, NDArray]:
    """Noise parts of (eps, phi_m) at the output rate, exact in distribution (folded PSD matrix).

    One-sided output PSD matrix ``sum_l G(f_l) diag(P(|f_l|)) G(f_l)^H |H_cic(f_l)|^2`` over the
    aliases ``f_l = f + l fo``.  ``|H_cic(f_l)|^2 = sin(pi f / fo)^(2N) / (R sin(pi f_l / fs))^(2N)``:
    the numerator is common to all aliases and factored out.  The ``l = 0`` term is evaluated at
    every output bin; the aliased terms (``1 <= |l| <= l_max``, together at most ~1e-4 of the
    total for N = 4, and smooth in f once the common factor is removed) on an ``n_alias_grid``
    grid over ``[0, fo/2]`` and interpolated linearly.
    """

    fs = loop.fs_hz
    fo = fs / R
    l_max = int(min(l_max, math.floor((fs / 2 - fo / 2) / fo)))

    def smooth_terms(fb: NDArray, ls: NDArray) -> NDArray:
        fl = fb[:, None] + ls[None, :] * fo
        fa = np.abs(fl)
        ok = fa > 0
        fa_safe = np.where(ok, fa, fs / 4)
        den = (R * np.sin(np.pi * fa_safe / fs)) ** (2 * order)
        t = sos_response(loop.Tn, fa_safe, fs)
        sp = sos_response(loop.SP, fa_safe, fs)
        neg = fl < 0
        t, sp = np.where(neg, np.conj(t), t), np.where(neg, np.conj(sp), sp)
        pd = dws_asd(fa_safe) ** 2 if dws_asd is not None else np.zeros(fa.shape)
        pa = ass_beam_asd(fa_safe) ** 2 if ass_beam_asd is not None else np.zeros(fa.shape)
        # rows: eps = [Tn, SP] n ; phi_m = [-Tn, 1 - SP] n
        g = np.stack([np.stack([t, sp], -1), np.stack([-t, 1.0 - sp], -1)], -2)
        pdiag = np.stack([pd, pa], -1) * (ok / den)[..., None]
        return np.einsum("flis,fls,fljs->fij", g, pdiag, np.conj(g))

    def psd(f: NDArray) -> NDArray:
        common = np.sin(np.pi * f / fo) ** (2 * order)
        out = smooth_terms(f, np.array([0]))
        if l_max >= 1:
            ls = np.concatenate([np.arange(-l_max, 0), np.arange(1, l_max + 1)])
            fg = np.linspace(0.0, fo / 2, n_alias_grid)
            ag = smooth_terms(fg, ls)
            for i in range(2):
                for j in range(2):
                    out[:, i, j] += np.interp(f, fg, ag[:, i, j].real) + 1j * np.interp(f, fg, ag[:, i, j].imag)
        return out * common[:, None, None]

    y = gaussian_noise_from_psd(psd, K, fo, rng)
    return y[0], y[1]


def white_noise_fullrate(
    dws_white: float, ass_beam_white: float, fs: float, n: int, rng: np.random.Generator
) -> tuple[NDArray, NDArray]:
    """Full-rate white noise with one-sided ASDs ``dws_white``, ``ass_beam_white`` (rad/sqrt(Hz)).

    The two series come from two child streams of ``rng`` (``rng.spawn(2)``), so drawing them in
    chunks (:func:`fullrate_noise_outputs`) gives the same samples.
    """
    sd = math.sqrt(fs / 2.0)
    g1, g2 = rng.spawn(2)
    return g1.standard_normal(n) * (dws_white * sd), g2.standard_normal(n) * (ass_beam_white * sd)


def fullrate_noise_outputs(
    loop: ClosedDwsLoop,
    dws_white: float,
    ass_beam_white: float,
    R: int,
    order: int,
    K: int,
    rng: np.random.Generator,
    chunk_blocks: int = 512,
) -> tuple[NDArray, NDArray]:
    """CIC-decimated noise parts of (eps, phi_m) from full-rate white noise, streamed in chunks.

    The same samples as :func:`white_noise_fullrate` (hence as :func:`run_fullrate` given those
    arrays), filtered with carried ``sosfilt`` state and decimated with the polyphase block form of
    :func:`cic_decimate`; memory is ``O(chunk_blocks * R)`` whatever the duration.
    """
    fs = loop.fs_hz
    sd = math.sqrt(fs / 2.0)
    g1, g2 = rng.spawn(2)
    h = cic_kernel(R, order)
    nb = -(-h.size // R)
    hp = np.zeros(nb * R)
    hp[: h.size] = h
    hrev = hp.reshape(nb, R)[:, ::-1].T
    n = (K - 1) * R + 1
    zt = np.zeros((loop.Tn.shape[0], 2))
    zp = np.zeros((loop.SP.shape[0], 2))
    ye, yp = np.zeros(K), np.zeros(K)
    prev_e = np.zeros((nb - 1, nb))
    prev_p = np.zeros((nb - 1, nb))
    done = 0  # noise samples drawn so far
    for q0 in range(0, K, chunk_blocks):
        q1 = min(K, q0 + chunk_blocks)
        lo = max(0, q0 * R - R + 1)
        hi = (q1 - 1) * R + 1  # exclusive
        cnt = hi - lo
        nd = g1.standard_normal(cnt) * (dws_white * sd)
        na = g2.standard_normal(cnt) * (ass_beam_white * sd)
        e1, zt = signal.sosfilt(loop.Tn, nd, zi=zt)
        e2, zp = signal.sosfilt(loop.SP, na, zi=zp)
        e = e1 + e2
        ph = na - e
        pad = (q1 - q0) * R - cnt  # R - 1 leading zeros in the first chunk only
        qe = np.concatenate([np.zeros(pad), e]).reshape(q1 - q0, R) @ hrev
        qp = np.concatenate([np.zeros(pad), ph]).reshape(q1 - q0, R) @ hrev
        ae = np.vstack([prev_e, qe])
        ap = np.vstack([prev_p, qp])
        for b in range(nb):
            ye[q0:q1] += ae[nb - 1 - b : nb - 1 - b + (q1 - q0), b]
            yp[q0:q1] += ap[nb - 1 - b : nb - 1 - b + (q1 - q0), b]
        prev_e, prev_p = ae[-(nb - 1):] if nb > 1 else ae[:0], ap[-(nb - 1):] if nb > 1 else ap[:0]
        done += cnt
    assert done == n
    return ye, yp


# --------------------------------------------------------------------------- engines


def _jitter_events(jitter: NDArray, update_s: float, delay_s: float, fs: float) -> tuple[NDArray, NDArray]:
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
) -> AxisOutputs:
    """Exact superposition engine (see module docstring).  ``aocs=None``: FSM-only (hexapod fixed)."""
    fs = loop.fs_hz
    h = cic_kernel(R, cic_order)
    n_tr = loop.settle_samples()
    kj = _step_kernels(loop, h, jitter_hex.tau_m_s, fs, n_tr)
    nj, dj = _jitter_events(jitter, jitter_update_s, jitter_hex.delay_s, fs)
    th_j = _accumulate(nj, dj, kj["theta"], R, K)
    eps = _accumulate(nj, dj, kj["eps"], R, K)
    phi = _accumulate(nj, dj, kj["phi"], R, K)
    if noise_eps is not None:
        eps = eps + noise_eps
        phi = phi + noise_phi
    targets = np.zeros(K)
    th_h = np.zeros(K)
    if aocs is not None:
        kh = _step_kernels(loop, h, aocs.hexapod.tau_m_s, fs, n_tr)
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
        ctrl = _SosStepper(aocs.controller_sos)
        nl = HexapodNonlinearity(aocs.hexapod, R / fs)
        linear = aocs.hexapod.is_linear
        g = aocs.g_meas
        deltas = [0.0] * (jmax + 1)  # ring of the last jmax+1 deltas, newest at the end
        dsum = 0.0
        gsum = 0.0
        prev = 0.0
        phi_ext = phi.tolist()
        tg = [0.0] * K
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
            u = ctrl.step(yk)
            tgt = u if linear else nl.step(u)
            d = tgt - prev
            prev = tgt
            tg[k] = tgt
            deltas.append(d)
            deltas.pop(0)
        targets = np.asarray(tg)
        nh = np.arange(K, dtype=np.int64) * R + dh
        dhx = np.diff(np.concatenate([[0.0], targets]))
        th_h = _accumulate(nh, dhx, kh["theta"], R, K)
        eps = eps - _accumulate(nh, dhx, kh["eps"], R, K)
        phi = phi - _accumulate(nh, dhx, kh["phi"], R, K)
    return AxisOutputs(fs / R, eps, phi, th_j - th_h, th_h, th_j, targets)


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
    nj, dj = _jitter_events(jitter, jitter_update_s, jitter_hex.delay_s, fs)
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
    ctrl = _SosStepper(aocs.controller_sos) if aocs else None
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
