"""Least-squares frequency-response discretisation (``discretize(..., method="lsq")``).

The discrete controller of the same order (as many z-plane zeros and poles as the Tustin map
gives) whose response best matches the continuous compensator ``C`` up to ``f_max_fraction`` of
Nyquist, in the sense of

    minimise  sum_f  w(f) |log(H(e^{j 2 pi f / fs}) / C(j 2 pi f))|^2

(the real part of the log is the gain error in nepers, the imaginary part the phase error in
radians), on 400 log-spaced points from ``1e-4`` of the band edge to the band edge.  The weight
``w(f) = 1 + crossover_weight * exp(-ln(f / f_c)^2 / (2 ln(crossover_width)^2))`` stresses the
loop's crossover band around ``f_c`` (the UGF, else the prewarp frequency), where a phase error
costs margin.  The start is Tustin with prewarping at ``prewarp_hz``; the free parameters are the
gain (log), every real root and every complex pair (log radius, angle) except integrators
(poles at exactly ``z = 1`` stay there, so the DC behaviour is exact).  Above the band (to 0.49
fs, weight ``out_of_band_weight``) and at ``f_c`` itself (weight ``anchor_weight``) the target is
the start's response, the discretisation the loop's sampled-data margins were verified with, so
the crossover, the phase margin and the high-frequency gain margin stay where they were.  Poles are kept inside the
unit circle (radius < ``1 - 1e-12``) and complex pairs on the upper half plane, so the result is a
stable, real controller.  scipy's trust-region reflective ``least_squares`` refines it; if the
refinement does not lower the largest deviation, the start is kept.

Method-of-weighted-residuals fitting of a frequency response is what MATLAB's ``c2d(...,
'least-squares')`` does for the same purpose; this module writes it from the formula above.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from nestdesign.errors import ExportError
from nestdesign.lti.zpk import Zpk, pair_conjugates, zpk_response_z

__all__ = ["LsqFit", "lsq_refine", "LSQ_DEFAULTS"]

#: defaults of the lsq options (``discretize(..., method="lsq", **options)``)
LSQ_DEFAULTS = {"f_max_fraction": 0.1, "crossover_weight": 10.0, "crossover_width": 3.0,
                "out_of_band_weight": 0.0, "anchor_weight": 1.0e4}
_R_MAX = 1.0 - 1e-12


@dataclass(frozen=True)
class LsqFit:
    """Result of :func:`lsq_refine`: the roots and how well they match.

    ``max_dev_db`` / ``max_dev_deg`` are the largest deviations from the continuous design on
    the fit grid (up to ``f_max_hz``); ``start_dev_db`` / ``start_dev_deg`` those of the start.
    """

    zeros_z: NDArray[np.complex128]
    poles_z: NDArray[np.complex128]
    k: float
    f_max_hz: float
    max_dev_db: float
    max_dev_deg: float
    start_dev_db: float
    start_dev_deg: float
    refined: bool


class _Roots:
    """Packing of a root set into real parameters (real roots; complex pairs as log r, angle)."""

    def __init__(self, roots: NDArray[np.complex128], fixed: NDArray[np.bool_]) -> None:
        r = pair_conjugates(roots[~fixed]) if np.any(~fixed) else np.zeros(0, complex)
        self.fixed = roots[fixed]
        self.real = np.real(r[np.abs(r.imag) == 0])
        self.cplx = r[r.imag > 0]

    def pack(self) -> NDArray[np.float64]:
        return np.concatenate([self.real, np.log(np.abs(self.cplx)), np.angle(self.cplx)])

    def bounds(self, is_pole: bool) -> tuple[NDArray, NDArray]:
        n_r, n_c = len(self.real), len(self.cplx)
        rmax = _R_MAX if is_pole else 4.0
        lo = np.concatenate([np.full(n_r, -rmax), np.full(n_c, np.log(1e-9)), np.full(n_c, 1e-9)])
        hi = np.concatenate([np.full(n_r, rmax), np.full(n_c, np.log(rmax)), np.full(n_c, np.pi - 1e-9)])
        return lo, hi

    def size(self) -> int:
        return len(self.real) + 2 * len(self.cplx)

    def dlog(self, x: NDArray[np.float64], z: NDArray[np.complex128]) -> NDArray[np.complex128]:
        """Columns d/dx of ``sum log(z - r)`` over the free roots, shape ``(len(z), size)``."""
        n_r, n_c = len(self.real), len(self.cplx)
        cols = [-1.0 / (z - r) for r in x[:n_r]]
        c = np.exp(x[n_r:n_r + n_c] + 1j * x[n_r + n_c:n_r + 2 * n_c])
        du = [-ci / (z - ci) - np.conj(ci) / (z - np.conj(ci)) for ci in c]
        dth = [-1j * ci / (z - ci) + 1j * np.conj(ci) / (z - np.conj(ci)) for ci in c]
        out = cols + du + dth
        return np.array(out).T if out else np.zeros((len(z), 0), complex)

    def unpack(self, x: NDArray[np.float64]) -> NDArray[np.complex128]:
        n_r, n_c = len(self.real), len(self.cplx)
        re = x[:n_r]
        c = np.exp(x[n_r:n_r + n_c] + 1j * x[n_r + n_c:n_r + 2 * n_c])
        return np.concatenate([self.fixed, re.astype(complex), c, np.conj(c)])


def _deviation(zz: NDArray, pz: NDArray, k: float, f: NDArray, fs: float,
               c: NDArray) -> tuple[float, float]:
    r = zpk_response_z(zz, pz, k, f, fs) / c
    return (float(np.max(np.abs(20 * np.log10(np.abs(r))))),
            float(np.max(np.abs(np.degrees(np.angle(r))))))


def lsq_refine(
    zpk: Zpk,
    fs_hz: float,
    zeros_z: NDArray[np.complex128],
    poles_z: NDArray[np.complex128],
    k: float,
    *,
    crossover_hz: float,
    f_max_fraction: float = LSQ_DEFAULTS["f_max_fraction"],
    crossover_weight: float = LSQ_DEFAULTS["crossover_weight"],
    crossover_width: float = LSQ_DEFAULTS["crossover_width"],
    out_of_band_weight: float = LSQ_DEFAULTS["out_of_band_weight"],
    anchor_weight: float = LSQ_DEFAULTS["anchor_weight"],
) -> LsqFit:
    """Refine a discrete controller ``(zeros_z, poles_z, k)`` towards the continuous ``zpk``.

    Parameters
    ----------
    zpk : Zpk
        Continuous compensator.
    fs_hz : float
    zeros_z, poles_z, k
        Start (Tustin-prewarp roots and gain).
    crossover_hz : float
        Centre of the weighted band (the loop's UGF).
    f_max_fraction : float
        Band edge as a fraction of Nyquist (default 0.1, i.e. ``fs/20``); in (0, 1).
    crossover_weight, crossover_width : float
        Extra weight at the crossover (>= 0) and the band's half-width factor (> 1).
    out_of_band_weight, anchor_weight : float
        Weights of the start's response above the band (100 points to 0.49 fs) and at
        ``crossover_hz`` (one point): they keep the response the loop was verified with where
        the margins are decided.
    """
    import scipy.optimize  # deferred: import cost (~0.2 s; only the lsq design needs it)

    if not 0 < f_max_fraction < 1:
        raise ExportError(f"lsq: f_max_fraction={f_max_fraction!r}: expected 0 < f_max_fraction < 1")
    if crossover_weight < 0 or not crossover_width > 1:
        raise ExportError(f"lsq: crossover_weight={crossover_weight!r} >= 0 and crossover_width="
                          f"{crossover_width!r} > 1 expected")
    if not (np.isfinite(crossover_hz) and crossover_hz > 0):
        raise ExportError(f"lsq: crossover_hz={crossover_hz!r}: expected a positive frequency")
    fs = float(fs_hz)
    f_max = 0.5 * fs * f_max_fraction
    zz0, pz0 = np.asarray(zeros_z, complex), np.asarray(poles_z, complex)
    f_in = np.geomspace(f_max * 1e-4, f_max, 400)
    f_out = np.linspace(2.0 * f_max, 0.49 * fs, 100)
    f_anchor = np.array([crossover_hz]) if crossover_hz < 0.49 * fs else np.zeros(0)
    f = np.concatenate([f_in, f_out, f_anchor])
    start_h = zpk_response_z(zz0, pz0, k, f, fs)
    # targets: the continuous design in the band; above it, and at the crossover, the start
    # (the discretisation the loop was verified with), so the sampled-data margins are kept
    c = np.concatenate([zpk.response(f_in), start_h[len(f_in):]])
    w_in = 1.0 + crossover_weight * np.exp(-np.log(f_in / crossover_hz) ** 2
                                           / (2 * np.log(crossover_width) ** 2))
    w = np.concatenate([w_in, np.full(len(f_out), out_of_band_weight),
                        np.full(len(f_anchor), anchor_weight)])
    sw = np.sqrt(w)
    n_in = len(f_in)
    zs = _Roots(zz0, np.zeros(len(zz0), bool))
    ps = _Roots(pz0, pz0 == 1.0)  # integrators stay exactly at z = 1
    nz = zs.size()
    x0 = np.concatenate([[np.log(abs(k))], zs.pack(), ps.pack()])
    sign = np.sign(k)
    lo_z, hi_z = zs.bounds(False)
    lo_p, hi_p = ps.bounds(True)
    lo = np.concatenate([[-np.inf], lo_z, lo_p])
    hi = np.concatenate([[np.inf], hi_z, hi_p])
    fin = np.isfinite(lo)
    x0[fin] = np.clip(x0[fin], lo[fin] + 1e-15 * np.abs(lo[fin]), hi[fin] - 1e-15 * np.abs(hi[fin]))

    def unpack(x: NDArray) -> tuple[NDArray, NDArray, float]:
        return zs.unpack(x[1:1 + nz]), ps.unpack(x[1 + nz:]), float(sign * np.exp(x[0]))

    def residual(x: NDArray) -> NDArray:
        zz, pz, kk = unpack(x)
        e = np.log(zpk_response_z(zz, pz, kk, f, fs) / c)
        return np.concatenate([sw * e.real, sw * e.imag])

    zf = np.exp(2j * np.pi * f / fs)

    def jacobian(x: NDArray) -> NDArray:
        jz = zs.dlog(x[1:1 + nz], zf)
        jp = -ps.dlog(x[1 + nz:], zf)
        j = np.column_stack([np.ones(len(f), complex), jz, jp]) * sw[:, None]
        return np.vstack([j.real, j.imag])

    start = _deviation(zz0, pz0, k, f_in, fs, c[:n_in])
    cost0 = 0.5 * float(np.sum(residual(x0) ** 2))
    sol = scipy.optimize.least_squares(residual, x0, jac=jacobian, bounds=(lo, hi), method="trf",
                                       x_scale="jac", xtol=1e-12, ftol=1e-12, gtol=1e-12,
                                       max_nfev=500)
    zz, pz, kk = unpack(sol.x)
    dev = _deviation(zz, pz, kk, f_in, fs, c[:n_in])
    # keep the refinement when it lowers the cost without worsening the worst deviation, counted
    # against the 0.1 dB / 1 deg scale the export is judged by
    worst = max(dev[0] / 0.1, dev[1] / 1.0)
    refined = bool(np.isfinite(worst) and sol.cost < cost0
                   and worst <= max(start[0] / 0.1, start[1] / 1.0))
    if not refined:
        zz, pz, kk, dev = zz0, pz0, float(k), start
    zz = pair_conjugates(zz, tol=1e-9)
    pz = pair_conjugates(pz, tol=1e-9)
    pz[np.abs(pz - 1.0) == 0] = 1.0
    return LsqFit(zz, pz, kk, f_max, dev[0], dev[1], start[0], start[1], refined)
