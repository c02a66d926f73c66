"""Second-order sections built directly from z-plane roots (no polynomial expansion).

Rows follow scipy's layout ``[b0, b1, b2, 1, a1, a2]``, so ``scipy.signal.sosfreqz(sos, worN=f,
fs=fs_hz)`` and ``scipy.signal.sosfilt`` use them unchanged.  Compared with
``scipy.signal.zpk2sos`` three things differ:

* every section is formed from its own roots (``a1 = -2 Re p``, ``a2 = |p|^2``), so an integrator
  given as a pole at exactly ``z = 1`` gives ``1 + a1 + a2 == 0`` exactly;
* the gain is distributed across sections (scipy puts all of it in the first one): each section is
  first scaled to unit peak magnitude on a log grid up to Nyquist (an integrator counted by its
  Nyquist gain 1/2), then the remaining gain is split equally, so every section has the same peak
  gain (L-infinity scaling, Jackson 1970) and no section's coefficients are orders of magnitude
  apart from the others;
* pairing and ordering are explicit options.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.errors import ExportError
from nestdesign.lti.zpk import pair_conjugates
from nestdesign.units import TWO_PI

__all__ = ["zpk_to_sos", "sos_response", "sos_to_zpk", "group_roots", "z_minus_one", "quad_at"]

_PAIRINGS = ("nearest",)
_ORDERS = ("up", "down")


def _split_roots(roots: NDArray[np.complex128], what: str) -> tuple[list[complex], list[float]]:
    """Upper-half complex roots (one per conjugate pair) and real roots."""

    try:
        r = pair_conjugates(roots)
    except ValueError as exc:
        raise ExportError(f"{what}: {exc}; expected complete conjugate pairs") from None
    cplx = [complex(x) for x in r if x.imag > 0]
    reals = [float(x.real) for x in r if x.imag == 0]
    return cplx, reals


def group_roots(
    zeros: ArrayLike, poles: ArrayLike, *, pairing: str = "nearest", order: str = "up"
) -> list[tuple[NDArray[np.complex128], NDArray[np.complex128]]]:
    """Group roots into sections of two poles and two zeros each.

    The caller pads the root lists so that both have the same, even length (``zpk_to_sos`` pads
    with roots at the origin).  Pairing ``"nearest"``: repeatedly take the remaining pole (or
    conjugate pair) closest to the unit circle, add a second real pole nearest to it if it is real,
    and give the section the zeros nearest to that pole, which keeps each section's peak gain
    small.  Ordering ``"up"`` puts sections with poles closest to the unit circle last (scipy's
    choice, lowest noise gain to the output); ``"down"`` reverses it.

    Returns
    -------
    list of (zeros, poles)
        Each a complex array of length 2 (conjugate pairs complete).
    """
    if pairing not in _PAIRINGS:
        raise ExportError(f"pairing={pairing!r}: expected one of {_PAIRINGS}")
    if order not in _ORDERS:
        raise ExportError(f"order={order!r}: expected one of {_ORDERS}")
    zc, zr = _split_roots(np.asarray(zeros, complex), "zeros")
    pc, pr = _split_roots(np.asarray(poles, complex), "poles")
    if 2 * len(zc) + len(zr) != 2 * len(pc) + len(pr) or len(pr) % 2:
        raise ExportError(
            f"group_roots: need equal, even root counts (got {2 * len(zc) + len(zr)} zeros, "
            f"{2 * len(pc) + len(pr)} poles)"
        )
    sections = []
    while pc or pr:
        cand = [(abs(p), 1, i) for i, p in enumerate(pc)] + [(abs(p), 0, i) for i, p in enumerate(pr)]
        _, is_c, i = max(cand)
        if is_c:
            p1 = pc.pop(i)
            sec_p = [p1, p1.conjugate()]
        else:
            p1 = pr.pop(i)
            j = int(np.argmin([abs(q - p1) for q in pr]))
            sec_p = [complex(p1), complex(pr.pop(j))]
        sec_z = _take_zeros(zc, zr, complex(p1))
        sections.append((np.array(sec_z, complex), np.array(sec_p, complex)))
    sections.reverse()  # built closest-to-circle first; "up" wants those last
    if order == "down":
        sections.reverse()
    return sections


def _take_zeros(zc: list[complex], zr: list[float], target: complex) -> list[complex]:
    """Remove and return two zeros (a conjugate pair or two reals) nearest to ``target``."""
    cand = [(abs(z - target), 1, i) for i, z in enumerate(zc)]
    cand += [(abs(z - target), 0, i) for i, z in enumerate(zr)]
    _, is_c, i = min(cand)
    if is_c:
        z = zc.pop(i)
        return [z, z.conjugate()]
    z1 = zr.pop(i)
    j = int(np.argmin([abs(z - target) for z in zr]))
    return [complex(z1), complex(zr.pop(j))]


def _poly2(roots: NDArray[np.complex128]) -> NDArray[np.float64]:
    """``[1, c1, c2]`` of ``(1 - r1 x)(1 - r2 x)`` computed from the roots (exact for z = 1)."""
    r1, r2 = roots
    if r1.imag != 0 and abs(r1 - np.conj(r2)) == 0:
        return np.array([1.0, -2.0 * r1.real, r1.real * r1.real + r1.imag * r1.imag])
    a, b = r1.real, r2.real
    if a == 1.0 or b == 1.0:
        # keep the root at z = 1 exact in floating point: make 1 + other exact, so that
        # 1 + c1 + c2 == 0 holds bit for bit (moves the other root by at most 1.1e-16)
        other = b if a == 1.0 else a
        other = (1.0 + other) - 1.0
        return np.array([1.0, -(1.0 + other), other])
    return np.array([1.0, -(a + b), a * b])


def sos_response(sos: ArrayLike, f_hz: ArrayLike, fs_hz: float) -> NDArray[np.complex128]:
    """Response of second-order sections at ``z = exp(2j pi f / fs)``.

    Parameters
    ----------
    sos : array_like, shape (n, 6)
        Rows ``[b0, b1, b2, a0, a1, a2]``.
    f_hz : array_like
        Frequencies in Hz.
    fs_hz : float
        Sample rate in Hz.
    """
    sos = np.atleast_2d(np.asarray(sos, dtype=float))
    if sos.ndim != 2 or sos.shape[1] != 6:
        raise ExportError(f"sos: expected shape (n, 6), got {sos.shape}")
    theta = TWO_PI * np.asarray(f_hz, dtype=float) / float(fs_hz)
    e = z_minus_one(theta)
    h = np.ones(e.shape, dtype=complex)
    for b0, b1, b2, a0, a1, a2 in sos:
        h = h * (quad_at(b0, b1, b2, e) / quad_at(a0, a1, a2, e))
    return h


def z_minus_one(theta: ArrayLike) -> NDArray[np.complex128]:
    """``exp(j theta) - 1`` without cancellation: ``2j sin(theta/2) exp(j theta/2)``."""
    t = np.asarray(theta, dtype=float)
    return 2j * np.sin(0.5 * t) * np.exp(0.5j * t)


def quad_at(c0: float, c1: float, c2: float, e: NDArray[np.complex128]) -> NDArray[np.complex128]:
    """``(c0 + c1/z + c2/z^2)`` at ``z = 1 + e``, evaluated around ``z = 1``.

    ``z^2 (c0 + c1/z + c2/z^2) = c0 e^2 + (2 c0 + c1) e + (c0 + c1 + c2)``: for roots near
    ``z = 1`` (low corners at a high rate) the small sums ``2 + a1`` and ``1 + a1 + a2`` are formed
    once, exactly when Sterbenz applies, instead of cancelling at every frequency.
    """
    z = 1.0 + e
    return (c0 * e * e + (2.0 * c0 + c1) * e + ((c0 + c1) + c2)) / (z * z)


def _peak_grid(fs_hz: float) -> NDArray[np.float64]:
    return np.geomspace(fs_hz * 1e-7, 0.5 * fs_hz, 400)


def zpk_to_sos(
    zeros_z: ArrayLike,
    poles_z: ArrayLike,
    k: float,
    *,
    pairing: str = "nearest",
    order: str = "up",
    fs_hz: float = 1.0,
) -> NDArray[np.float64]:
    """Second-order sections from z-plane zeros, poles and gain.

    Parameters
    ----------
    zeros_z, poles_z : array_like of complex
        z-plane roots of ``H(z) = k * prod(z - z_i) / prod(z - p_j)``.  More zeros than poles
        (non-causal) is an error; fewer zeros are padded with zeros at ``z = 0`` (pure delays).
    k : float
        Gain of the form above.
    pairing, order : str
        See :func:`group_roots`.
    fs_hz : float
        Only sets the frequency grid used to distribute the gain (the result does not depend on
        it for a fixed ``f / fs``); keyword for clarity.

    Returns
    -------
    ndarray, shape (n, 6)
        Rows ``[b0, b1, b2, 1, a1, a2]`` with the gain spread evenly (equal peak gain per section).
    """
    z = np.atleast_1d(np.asarray(zeros_z, dtype=complex))
    p = np.atleast_1d(np.asarray(poles_z, dtype=complex))
    if len(z) > len(p):
        raise ExportError(
            f"zpk_to_sos: {len(z)} zeros > {len(p)} poles is non-causal; expected a proper controller"
        )
    if not np.isfinite(k) or k == 0:
        raise ExportError(f"zpk_to_sos: gain k={k!r}; expected a finite non-zero number")
    n_delay = len(p) - len(z)  # excess poles: realised as leading zeros of the numerator (b0 = 0)
    z = np.concatenate([z, np.zeros(n_delay, complex)])
    if len(p) % 2:
        z, p = np.append(z, 0.0), np.append(p, 0.0)
    if len(p) == 0:
        return np.array([[float(k), 0.0, 0.0, 1.0, 0.0, 0.0]])
    sections = group_roots(z, p, pairing=pairing, order=order)
    grid = _peak_grid(fs_hz)
    rows, log_scale = [], 0.0
    zi = np.exp(-1j * TWO_PI * grid / fs_hz)
    for sz, sp in sections:
        row = np.concatenate([_poly2(sz), _poly2(sp)])
        # integrators (poles at z = 1) are measured by their gain at Nyquist, |1/(1 - 1/z)| = 1/2,
        # so that their unbounded DC gain does not push the gain into the other sections
        n_int = int(np.sum(sp == 1.0))
        h = sos_response(row[None, :], grid, fs_hz) * ((1.0 - zi) / 2.0) ** n_int
        peak = float(np.max(np.abs(h)))
        if not np.isfinite(peak) or peak == 0:
            peak = 1.0
        row[:3] /= peak
        log_scale += np.log(peak)
        rows.append(row)
    sos = np.array(rows)
    # gain of the normalised cascade: k * prod(peak); spread its magnitude, sign on the first row
    log_rest = np.log(abs(k)) + log_scale
    sos[:, :3] *= np.exp(log_rest / len(sos))
    sos[0, :3] *= np.sign(k)
    _shift_origin_zeros(sos, n_delay)
    return sos + 0.0  # no negative zeros in exported text


def _shift_origin_zeros(sos: NDArray[np.float64], n: int) -> None:
    """Turn ``n`` padded zeros at z = 0 into numerator delays (``[b0, b1, 0] -> [0, b0, b1]``).

    A padded zero at the origin multiplies the cascade by ``z``; shifting the numerator by one
    ``z^-1`` removes it, so the rows describe ``k prod(z - z_i) / prod(z - p_j)`` with its true
    relative degree (a strictly proper controller has an inherent delay).
    """
    for row in sos[::-1]:
        while n and row[2] == 0 and (row[0] != 0 or row[1] != 0):
            row[:3] = [0.0, row[0], row[1]]
            n -= 1
    if n:  # pragma: no cover - padding always leaves origin zeros to shift
        raise ExportError(f"zpk_to_sos: could not place {n} delay(s) in the sections")


def sos_to_zpk(sos: ArrayLike) -> tuple[NDArray[np.complex128], NDArray[np.complex128], float]:
    """z-plane zeros, poles and gain of a cascade (roots of each quadratic; origin roots dropped).

    The gain is that of ``k * prod(z - z_i) / prod(z - p_j)`` after removing common roots at the
    origin, i.e. the product of the ``b0`` (``a0 = 1`` assumed after normalisation).
    """
    sos = np.atleast_2d(np.asarray(sos, dtype=float))
    zs, ps, k = [], [], 1.0
    for b0, b1, b2, a0, a1, a2 in sos:
        b = np.trim_zeros(np.array([b0, b1, b2]), "f")
        if b.size == 0 or a0 == 0:
            raise ExportError(f"sos_to_zpk: section with b={[b0, b1, b2]}, a0={a0}; expected non-zero")
        # (b0 + b1/z + b2/z^2) / (a0 + a1/z + a2/z^2): leading zero b's are delays (fewer zeros)
        k *= b[0] / a0
        zs.extend(np.roots(b / b[0]) if b.size > 1 else [])
        ps.extend(np.roots([1.0, a1 / a0, a2 / a0]))
    zs_a, ps_a = np.array(zs, complex), np.array(ps, complex)
    nz0, np0 = int(np.sum(zs_a == 0)), int(np.sum(ps_a == 0))
    common = min(nz0, np0)
    zs_a = np.concatenate([zs_a[zs_a != 0], np.zeros(nz0 - common, complex)])
    ps_a = np.concatenate([ps_a[ps_a != 0], np.zeros(np0 - common, complex)])
    return zs_a, ps_a, float(k)
