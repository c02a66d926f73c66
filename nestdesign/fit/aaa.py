"""Weighted AAA (adaptive Antoulas-Anderson) rational approximation: a start for the NLS.

Nakatsukasa, Sete & Trefethen 2018 (SIAM J. Sci. Comput. 40(3):A1494): a barycentric rational
``r(s) = sum_j w_j f_j / (s - z_j) / sum_j w_j / (s - z_j)`` whose support points ``z_j`` are
chosen greedily where the error is largest, the weights ``w`` being the smallest right singular
vector of the Loewner matrix.  Two changes make it a start for a *weighted* fit of a real
system:

* every row of the Loewner matrix and the greedy error are scaled by the per-point weight
  ``1 / (|h| sigma)`` (the relative error in units of the noise), and the iteration stops as soon
  as the weighted rms error per quadrature reaches 1 -- the noise floor -- so AAA never
  interpolates the noise;
* support points are added in conjugate pairs (``s`` and ``conj(s)``, with the data at ``-jw``
  being ``conj(h)``), so the approximant is real-symmetric and its roots come in exact pairs.

Roots are eigenvalues of the arrowhead pencil; Froissart doublets (a pole and a zero closer
than :data:`DOUBLET_TOL` relative), roots far outside the band (folded into the gain) and, for
stable fits, right-half-plane poles (reflected) are cleaned before the result is handed on.
All quantities are in normalised units ``s = 1j w / w0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

__all__ = ["AaaModel", "aaa_fit", "DOUBLET_TOL"]

#: A pole and a zero closer than this (relative to their modulus) cancel (Froissart doublet).
DOUBLET_TOL = 1e-3
#: Roots beyond this factor outside the data's |s| range are folded into the gain.
FAR = 1e3


@dataclass(frozen=True)
class AaaModel:
    """A cleaned AAA approximant as zpk (normalised units) and its weighted rms error."""

    zeros: NDArray[np.complex128]
    poles: NDArray[np.complex128]
    k: float
    wrms: float
    n_support: int


def _pencil_roots(z: NDArray, w: NDArray) -> NDArray:
    m = z.size
    E = np.zeros((m + 1, m + 1), dtype=complex)
    E[0, 1:] = w
    E[1:, 0] = 1.0
    E[1:, 1:] = np.diag(z)
    B = np.eye(m + 1, dtype=complex)
    B[0, 0] = 0.0
    ev = sla.eigvals(E, B)
    return ev[np.isfinite(ev)]


def _real_pairs(r: NDArray, tol: float = 1e-6) -> NDArray:
    """Force conjugate symmetry: real roots made real, complex ones paired by their upper member."""
    r = np.asarray(r, dtype=complex)
    is_real = np.abs(r.imag) <= tol * np.maximum(np.abs(r), 1e-300)
    up = r[~is_real & (r.imag > 0)]
    real = r[is_real].real.astype(complex)
    n_pairs = (r.size - real.size) // 2
    up = up[np.argsort(-np.abs(up.imag))][:n_pairs]
    return np.concatenate([real, np.ravel(np.column_stack([up, up.conj()]))]) if up.size else real


def _clean(zeros: NDArray, poles: NDArray, x_lo: float, x_hi: float, stable: bool):
    """Drop doublets, fold far roots into the gain factor, reflect RHP poles; returns
    (zeros, poles, gain factor)."""
    zeros, poles = list(zeros), list(poles)
    changed = True
    while changed and zeros and poles:
        changed = False
        d = np.abs(np.subtract.outer(np.array(zeros), np.array(poles)))
        i, j = np.unravel_index(int(np.argmin(d)), d.shape)
        if d[i, j] < DOUBLET_TOL * max(abs(poles[j]), 1e-300):
            zeros.pop(i)
            poles.pop(j)
            changed = True
    fac = 1.0 + 0j
    z_keep, p_keep = [], []
    for z in zeros:
        if abs(z) > FAR * x_hi:
            fac *= -z
        elif abs(z) < x_lo / FAR:
            z_keep.append(0.0j)
        else:
            z_keep.append(z)
    for p in poles:
        if abs(p) > FAR * x_hi:
            fac /= -p
        else:
            p_keep.append(complex(-abs(p.real), p.imag) if stable and p.real > 0 else p)
    return np.array(z_keep, complex), np.array(p_keep, complex), fac


def aaa_fit(s: NDArray, h: NDArray, wt: NDArray, *, max_pairs: int = 10, stable: bool = True,
            target: float = 1.0) -> AaaModel:
    """Weighted, conjugate-symmetric AAA of ``h`` on ``s``; see the module docstring.

    Parameters
    ----------
    s, h : ndarray
        Normalised frequencies ``1j w / w0`` and data.
    wt : ndarray
        Real weights of the complex equation (``1 / (|h| sigma)`` for a relative fit).
    max_pairs : int
        At most this many conjugate support pairs (rational degree ``2 * max_pairs - 1``).
    stable : bool
        Reflect right-half-plane poles.
    target : float
        Stop when the weighted rms error per quadrature falls to this (1 = the noise floor)
        widened by the chi-square acceptance ``sqrt(1 + 3 sqrt(1 / n))`` for ``n`` points.

    Returns
    -------
    AaaModel
    """
    Z = np.concatenate([s, np.conj(s)])
    F = np.concatenate([h, np.conj(h)])
    W = np.concatenate([wt, wt])
    n = s.size
    sup: list[int] = []
    R = np.full(F.shape, np.average(F, weights=W**2))
    best = None
    for _ in range(min(max_pairs, max(1, (n - 1) // 2))):
        err = W * np.abs(F - R)
        err[sup] = 0.0
        j = int(np.argmax(err[:n]))
        sup += [j, j + n]
        mask = np.ones(Z.size, bool)
        mask[sup] = False
        zj, fj = Z[sup], F[sup]
        C = 1.0 / (Z[mask][:, None] - zj[None, :])
        A = (F[mask][:, None] * C - C * fj[None, :]) * W[mask][:, None]
        _, _, vh = np.linalg.svd(A, full_matrices=False)
        w = vh[-1].conj()
        N, D = C @ (w * fj), C @ w
        R = F.copy()
        R[mask] = N / D
        # per quadrature, like sigma: complex noise of sigma per part has rms modulus sqrt(2)
        wrms = float(np.sqrt(0.5 * np.mean((W * np.abs(F - R))[:n] ** 2)))
        best = (wrms, zj.copy(), fj.copy(), w.copy())
        if wrms <= target * np.sqrt(1.0 + 3.0 * np.sqrt(1.0 / n)):
            break
    wrms, zj, fj, w = best
    poles = _real_pairs(_pencil_roots(zj, w))
    zeros = _real_pairs(_pencil_roots(zj, w * fj))
    x = np.abs(s)
    zeros, poles, _ = _clean(zeros, poles, float(x.min()), float(x.max()), stable)
    # real gain by weighted linear least squares against the monic model
    mono = np.ones(s.shape, complex)
    for z in zeros:
        mono = mono * (s - z)
    for p in poles:
        mono = mono / (s - p)
    w2 = wt**2
    den = float(np.sum(w2 * np.abs(mono) ** 2))
    k = float(np.real(np.sum(w2 * np.conj(mono) * h))) / den if den > 0 else 0.0
    k = k if k != 0 and np.isfinite(k) else 1.0
    return AaaModel(zeros, poles, k, wrms, len(zj))
