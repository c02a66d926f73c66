"""Linear initialisation kernels on frequency-normalised data (pure functions of arrays).

* :func:`vectfit_poles` -- relaxed vector fitting (Gustavsen & Semlyen 1999; Gustavsen 2006):
  Sanathanan-Koerner-type pole relocation in a real partial-fraction basis of the current poles.
  The new poles are the eigenvalues of ``A - b c~^T / d~``; no monomial Vandermonde is formed.
* :func:`numerator_for_poles` -- with the poles fixed, the numerator of degree ``nz`` by weighted
  linear least squares in a Newton basis ``pi_k(s) = prod_{j<=k} (s + |p_j|)`` divided by the pole
  polynomial (products of first-order factors, so wide spans stay well conditioned); its roots are
  the eigenvalues of the Newton comrade matrix.

All arrays are in normalised units: ``s = 1j * w / w0``.  ``h`` is the target response and
``wt`` the real per-point weight of the complex equation (1 / (|h| sigma) for a relative fit).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

__all__ = ["starting_poles", "vectfit_poles", "numerator_for_poles", "split_real_complex"]


def split_real_complex(poles: NDArray, tol: float = 1e-9) -> tuple[NDArray, NDArray]:
    """Return (real poles as float array, upper-half-plane members of complex pairs)."""
    p = np.asarray(poles, dtype=complex)
    is_real = np.abs(p.imag) <= tol * np.maximum(np.abs(p), 1e-300)
    return p[is_real].real.copy(), p[~is_real & (p.imag > 0)].copy()


def starting_poles(n: int, x_min: float, x_max: float) -> NDArray[np.complex128]:
    """Log-spaced, lightly damped starting poles (``-b/100 +- jb``) over [x_min, x_max]; one real if n odd."""
    n_pairs = n // 2
    out: list[complex] = []
    if n_pairs:
        b = np.geomspace(x_min, x_max, n_pairs)
        for bi in b:
            out.extend([complex(-bi / 100.0, bi), complex(-bi / 100.0, -bi)])
    if n % 2:
        out.append(complex(-np.sqrt(x_min * x_max), 0.0))
    return np.array(out, dtype=complex)


def _basis(s: NDArray, real_p: NDArray, cplx_p: NDArray) -> NDArray[np.complex128]:
    """Real partial-fraction basis: 1/(s-a) per real pole; (1/(s-p) + 1/(s-p*), j/(s-p) - j/(s-p*))."""
    cols = [1.0 / (s - a) for a in real_p]
    for p in cplx_p:
        u, v = 1.0 / (s - p), 1.0 / (s - np.conj(p))
        cols.extend([u + v, 1j * u - 1j * v])
    if not cols:
        return np.zeros((s.size, 0), dtype=complex)
    return np.column_stack(cols)


def _realisation(real_p: NDArray, cplx_p: NDArray) -> tuple[NDArray, NDArray]:
    """State matrix A and input vector b whose c^T (sI - A)^{-1} b reproduces the basis."""
    n = real_p.size + 2 * cplx_p.size
    A = np.zeros((n, n))
    b = np.zeros(n)
    i = 0
    for a in real_p:
        A[i, i] = a
        b[i] = 1.0
        i += 1
    for p in cplx_p:
        A[i : i + 2, i : i + 2] = [[p.real, p.imag], [-p.imag, p.real]]
        b[i] = 2.0
        i += 2
    return A, b


def _stack(m: NDArray) -> NDArray[np.float64]:
    return np.concatenate([m.real, m.imag], axis=0)


def vectfit_poles(
    s: NDArray,
    h: NDArray,
    wt: NDArray,
    n_poles: int,
    *,
    proper: bool = True,
    stable: bool = True,
    n_iter: int = 30,
    tol: float = 1e-6,
    init: NDArray | None = None,
) -> NDArray[np.complex128]:
    """Relocate ``n_poles`` poles by relaxed vector fitting.

    Parameters
    ----------
    s, h, wt : ndarray
        Normalised complex frequencies (``1j*w/w0``), response and real row weights.
    n_poles : int
        Number of poles (0 returns an empty array).
    proper : bool
        Include a constant term (numerator degree = ``n_poles``); otherwise strictly proper.
    stable : bool
        Reflect right-half-plane poles into the left half-plane after every relocation.
    n_iter, tol : int, float
        Iteration cap and relative pole-change tolerance.
    init : ndarray, optional
        Starting poles (default :func:`starting_poles` over the data span).

    Returns
    -------
    ndarray of complex
        Poles in normalised units, conjugate pairs complete.
    """
    if n_poles == 0:
        return np.zeros(0, dtype=complex)
    x = np.abs(s.imag)
    poles = starting_poles(n_poles, x.min(), x.max()) if init is None else np.asarray(init, complex)
    wt = np.asarray(wt, dtype=float)
    n_s = s.size
    for _ in range(n_iter):
        real_p, cplx_p = split_real_complex(poles)
        phi = _basis(s, real_p, cplx_p)
        n = phi.shape[1]
        ones = np.ones((n_s, 1))
        num_cols = [phi, ones] if proper else [phi]
        left = np.column_stack(num_cols) * wt[:, None]
        right = -np.column_stack([phi, ones]) * (h * wt)[:, None]
        M = _stack(np.column_stack([left, right]))
        # relaxation row: Re sum_k sigma(s_k) = n_s (keeps the trivial solution out)
        relax = np.concatenate([np.zeros(left.shape[1]), np.sum(phi.real, axis=0), [n_s]])
        scale = np.linalg.norm(M) / n_s
        M = np.vstack([M, scale * relax])
        rhs = np.zeros(M.shape[0])
        rhs[-1] = scale * n_s
        col = np.linalg.norm(M, axis=0)
        col[col == 0] = 1.0
        sol = sla.lstsq(M / col, rhs, lapack_driver="gelsy", check_finite=False)[0] / col
        c_sig = sol[left.shape[1] : left.shape[1] + n]
        d_sig = sol[-1]
        if abs(d_sig) < 1e-8:
            d_sig = 1e-8 if d_sig >= 0 else -1e-8
        A, b = _realisation(real_p, cplx_p)
        new = np.linalg.eigvals(A - np.outer(b, c_sig) / d_sig)
        if stable:
            new = np.where(new.real > 0, -new.real + 1j * new.imag, new)
        new = _tidy(new)
        change = np.max(np.abs(np.sort_complex(new) - np.sort_complex(poles)) / np.maximum(np.abs(new), 1e-12)) if new.size == poles.size else np.inf
        poles = new
        if change < tol:
            break
    return poles


def _tidy(p: NDArray) -> NDArray[np.complex128]:
    """Force exact conjugate symmetry and give exactly-zero poles a tiny negative real part."""
    p = np.asarray(p, dtype=complex)
    real_p, cplx_p = split_real_complex(p, tol=1e-7)
    out = list(real_p.astype(complex))
    for q in cplx_p:
        out.extend([q, np.conj(q)])
    # eigenvalues of real matrices come in pairs; a stray odd count is counted as real
    while len(out) < p.size:
        out.append(complex(p[np.argmin(np.abs(p.imag))].real, 0.0))
    arr = np.array(out[: p.size], dtype=complex)
    arr = np.where(np.abs(arr) == 0, -1e-9 + 0j, arr)
    return arr


def numerator_for_poles(
    s: NDArray, h: NDArray, wt: NDArray, poles: NDArray, nz: int
) -> tuple[NDArray[np.complex128], float]:
    """Weighted LS numerator of degree ``nz`` for fixed ``poles``; returns (zeros, gain).

    The model is ``k * prod(s - z) / prod(s - p)`` in normalised units.
    """
    poles = np.asarray(poles, dtype=complex)
    inv_den = np.ones(s.shape, dtype=complex)
    for p in poles:
        inv_den = inv_den / (s - p)
    nodes = -np.sort(np.abs(poles))
    if nodes.size < nz:  # more zeros than poles: extra nodes log-spaced over the data
        extra = -np.geomspace(np.abs(s).min(), np.abs(s).max(), nz - nodes.size)
        nodes = np.concatenate([nodes, extra])
    nodes = nodes[:nz]
    cols = []
    pi_k = np.ones(s.shape, dtype=complex)
    for k in range(nz + 1):
        cols.append(pi_k * inv_den)
        if k < nz:
            pi_k = pi_k * (s - nodes[k])
    B = np.column_stack(cols) * wt[:, None]
    M = _stack(B)
    rhs = _stack((h * wt)[:, None])[:, 0]
    col = np.linalg.norm(M, axis=0)
    col[col == 0] = 1.0
    c = sla.lstsq(M / col, rhs, lapack_driver="gelsy", check_finite=False)[0] / col
    k_lead = float(c[-1])
    if nz == 0:
        return np.zeros(0, dtype=complex), k_lead
    if k_lead == 0.0:
        k_lead = 1e-300
    C = np.zeros((nz, nz))
    for i in range(nz):
        C[i, i] = nodes[i]
        if i + 1 < nz:
            C[i, i + 1] = 1.0
    C[nz - 1, :] -= c[:nz] / k_lead
    zeros = _tidy(np.linalg.eigvals(C))
    return zeros, k_lead
