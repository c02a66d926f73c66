"""Continuous-to-discrete conversion (c2d) of a compensator.

Methods (``discretize(zpk, fs_hz, method)``):

``"tustin_prewarp"`` (default)
    bilinear map ``s = c (z - 1) / (z + 1)`` with ``c = w0 / tan(w0 T / 2)``, ``w0 = 2 pi
    prewarp_hz``; the response at ``prewarp_hz`` (use the loop UGF) is exact.
``"tustin"``
    the same with ``c = 2 / T``.
``"matched"``
    pole-zero mapping ``z = exp(s T)``; zeros at infinity go to ``z = -1``; the gain matches the
    low-frequency asymptote ``k s^n`` (n = zeros minus poles at ``s = 0``), so the DC gain is
    right and integrators / differentiators are handled (python-control's ``matched`` gets both
    wrong, issues #950 and #1241).
``"zoh"``
    step-invariant (zero-order-hold) equivalent: state-space cascade, matrix exponential, zeros
    from the Rosenbrock pencil, poles ``exp(p T)``.

In every method a pole at ``s = 0`` becomes a pole at exactly ``z = 1.0``, which the SOS builder
keeps exact.  The discrete controller is the controller alone (no computation delay, no hold);
:func:`nestdesign.analysis.sampled.sampled_loop_response` adds those for loop analysis.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from nestdesign.errors import ExportError
from nestdesign.lti.sos import sos_response, sos_to_zpk, zpk_to_sos
from nestdesign.lti.zpk import Zpk, pair_conjugates, zpk_response_z
from nestdesign.units import TWO_PI

__all__ = ["METHODS", "DiscreteController", "discretize"]

METHODS = ("tustin_prewarp", "tustin", "matched", "zoh")


@dataclass(frozen=True)
class DiscreteController:
    """A discrete-time controller: z-plane zpk, its SOS realisation and how it was made.

    Attributes
    ----------
    zeros_z, poles_z : ndarray of complex
        Roots of ``H(z) = k * prod(z - z_i) / prod(z - p_j)``.
    k : float
        Gain of that form.
    fs_hz : float
        Sample rate in Hz.
    method : str
        Discretisation method (one of :data:`METHODS`, or ``"sos"`` when built from coefficients).
    prewarp_hz : float or None
        Prewarp frequency (``"tustin_prewarp"`` only).
    sos : ndarray, shape (n, 6)
        ``[b0, b1, b2, 1, a1, a2]`` rows, gain distributed, integrators at ``z = 1`` exact.
    """

    zeros_z: NDArray[np.complex128]
    poles_z: NDArray[np.complex128]
    k: float
    fs_hz: float
    method: str
    prewarp_hz: float | None
    sos: NDArray[np.float64] = field(repr=False)

    def response(self, f_hz: ArrayLike) -> NDArray[np.complex128]:
        """Controller response at ``z = exp(2j pi f / fs)`` (product of root factors)."""
        return zpk_response_z(self.zeros_z, self.poles_z, self.k, f_hz, self.fs_hz)

    def sos_response(self, f_hz: ArrayLike) -> NDArray[np.complex128]:
        """Response of the exported SOS rows (equals :meth:`response` to rounding)."""
        return sos_response(self.sos, f_hz, self.fs_hz)

    @classmethod
    def from_sos(cls, sos: ArrayLike, fs_hz: float, *, method: str = "sos",
                 prewarp_hz: float | None = None) -> "DiscreteController":
        """Wrap existing SOS rows (e.g. a quantised or read-back set) as a controller."""

        sos = np.atleast_2d(np.asarray(sos, dtype=float))
        z, p, k = sos_to_zpk(sos)
        return cls(z, p, k, float(fs_hz), method, prewarp_hz, sos)


def _check_fs(fs_hz: float) -> float:
    fs = float(fs_hz)
    if not np.isfinite(fs) or fs <= 0:
        raise ExportError(f"fs_hz={fs_hz!r}: expected a positive sample rate in Hz")
    return fs


def _bilinear(zpk: Zpk, c: float) -> tuple[NDArray, NDArray, float]:
    """Map roots with ``s = c (z-1)/(z+1)``: ``z_i = (c + s_i)/(c - s_i)``, gain from the factors."""
    for r in np.concatenate([zpk.zeros, zpk.poles]):
        if abs(c - r) <= 1e-12 * c:
            raise ExportError(f"tustin: root {r} rad/s maps to z = infinity (c = {c} rad/s)")
    zz = (c + zpk.zeros) / (c - zpk.zeros)
    pz = (c + zpk.poles) / (c - zpk.poles)
    k = zpk.k * np.prod(c - zpk.zeros) / np.prod(c - zpk.poles)
    # s = 0 must land on z = 1 exactly (it does: (c + 0)/(c - 0)); force it against -0.0 noise
    zz[zpk.zeros == 0] = 1.0
    pz[zpk.poles == 0] = 1.0
    extra = len(zpk.poles) - len(zpk.zeros)
    zz = np.concatenate([zz, -np.ones(extra)])
    return zz, pz, float(np.real(k))


def _matched(zpk: Zpk, T: float) -> tuple[NDArray, NDArray, float]:
    zz = np.exp(zpk.zeros * T)
    pz = np.exp(zpk.poles * T)
    zz[zpk.zeros == 0] = 1.0
    pz[zpk.poles == 0] = 1.0
    extra = len(zpk.poles) - len(zpk.zeros)
    zz = np.concatenate([zz, -np.ones(extra)])
    # low-frequency asymptote: C(s) ~ k prod(-z') / prod(-p') s^n, and (z - 1) ~ s T near z = 1
    zc, pc = zpk.zeros[zpk.zeros != 0], zpk.poles[zpk.poles != 0]
    n = int(np.sum(zpk.zeros == 0)) - int(np.sum(zpk.poles == 0))
    cont = zpk.k * np.prod(-zc) / np.prod(-pc)
    zd, pd = zz[zz != 1.0], pz[pz != 1.0]
    disc = np.prod(1.0 - zd) / np.prod(1.0 - pd) * T**n
    return zz, pz, float(np.real(cont / disc))


def _cascade_ss(zpk: Zpk) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Real state-space realisation as a cascade of first/second-order blocks (no high-order poly)."""
    if len(zpk.zeros) > len(zpk.poles):
        raise ExportError(f"zoh: {len(zpk.zeros)} zeros > {len(zpk.poles)} poles; expected proper")
    zs = list(pair_conjugates(zpk.zeros))
    ps = list(pair_conjugates(zpk.poles))
    blocks = []
    while ps:
        bp = [ps.pop(0)]
        if bp[0].imag != 0 or (ps and ps[0].imag == 0):
            bp.append(ps.pop(0))
        bz: list[complex] = []
        if zs and (len(bp) == 2 or zs[0].imag == 0):
            if zs[0].imag != 0:
                bz = [zs.pop(0), zs.pop(0)]
            else:
                bz = [zs.pop(0)]
                if len(bp) == 2 and zs and zs[0].imag == 0:
                    bz.append(zs.pop(0))
        blocks.append((bz, bp))
    if zs:  # complex zero pairs left for blocks that took a single real zero: cannot happen
        raise ExportError("zoh: could not realise zeros as a proper cascade")  # pragma: no cover
    A = np.zeros((0, 0)); B = np.zeros((0, 1)); C = np.zeros((1, 0)); D = np.array([[1.0]])
    for bz, bp in blocks:
        num = np.real(np.poly(bz)) if bz else np.array([1.0])
        den = np.real(np.poly(bp))
        a_i, b_i, c_i, d_i = _tf_ss(num, den)
        n1 = A.shape[0]
        A = np.block([[A, np.zeros((n1, a_i.shape[0]))], [b_i @ C, a_i]])
        B = np.vstack([B, b_i @ D])
        C = np.hstack([d_i @ C, c_i])
        D = d_i @ D
    return A, B, C * zpk.k, D * zpk.k


def _tf_ss(num: NDArray, den: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Controllable canonical form of a proper transfer function of order <= 2."""
    n = len(den) - 1
    num = np.concatenate([np.zeros(n + 1 - len(num)), num])
    d = num[0]
    r = num[1:] - d * den[1:]
    A = np.zeros((n, n))
    A[0, :] = -den[1:]
    if n > 1:
        A[1:, :-1] = np.eye(n - 1)
    B = np.zeros((n, 1)); B[0, 0] = 1.0
    return A, B, r[None, :], np.array([[d]])


def _zoh(zpk: Zpk, T: float) -> tuple[NDArray, NDArray, float]:
    A, B, C, D = _cascade_ss(zpk)
    n = A.shape[0]
    if n == 0:
        return np.zeros(0, complex), np.zeros(0, complex), float(zpk.k)
    M = scipy.linalg.expm(np.block([[A, B], [np.zeros((1, n + 1))]]) * T)
    Ad, Bd = M[:n, :n], M[:n, n:]
    pz = np.exp(zpk.poles * T)
    pz[zpk.poles == 0] = 1.0
    # zeros are invariant under state scaling and under scaling the input column / output row:
    # balance both so that the Rosenbrock pencil is well conditioned
    _, (sc, _) = scipy.linalg.matrix_balance(Ad, permute=False, separate=True)
    Ab, Bb, Cb = Ad / sc[:, None] * sc[None, :], Bd / sc[:, None], C * sc[None, :]
    bn, cn = np.linalg.norm(np.vstack([Bb, D])), np.linalg.norm(np.hstack([Cb, D]))
    ros = np.block([[Ab, Bb / bn], [Cb / cn, D / (bn * cn)]])
    E = np.zeros((n + 1, n + 1)); E[:n, :n] = np.eye(n)
    ev = scipy.linalg.eigvals(ros, E)
    ev = ev[np.isfinite(ev)]
    # generic count of finite zeros of a step-invariant model: n (biproper) or n - 1 (strictly proper)
    n_zeros = n if D[0, 0] != 0 else n - 1
    zz = ev[np.argsort(np.abs(ev))][:n_zeros]
    zz = pair_conjugates(zz, tol=1e-7)
    # gain: evaluate the state space at a point on the unit circle away from the roots
    test = np.exp(1j * np.pi * np.array([0.37, 0.61, 0.83]))
    ks = []
    for z0 in test:
        h = (C @ np.linalg.solve(z0 * np.eye(n) - Ad, Bd) + D)[0, 0]
        ks.append(h * np.prod(z0 - pz) / np.prod(z0 - zz))
    return zz, pz, float(np.real(np.median(np.real(ks))))


def discretize(
    zpk: Zpk,
    fs_hz: float,
    method: str = "tustin_prewarp",
    *,
    prewarp_hz: float | None = None,
    pairing: str = "nearest",
    order: str = "up",
) -> DiscreteController:
    """Discretise a continuous compensator at ``fs_hz``.

    Parameters
    ----------
    zpk : Zpk
        Continuous controller (rad/s roots).  Its ``delay_s`` must be 0: the computation delay
        belongs to the loop (see :func:`sampled_loop_response`), not to the coefficients.
    fs_hz : float
        Sample rate in Hz.
    method : {"tustin_prewarp", "tustin", "matched", "zoh"}
        See the module docstring.
    prewarp_hz : float, optional
        Required for ``"tustin_prewarp"`` (use the loop's UGF); must lie below Nyquist.
    pairing, order : str
        Passed to :func:`nestdesign.sos.zpk_to_sos`.

    Returns
    -------
    DiscreteController
    """
    fs = _check_fs(fs_hz)
    T = 1.0 / fs
    if not isinstance(zpk, Zpk):
        raise ExportError(f"discretize: expected a Zpk, got {type(zpk).__name__}")
    if zpk.delay_s:
        raise ExportError(
            f"discretize: controller has delay_s={zpk.delay_s}; expected 0 (model the computation "
            "delay with computation_delay_samples in the loop)"
        )
    if len(zpk.zeros) > len(zpk.poles):
        raise ExportError(
            f"discretize: {len(zpk.zeros)} zeros > {len(zpk.poles)} poles; expected a proper controller"
        )
    if method not in METHODS:
        raise ExportError(f"method={method!r}: expected one of {METHODS}")
    if method == "tustin_prewarp":
        if prewarp_hz is None:
            raise ExportError("method='tustin_prewarp' needs prewarp_hz (the loop UGF in Hz)")
        pw = float(prewarp_hz)
        if not (0 < pw < 0.5 * fs):
            raise ExportError(f"prewarp_hz={prewarp_hz!r}: expected 0 < prewarp_hz < fs/2 = {0.5 * fs}")
        w0 = TWO_PI * pw
        zz, pz, k = _bilinear(zpk, w0 / np.tan(0.5 * w0 * T))
    elif prewarp_hz is not None:
        raise ExportError(f"prewarp_hz is only used by method='tustin_prewarp', not {method!r}")
    elif method == "tustin":
        zz, pz, k = _bilinear(zpk, 2.0 * fs)
    elif method == "matched":
        zz, pz, k = _matched(zpk, T)
    else:
        zz, pz, k = _zoh(zpk, T)
    sos = zpk_to_sos(zz, pz, k, pairing=pairing, order=order, fs_hz=fs)
    return DiscreteController(
        np.asarray(zz, complex), np.asarray(pz, complex), float(k), fs, method,
        None if prewarp_hz is None else float(prewarp_hz), sos,
    )
