"""Exact sampled-data (hold-equivalent) discretisation of a continuous plant.

:func:`discretize_plant` turns a continuous zpk plant ``G(s) e^{-s tau}`` seen through a
zero-order hold and a sampler at ``fs`` into its exact discrete equivalent ``G_d(z)``: the
sampled response of ``G`` to a held input, delay included, fractional part exact.

Numerics (the reason this module exists: ``scipy.signal.zpk2ss`` on a 10th-order fit has a
condition number of ~1e27):

1. **Real modal cascade.** The zpk is realised as a cascade of real first/second-order sections
   (complex pole pairs in the normal real-modal block ``[[s, w], [-w, s]]``, real poles on the
   diagonal), each section scaled to unit gain at its own pole magnitude, then diagonally balanced
   (``scipy.linalg.matrix_balance``).  No polynomial of order above 2 is ever formed.
2. **ZOH with the fractional delay exact.** With ``tau = (d + eps) T``:
   ``x[k+1] = Phi x[k] + Gamma0 v[k] + Gamma1 v[k-1]``, ``v[k] = u[k-d]``,
   ``Gamma0 = int_0^{(1-eps)T} e^{As} ds B``, ``Gamma1 = e^{A(1-eps)T} int_0^{eps T} e^{As} ds B``
   (block matrix exponentials); the previous input is one extra state, the integer part ``d`` is
   ``d`` poles at ``z = 0``.
3. **Poles, zeros and gain from the discrete state space.** Poles are ``exp(p T)`` (exact images
   of the continuous poles) plus the delay poles at 0; zeros are the finite generalised
   eigenvalues of the balanced Rosenbrock pencil; the gain is the first non-zero Markov parameter
   ``C A^{r-1} B`` (``D`` when biproper) -- no fit at a point.
4. **Self-check.** The factored zpk is compared with the state-space response
   ``C (zI - A)^{-1} B + D`` on 64 points of the unit circle; the relative error is stored
   (``check_rel_error``).  Above ``1e-8`` a :class:`~nestdesign.errors.DiscretizationWarning`
   names it (this happens only for responses spanning > ~9 decades over the band, e.g. relative
   degree >= 5 with poles far below Nyquist: the root factors then lose relative accuracy near
   Nyquist while the state space stays exact); above ``1e-3`` it is an
   :class:`~nestdesign.errors.ExportError`.  The tests compare against the modified z-transform computed independently in 50-digit
   arithmetic and against the alias sum of the continuous model times the hold.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from nestdesign.errors import DiscretizationWarning, ExportError
from nestdesign.lti.sos import zpk_to_sos
from nestdesign.lti.stability import DiscreteZpk
from nestdesign.lti.zpk import Zpk, pair_conjugates, zpk_response_z
from nestdesign.units import TWO_PI

__all__ = ["DiscretePlant", "discretize_plant", "zoh_state_space", "modal_realization", "HOLDS"]

HOLDS = ("zoh",)
_CHECK_TOL = 1e-8  # root factors vs state space: above this a DiscretizationWarning
_FAIL_TOL = 1e-3  # ... and above this an ExportError
_SNAP = 1e-9  # fractional delays within this many samples of an integer are that integer


@dataclass(frozen=True)
class DiscretePlant:
    """Exact discrete equivalent of a held and sampled continuous plant.

    ``G_d(z) = z^{-delay_samples} * (C (zI - A)^{-1} B + D)
    = k * prod(z - zeros_z) / prod(z - poles_z)`` (``poles_z`` includes the ``delay_samples``
    poles at 0; ``A, B, C, D`` is the core realisation without them).

    Attributes
    ----------
    zeros_z, poles_z : ndarray of complex
        z-plane roots (conjugate pairs exact).
    k : float
        Gain of the factored form.
    fs_hz : float
        Sample rate in Hz.
    delay_samples : int
        Whole samples of delay (the ``d`` in ``tau = (d + eps) T``).
    frac_delay : float
        The fractional part ``eps`` in ``[0, 1)`` (modelled by one extra state).
    hold : str
        ``"zoh"``.
    A, B, C, D : ndarray
        Real core state space (balanced modal cascade, then the held-input state).
    check_rel_error : float
        Largest relative difference between the factored form and the state space (unit circle).
    """

    zeros_z: NDArray[np.complex128]
    poles_z: NDArray[np.complex128]
    k: float
    fs_hz: float
    delay_samples: int
    frac_delay: float
    hold: str
    A: NDArray[np.float64] = field(repr=False)
    B: NDArray[np.float64] = field(repr=False)
    C: NDArray[np.float64] = field(repr=False)
    D: NDArray[np.float64] = field(repr=False)
    check_rel_error: float = 0.0

    @property
    def delay_s(self) -> float:
        """Total delay (s) that was discretised."""
        return (self.delay_samples + self.frac_delay) / self.fs_hz

    def response(self, f_hz: ArrayLike) -> NDArray[np.complex128]:
        """``G_d(exp(2j pi f / fs))`` from the root factors."""
        return zpk_response_z(self.zeros_z, self.poles_z, self.k, f_hz, self.fs_hz)

    def ss_response(self, f_hz: ArrayLike) -> NDArray[np.complex128]:
        """``G_d`` from the state space (independent of the root extraction)."""
        f = np.atleast_1d(np.asarray(f_hz, dtype=float))
        z = np.exp(1j * TWO_PI * f / self.fs_hz)
        return _ss_eval(self.A, self.B, self.C, self.D, z) * z ** (-self.delay_samples)

    def to_discrete_zpk(self) -> DiscreteZpk:
        """As a :class:`~nestdesign.lti.stability.DiscreteZpk` (delay poles kept in ``poles_z``),
        e.g. for :func:`~nestdesign.lti.stability.closed_loop_poles`."""
        return DiscreteZpk(self.zeros_z, self.poles_z, self.k, self.fs_hz, 0)

    def to_sos(self) -> NDArray[np.float64]:
        """Second-order sections ``[b0, b1, b2, 1, a1, a2]`` (scipy layout) of ``G_d``."""
        return zpk_to_sos(self.zeros_z, self.poles_z, self.k, fs_hz=self.fs_hz)

    def ss(self, include_delay: bool = True) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """Real ``(A, B, C, D)``; with ``include_delay`` the ``delay_samples`` input shift register
        is prepended (state order: register, then core)."""
        d = self.delay_samples
        if not include_delay or d == 0:
            return self.A, self.B, self.C, self.D
        n = self.A.shape[0]
        A = np.zeros((d + n, d + n))
        A[1:d, : d - 1] = np.eye(d - 1)
        A[d:, d - 1] = self.B[:, 0]
        A[d:, d:] = self.A
        B = np.zeros((d + n, 1))
        B[0, 0] = 1.0
        C = np.zeros((1, d + n))
        C[0, d:] = self.C[0]
        C[0, d - 1] = self.D[0, 0]
        return A, B, C, np.zeros((1, 1))

    def to_control(self):
        """python-control ``StateSpace`` with ``dt = 1/fs`` (delay register included)."""
        import control  # deferred: python-control is heavy and optional here

        return control.ss(*self.ss(True), 1.0 / self.fs_hz)


# --------------------------------------------------------------------------- realisation


def _sections(zpk: Zpk) -> list[tuple[list[complex], list[complex]]]:
    """Group roots into real sections of <= 2 poles and <= as many zeros."""
    try:
        zs = list(pair_conjugates(zpk.zeros))
        ps = list(pair_conjugates(zpk.poles))
    except ValueError as exc:
        raise ExportError(f"discretize_plant: {exc}; expected complete conjugate pairs") from None
    p_pairs = [[p, np.conj(p)] for p in ps if p.imag > 0]
    p_real = sorted([p for p in ps if p.imag == 0], key=abs)
    z_pairs = [[z, np.conj(z)] for z in zs if z.imag > 0]
    z_real = [z for z in zs if z.imag == 0]
    secs: list[tuple[list[complex], list[complex]]] = [([], pp) for pp in p_pairs]
    # real poles: pair them up only where a complex zero pair needs a second-order section
    n_extra_pairs = max(0, len(z_pairs) - len(p_pairs))
    for _ in range(n_extra_pairs):
        secs.append(([], [p_real.pop(0), p_real.pop(0)]))
    secs.extend(([], [p]) for p in p_real)
    for zp in sorted(z_pairs, key=lambda z: abs(z[0])):
        cand = [i for i, (sz, sp) in enumerate(secs) if len(sp) == 2 and not sz]
        i = min(cand, key=lambda i: abs(secs[i][1][0] - zp[0]))
        secs[i][0].extend(zp)
    for zr in sorted(z_real, key=abs):
        cand = [i for i, (sz, sp) in enumerate(secs) if len(sz) < len(sp)]
        if not cand:
            raise ExportError("discretize_plant: more zeros than poles; expected a proper plant")
        i = min(cand, key=lambda i: min(abs(p - zr) for p in secs[i][1]))
        secs[i][0].append(zr)
    return secs


def _section_gain(zeros: list[complex], poles: list[complex]) -> float:
    """``g`` giving ``g prod(s - z)/prod(s - p)`` unit magnitude at ``s = j max|p|`` (or ``j``)."""
    s0 = 1j * (max(abs(p) for p in poles) or 1.0)
    num = np.prod([s0 - z for z in zeros]) if zeros else 1.0
    h = abs(num / np.prod([s0 - p for p in poles]))
    return 1.0 / h if h > 0 else 1.0


def _section_ss(zeros: list[complex], poles: list[complex], g: float) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Real state space of ``g prod(s - z)/prod(s - p)`` (one or two poles)."""
    if len(poles) == 1:
        p = float(np.real(poles[0]))
        if zeros:
            z = float(np.real(zeros[0]))
            return np.array([[p]]), np.array([[1.0]]), np.array([[g * (p - z)]]), np.array([[g]])
        return np.array([[p]]), np.array([[1.0]]), np.array([[g]]), np.array([[0.0]])
    # numerator minus d * denominator: c1 s + c0 ; d = g if biproper
    den1 = float(np.real(-(poles[0] + poles[1])))
    den0 = float(np.real(poles[0] * poles[1]))
    if len(zeros) == 2:
        n1, n0 = float(np.real(-(zeros[0] + zeros[1]))), float(np.real(zeros[0] * zeros[1]))
        d = g
        c1, c0 = g * (n1 - den1), g * (n0 - den0)
    elif len(zeros) == 1:
        d, c1, c0 = 0.0, g, -g * float(np.real(zeros[0]))
    else:
        d, c1, c0 = 0.0, 0.0, g
    if poles[0].imag != 0:
        sig, om = float(poles[0].real), abs(float(poles[0].imag))
        A = np.array([[sig, om], [-om, sig]])
        # (sI - A)^{-1} [0, 1]^T = [om, s - sig]^T / den
        C = np.array([[(c0 + c1 * sig) / om, c1]])
    else:
        p1, p2 = float(poles[0].real), float(poles[1].real)
        A = np.array([[p1, 0.0], [1.0, p2]])
        # (sI - A)^{-1} [1, 0]^T = [1/(s-p1), 1/((s-p1)(s-p2))]^T  (B = e1 below)
        C = np.array([[c1, c0 + c1 * p2]])
        B = np.array([[1.0], [0.0]])
        return A, B, C, np.array([[d]])
    return A, np.array([[0.0], [1.0]]), C, np.array([[d]])


def modal_realization(zpk: Zpk) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Real, balanced state-space realisation ``(A, B, C, D)`` of a proper zpk (delay ignored).

    A cascade of real first/second-order sections (see the module docstring), diagonally balanced;
    never expands a polynomial above second order.
    """
    if len(zpk.zeros) > len(zpk.poles):
        raise ExportError(
            f"discretize_plant: {len(zpk.zeros)} zeros > {len(zpk.poles)} poles; expected a proper plant"
        )
    A = np.zeros((0, 0))
    B = np.zeros((0, 1))
    C = np.zeros((1, 0))
    D = np.array([[1.0]])
    gain = float(zpk.k)
    for zs, ps in _sections(zpk):
        g = _section_gain(zs, ps)
        a, b, c, d = _section_ss(zs, ps, g)
        gain /= g
        m = A.shape[0]
        A = np.block([[A, np.zeros((m, a.shape[0]))], [b @ C, a]])
        B = np.vstack([B, b @ D])
        C = np.hstack([d @ C, c])
        D = d @ D
    C, D = C * gain, D * gain
    if A.shape[0]:
        _, (sc, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
        A = A / sc[:, None] * sc[None, :]
        B = B / sc[:, None]
        C = C * sc[None, :]
        # equalise input and output scaling (transfer function unchanged)
        bn, cn = float(np.linalg.norm(B)), float(np.linalg.norm(C))
        if bn > 0 and cn > 0:
            r = math.sqrt(cn / bn)
            B, C = B * r, C / r
    return A, B, C, D


# --------------------------------------------------------------------------- discretisation


def _hold_integrals(A: NDArray, B: NDArray, t: float) -> tuple[NDArray, NDArray]:
    """``(e^{A t}, int_0^t e^{A s} ds B)`` from one block matrix exponential."""
    n = A.shape[0]
    M = scipy.linalg.expm(np.block([[A, B], [np.zeros((1, n + 1))]]) * t)
    return M[:n, :n], M[:n, n:]


def _ss_eval(A: NDArray, B: NDArray, C: NDArray, D: NDArray, z: NDArray) -> NDArray[np.complex128]:
    n = A.shape[0]
    out = np.empty(z.shape, complex)
    eye = np.eye(n)
    for i, zi in enumerate(z):
        out[i] = (C @ np.linalg.solve(zi * eye - A, B))[0, 0] + D[0, 0] if n else D[0, 0]
    return out


def _markov(A: NDArray, B: NDArray, C: NDArray, D: NDArray, m: int) -> NDArray[np.float64]:
    """Markov parameters ``h_0 = D, h_j = C A^{j-1} B`` for ``j = 0..m``."""
    h = [float(D[0, 0])]
    v = B.copy()
    for _ in range(m):
        h.append(float((C @ v)[0, 0]))
        v = A @ v
    return np.array(h)


def _pencil_zeros(A: NDArray, B: NDArray, C: NDArray, D: NDArray) -> NDArray[np.complex128]:
    """Finite generalised eigenvalues of the (norm-scaled) Rosenbrock pencil, smallest first."""
    n = A.shape[0]
    bn, cn = np.linalg.norm(np.vstack([B, D])), np.linalg.norm(np.hstack([C, D]))
    ros = np.block([[A, B / bn], [C / cn, D / (bn * cn)]])
    E = np.zeros((n + 1, n + 1))
    E[:n, :n] = np.eye(n)
    ev = scipy.linalg.eigvals(ros, E)
    ev = ev[np.isfinite(ev)]
    return ev[np.argsort(np.abs(ev))]


def _polish_zeros(A: NDArray, B: NDArray, C: NDArray, D: NDArray, zeros: NDArray) -> NDArray[np.complex128]:
    """Newton steps on ``H(z) = C (zI - A)^{-1} B + D`` from each pencil eigenvalue.

    The state-space evaluation stays accurate where ``|H|`` is many decades below its peak (near
    the sampling zeros close to ``z = -1``), where the pencil's absolute eigenvalue error is not.
    A step is refused if it would move a zero by more than a third of the distance to its nearest
    neighbour (no jumping between clustered zeros).
    """
    n = A.shape[0]
    eye = np.eye(n)
    out = np.array(zeros, complex)
    for i, z0 in enumerate(out):
        if z0.imag < 0:
            continue
        others = np.delete(out, i)
        gap = float(np.min(np.abs(others - z0))) if others.size else abs(z0) + 1.0
        z = z0
        for _ in range(6):
            try:
                x = np.linalg.solve(z * eye - A, B)
                dx = np.linalg.solve(z * eye - A, x)
            except np.linalg.LinAlgError:
                break
            h = (C @ x)[0, 0] + D[0, 0]
            dh = -(C @ dx)[0, 0]
            if dh == 0:
                break
            step = h / dh
            if abs(z - step - z0) > gap / 3:
                break
            z = z - step
            if abs(step) <= 1e-15 * max(1.0, abs(z)):
                break
        if abs(z0.imag) > 0 and abs(z.imag) > 0:
            out[i] = z
            j = int(np.argmin(np.abs(out - np.conj(z0)) + (np.arange(out.size) == i) * 1e300))
            out[j] = np.conj(z)
        elif z0.imag == 0:
            out[i] = complex(z.real, 0.0)
    return out


def _zeros_and_gain(
    A: NDArray, B: NDArray, C: NDArray, D: NDArray, poles: NDArray, z_check: NDArray
) -> tuple[NDArray, float, float]:
    """Zeros (Rosenbrock pencil) and gain (leading Markov parameter ``C A^{r-1} B``).

    The relative degree ``r`` is the index of the first Markov parameter that is not zero; a
    leading parameter that is tiny but not zero (a fractional delay close to one sample makes
    ``C Gamma0`` vanish like ``((1 - eps) T)^n``) is a zero far outside the unit circle.  Each
    candidate ``r`` whose Markov parameter exceeds ``1e-15`` of the largest is tried and the one
    whose factored form matches the state space best on ``z_check`` is kept.

    Returns ``(zeros, k, relative error on z_check)``.
    """
    n = A.shape[0]
    if n == 0:
        return np.zeros(0, complex), float(D[0, 0]), 0.0
    h = _markov(A, B, C, D, n + 1)
    ref = _ss_eval(A, B, C, D, z_check)
    scale = np.maximum(np.abs(ref), 1e-9 * float(np.max(np.abs(ref))))
    ev = _pencil_zeros(A, B, C, D)
    hmax = float(np.max(np.abs(h)))
    best: tuple[float, NDArray, float] | None = None
    for r in range(n + 1):
        if abs(h[r]) <= 1e-15 * hmax:
            continue
        nz = n - r
        if ev.size < nz:
            continue
        try:
            zz = pair_conjugates(_polish_zeros(A, B, C, D, ev[:nz]), tol=1e-7) if nz else np.zeros(0, complex)
        except ValueError:
            continue
        got = _zpk_at(zz, poles, h[r], z_check)
        err = float(np.max(np.abs(got - ref) / scale))
        if best is None or err < best[0]:
            best = (err, zz, float(h[r]))
        if err < 1e-12 or abs(h[r]) > 1e-6 * hmax:
            break
    if best is None:
        raise ExportError("discretize_plant: no consistent zero/gain set found (zero plant?)")
    return best[1], best[2], best[0]


def _zpk_at(zeros: NDArray, poles: NDArray, k: float, z: NDArray) -> NDArray[np.complex128]:
    """``k prod(z - z_i) / prod(z - p_j)`` at given complex points (root factors)."""
    out = np.full(z.shape, complex(k))
    for r in zeros:
        out = out * (z - r)
    for r in poles:
        out = out / (z - r)
    return out


def zoh_state_space(
    plant: Zpk, fs_hz: float, *, delay_s: float = 0.0
) -> tuple[NDArray, NDArray, NDArray, NDArray, int, float]:
    """Core ZOH state space of ``plant`` (with its fractional delay) and the integer delay.

    Returns ``(A, B, C, D, d, eps)``: ``G_d(z) = z^-d (C (zI - A)^{-1} B + D)``, total delay
    ``(d + eps) / fs_hz``.  This is exact for any relative degree; :func:`discretize_plant` adds
    the roots and the gain.
    """
    if not isinstance(plant, Zpk):
        raise ExportError(f"discretize_plant: expected a Zpk, got {type(plant).__name__}")
    fs = float(fs_hz)
    if not (math.isfinite(fs) and fs > 0):
        raise ExportError(f"discretize_plant: fs_hz={fs_hz!r}: expected a positive sample rate in Hz")
    tau_s = float(plant.delay_s) + float(delay_s)
    if not (math.isfinite(tau_s) and tau_s >= 0):
        raise ExportError(
            f"discretize_plant: total delay {tau_s!r} s (plant {plant.delay_s} + extra {delay_s}): expected >= 0"
        )
    T = 1.0 / fs
    tau = tau_s * fs
    d = int(math.floor(tau))
    eps = tau - d
    if eps < _SNAP:
        eps = 0.0
    elif eps > 1.0 - _SNAP:
        d, eps = d + 1, 0.0
    A, B, C, D = modal_realization(plant)
    n = A.shape[0]
    if n == 0:
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[float(plant.k)]]), d, 0.0
    if eps == 0.0:
        Phi, G0 = _hold_integrals(A, B, T)
        Ad, Bd, Cd, Dd = Phi, G0, C, D
    else:
        Phi, _ = _hold_integrals(A, B, T)
        P1, G0 = _hold_integrals(A, B, (1.0 - eps) * T)
        _, Ie = _hold_integrals(A, B, eps * T)
        G1 = P1 @ Ie
        Ad = np.block([[Phi, G1], [np.zeros((1, n + 1))]])
        Bd = np.vstack([G0, [[1.0]]])
        Cd = np.hstack([C, D])
        Dd = np.zeros((1, 1))
    return Ad, Bd, Cd, Dd, d, float(eps)


def discretize_plant(
    plant: Zpk,
    fs_hz: float,
    *,
    delay_s: float = 0.0,
    hold: str = "zoh",
) -> DiscretePlant:
    """Exact discrete equivalent of ``plant`` behind a hold, sampled at ``fs_hz``.

    Parameters
    ----------
    plant : Zpk
        Proper continuous plant (rad/s roots); its ``delay_s`` is included.
    fs_hz : float
        Sample rate in Hz (the rate of the hold and of the sampler).
    delay_s : float
        Extra delay in seconds added to ``plant.delay_s`` (e.g. the computation delay).
    hold : {"zoh"}
        The hold in front of the plant.

    Returns
    -------
    DiscretePlant
        Roots, gain and the real core state space; ``check_rel_error`` records the self-check.

    Raises
    ------
    ExportError
        Improper plant, bad rate/delay/hold, or a self-check failure (names the error).
    """
    fs = float(fs_hz) if isinstance(fs_hz, (int, float)) else fs_hz
    if hold not in HOLDS:
        raise ExportError(f"discretize_plant: hold={hold!r}: expected one of {HOLDS}")
    A, B, C, D, d, eps = zoh_state_space(plant, fs, delay_s=delay_s)
    if A.shape[0] == 0:
        return DiscretePlant(np.zeros(0, complex), np.zeros(d, complex), float(plant.k), fs, d, 0.0, hold,
                             A, B, C, D)
    pz = np.exp(np.asarray(plant.poles, complex) / fs)
    pz[np.asarray(plant.poles) == 0] = 1.0
    if eps > 0.0:
        pz = np.concatenate([pz, [0.0]])
    z_check = np.exp(1j * np.pi * (np.arange(64) + 0.5) / 64)
    zz, k, err = _zeros_and_gain(A, B, C, D, pz, z_check)
    if not err < _CHECK_TOL:
        msg = (
            f"discretize_plant: the root factors differ from the exact state space by {err:.3g} "
            f"(relative, on the unit circle) for a plant with {len(plant.poles)} poles and "
            f"{len(plant.zeros)} zeros at fs = {fs:g} Hz"
        )
        if not err < _FAIL_TOL:
            raise ExportError(msg + f"; expected < {_FAIL_TOL:g}")
        warnings.warn(msg + "; use the state space (DiscretePlant.ss) where |G_d| is far below its peak",
                      DiscretizationWarning, stacklevel=2)
    poles = np.concatenate([pz, np.zeros(d, complex)])
    return DiscretePlant(np.asarray(zz, complex), poles, float(k), float(fs), d, float(eps), hold, A, B, C, D, err)
