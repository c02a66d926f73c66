"""Weighted nonlinear least squares on the output error of a zpk + delay model.

The residual is ``log(H_model / H_data) / sigma`` split into its real part (log-magnitude error)
and imaginary part (phase error, wrapped into (-pi, pi]), so decades of dynamic range count
equally and no phase unwrapping of the data is needed.  Parameters (normalised units
``s = 1j w / w0``):

===================  =====================================  ==========================
root kind            stable=True                            stable=False
===================  =====================================  ==========================
real pole            ``p = -exp(u)``                        ``p = u``
complex pole pair    ``p = -exp(u) +- j exp(v)``            ``p = u +- j exp(v)``
real zero            ``z = u`` (either half plane)
complex zero pair    ``z = u +- j exp(v)``
gain                 ``k = sign * exp(g)`` (sign fixed by the initial value)
delay                ``tau_n = t`` (= tau * w0), bounded
===================  =====================================  ==========================

The Jacobian is analytic.  scipy ``least_squares`` (``trf``; ``x_scale='jac'``) does the search.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from nestdesign.fit.vectfit import split_real_complex

__all__ = ["Structure", "NlsResult", "refine", "log_residual", "roots_from_parameters"]

#: Bound of exponent arguments (normalised units: roots within e^+-40 of the band centre).
_EXP_LIM = 40.0
#: Huber threshold of the robust passes (normalised residual modulus).
HUBER_C = 3.0


@dataclass(frozen=True)
class Structure:
    """Root layout of the free part of a model (counts of real roots and complex pairs)."""

    n_real_zeros: int
    n_pair_zeros: int
    n_real_poles: int
    n_pair_poles: int
    fit_delay: bool
    stable: bool
    q_max: float = np.inf  # stable complex poles: Q <= q_max (re = -(e^u + im / (2 q_max)))

    @property
    def n_params(self) -> int:
        """Number of real parameters (gain and delay included)."""
        return (
            self.n_real_zeros
            + 2 * self.n_pair_zeros
            + self.n_real_poles
            + 2 * self.n_pair_poles
            + 1
            + int(self.fit_delay)
        )

    def names(self) -> list[str]:
        """Parameter names in vector order."""
        out = [f"zero_real[{i}]" for i in range(self.n_real_zeros)]
        for i in range(self.n_pair_zeros):
            out += [f"zero_pair[{i}].re", f"zero_pair[{i}].log_im"]
        pr = "log_neg_re" if self.stable else "re"
        out += [f"pole_real[{i}].{pr}" for i in range(self.n_real_poles)]
        for i in range(self.n_pair_poles):
            out += [f"pole_pair[{i}].{pr}", f"pole_pair[{i}].log_im"]
        out.append("log_abs_gain")
        if self.fit_delay:
            out.append("delay_normalised")
        return out


@dataclass
class NlsResult:
    """Outcome of :func:`refine` (normalised units)."""

    zeros: NDArray[np.complex128]
    poles: NDArray[np.complex128]
    k: float
    tau: float
    x: NDArray[np.float64]
    jac: NDArray[np.float64]
    residual: NDArray[np.float64]
    chi2: float
    structure: Structure
    success: bool
    nfev: int
    sigma: NDArray[np.float64]


def _pack(zeros, poles, k, tau, st: Structure) -> NDArray:
    rz, cz = split_real_complex(zeros)
    rp, cp = split_real_complex(poles)
    x: list[float] = list(rz)
    for z in cz:
        x += [z.real, np.log(z.imag)]
    for p in rp:
        x.append(np.log(max(-p, 1e-12)) if st.stable else p)
    c = 0.5 / st.q_max
    for p in cp:
        if st.stable:
            x += [np.log(max(-p.real - c * p.imag, 1e-6 * p.imag, 1e-12)), np.log(p.imag)]
        else:
            x += [p.real, np.log(p.imag)]
    x.append(np.log(abs(k)))
    if st.fit_delay:
        x.append(tau)
    return np.array(x, dtype=float)


def _exp(a):
    return np.exp(np.clip(a, -_EXP_LIM, _EXP_LIM))


def _unpack(x: NDArray, st: Structure):
    i = 0
    zr = x[i : i + st.n_real_zeros].astype(complex)
    i += st.n_real_zeros
    zc = x[i : i + 2 * st.n_pair_zeros : 2] + 1j * _exp(x[i + 1 : i + 2 * st.n_pair_zeros : 2])
    i += 2 * st.n_pair_zeros
    a = x[i : i + st.n_real_poles]
    pr = (-_exp(a) if st.stable else a).astype(complex)
    i += st.n_real_poles
    a = x[i : i + 2 * st.n_pair_poles : 2]
    b = x[i + 1 : i + 2 * st.n_pair_poles : 2]
    im = _exp(b)
    pc = (-(_exp(a) + (0.5 / st.q_max) * im) if st.stable else a) + 1j * im
    i += 2 * st.n_pair_poles
    g = x[i]
    tau = x[i + 1] if st.fit_delay else None
    return zr, zc, pr, pc, g, tau


def _roots(zr, zc, pr, pc):
    zeros = np.concatenate([zr, np.ravel(np.column_stack([zc, np.conj(zc)])) if zc.size else zc])
    poles = np.concatenate([pr, np.ravel(np.column_stack([pc, np.conj(pc)])) if pc.size else pc])
    return zeros, poles


def roots_from_parameters(x: NDArray, st: Structure) -> tuple[NDArray, NDArray, float, float | None]:
    """The free roots, ``log |k|`` and normalised delay of a parameter vector (normalised units).

    Returns ``(zeros, poles, log_abs_gain, tau)`` with conjugate pairs complete; ``tau`` is None
    when the structure fits no delay (the delay was fixed).
    """
    zr, zc, pr, pc, g, tau = _unpack(np.asarray(x, dtype=float), st)
    zeros, poles = _roots(zr, zc, pr, pc)
    return zeros, poles, float(g), None if tau is None else float(tau)


def _wrap(x: NDArray) -> NDArray:
    return (x + np.pi) % (2.0 * np.pi) - np.pi


def log_residual(s: NDArray, log_h: NDArray, zeros, poles, k: float, tau: float) -> NDArray:
    """Complex ``log(H_model) - log(H_data)`` with the imaginary part wrapped into [-pi, pi).

    The model is evaluated as a product of first-order factors and one logarithm per point
    (factors stay within ~1e+-4 in normalised units, so the product cannot overflow for any
    order this package fits); the wrap makes the branch irrelevant.
    """
    z = np.asarray(zeros, dtype=complex)
    roots = np.concatenate([z, np.asarray(poles, dtype=complex)])
    L = _log_misfit(s[:, None] - roots[None, :], z.size, s, log_h, k, tau)
    return L.real + 1j * _wrap(L.imag)


def _log_misfit(diff: NDArray, n_zeros: int, s: NDArray, log_h: NDArray, k: float,
                tau: float) -> NDArray:
    """Unwrapped ``log(H_model) - log(H_data)`` from ``diff = s - root`` (zeros first)."""
    ratio = np.full(s.shape, complex(k))
    if n_zeros:
        ratio = ratio * np.prod(diff[:, :n_zeros], axis=1)
    if diff.shape[1] > n_zeros:
        ratio = ratio / np.prod(diff[:, n_zeros:], axis=1)
    return np.log(ratio) - s * tau - log_h


def refine(
    s: NDArray,
    h: NDArray,
    sigma: NDArray,
    zeros: NDArray,
    poles: NDArray,
    k: float,
    *,
    tau: float = 0.0,
    tau_bounds: tuple[float, float] | None = None,
    stable: bool = True,
    max_nfev: int = 100,
    robust: bool = False,
    tol: float = 1e-9,
    q_max: float | None = None,
) -> NlsResult:
    """Refine a zpk + delay model by weighted output-error NLS.

    Parameters
    ----------
    s, h : ndarray
        Normalised complex frequencies and data.
    sigma : ndarray
        Per-point 1-sigma of each of log|h| and arg h (relative error).
    zeros, poles, k : initial model (normalised units); conjugate pairs complete.
    tau : float
        Initial (or fixed) normalised delay ``tau * w0``.
    tau_bounds : (lo, hi) or None
        Bounds of the normalised delay; ``None`` keeps ``tau`` fixed.
    stable : bool
        Keep every free pole in the open left half-plane.
    q_max : float, optional
        Upper bound on the quality factor of free complex poles (stable fits): a resonance
        narrower than the frequency sampling cannot be identified and only fits noise.
    tol : float
        ``xtol`` = ``ftol`` = ``gtol`` of the solver (loose values screen candidate orders).
    robust : bool
        Huber-type iteratively reweighted passes: points whose normalised residual modulus
        exceeds ``HUBER_C`` get their sigma scaled up to it (outliers such as mains lines in data
        without quality figures).  ``NlsResult.sigma`` holds the final sigma.
    """
    rz, cz = split_real_complex(zeros)
    rp, cp = split_real_complex(poles)
    if stable:
        rp = np.minimum(rp, -1e-9)
        cp = np.where(cp.real >= 0, -np.abs(cp.real) - 1e-9 * np.abs(cp), cp.real) + 1j * cp.imag
    st = Structure(rz.size, cz.size, rp.size, cp.size, tau_bounds is not None, stable,
                   float(q_max) if q_max else np.inf)
    zeros0, poles0 = _roots(rz.astype(complex), cz, rp.astype(complex), cp)
    sign = 1.0 if k >= 0 else -1.0
    log_h = np.log(h)
    sigma = np.asarray(sigma, dtype=float)
    inv_sig = 1.0 / sigma

    nzr, nzc, npr, npc = st.n_real_zeros, st.n_pair_zeros, st.n_real_poles, st.n_pair_poles
    n_zero_cols = nzr + 2 * nzc
    c_q = 0.5 / st.q_max
    cache: dict = {}

    def evaluate(x):
        """Roots and the matrix ``s - root`` (columns: zr, zc, conj zc, pr, pc, conj pc) of
        ``x``, shared by ``fun`` and ``jac`` (LM evaluates both at the same point)."""
        key = x.tobytes()
        if cache.get("key") != key:
            zr, zc, pr, pc, g, t = _unpack(x, st)
            roots = np.concatenate([zr, zc, np.conj(zc), pr, pc, np.conj(pc)])
            cache.update(key=key, zc=zc, pr=pr, pc=pc, g=g, t=tau if t is None else t,
                         diff=s[:, None] - roots[None, :])
        return cache

    def fun(x):
        e = evaluate(x)
        L = _log_misfit(e["diff"], n_zero_cols, s, log_h, sign * _exp(e["g"]), e["t"])
        return np.concatenate([L.real * inv_sig, _wrap(L.imag) * inv_sig])

    def jac(x):
        e = evaluate(x)
        inv = 1.0 / e["diff"]
        J = np.empty((s.size, st.n_params), dtype=complex)
        i = nzr
        J[:, :nzr] = -inv[:, :nzr]
        if nzc:
            u, v = inv[:, nzr : nzr + nzc], inv[:, nzr + nzc : n_zero_cols]
            J[:, i : i + 2 * nzc : 2] = -(u + v)
            J[:, i + 1 : i + 2 * nzc : 2] = -1j * (u - v) * e["zc"].imag[None, :]
            i += 2 * nzc
        o = n_zero_cols
        if npr:
            pr = e["pr"]
            d = pr.real if st.stable else np.ones(npr)
            J[:, i : i + npr] = inv[:, o : o + npr] * d[None, :]
            i += npr
        if npc:
            pc = e["pc"]
            u, v = inv[:, o + npr : o + npr + npc], inv[:, o + npr + npc :]
            if st.stable:  # re = -(e^a + c im): d re/da = re + c im, d re/db = -c im
                J[:, i : i + 2 * npc : 2] = (u + v) * (pc.real + c_q * pc.imag)[None, :]
                J[:, i + 1 : i + 2 * npc : 2] = (1j * (u - v) - c_q * (u + v)) * pc.imag[None, :]
            else:
                J[:, i : i + 2 * npc : 2] = u + v
                J[:, i + 1 : i + 2 * npc : 2] = 1j * (u - v) * pc.imag[None, :]
            i += 2 * npc
        J[:, i] = 1.0
        if st.fit_delay:
            J[:, i + 1] = -s
        J *= inv_sig[:, None]
        return np.concatenate([J.real, J.imag], axis=0)

    def model(x):
        zr, zc, pr, pc, g, t = _unpack(x, st)
        return zr, zc, pr, pc, g, (tau if t is None else t)

    x0 = _pack(zeros0, poles0, k, tau, st)
    lo = np.full(x0.size, -np.inf)
    hi = np.full(x0.size, np.inf)
    if st.fit_delay:
        lo[-1], hi[-1] = tau_bounds
        x0[-1] = float(np.clip(x0[-1], lo[-1], hi[-1]))
    # Levenberg-Marquardt (MINPACK); see _solve for the delay bounds.
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        sol = _solve(fun, jac, x0, lo, hi, st.fit_delay, max_nfev, tol)
        for _ in range(3 if robust else 0):
            n = s.size
            mod = np.hypot(sol.fun[:n], sol.fun[n:]) * sigma * inv_sig  # |r| in units of sigma
            scale = np.maximum(1.0, mod / HUBER_C)
            if np.all(scale == 1.0):
                break
            inv_sig = inv_sig / scale
            sol = _solve(fun, jac, sol.x, lo, hi, st.fit_delay, max_nfev, tol)
    zr, zc, pr, pc, g, t = model(sol.x)
    ze, po = _roots(zr, zc, pr, pc)
    return NlsResult(
        zeros=ze,
        poles=po,
        k=float(sign * _exp(g)),
        tau=float(t),
        x=sol.x,
        jac=sol.jac,
        residual=sol.fun,
        chi2=float(sol.fun @ sol.fun),
        structure=st,
        success=bool(sol.success),
        nfev=int(sol.nfev),
        sigma=1.0 / inv_sig,
    )


def _solve(fun, jac, x0, lo, hi, bounded_delay: bool, max_nfev: int, tol: float):
    """Levenberg-Marquardt; when its optimum leaves the delay bounds, the delay is held at the
    violated bound and LM re-run on the other parameters (the active-set solution of the one
    bound constraint; several times cheaper than the bounded trust-region solver)."""
    sol = least_squares(fun, x0, jac=jac, method="lm", x_scale="jac", max_nfev=max_nfev,
                        xtol=tol, ftol=tol, gtol=tol)
    if not bounded_delay or lo[-1] <= sol.x[-1] <= hi[-1]:
        return sol
    t = float(np.clip(sol.x[-1], lo[-1], hi[-1]))
    starts = [x0[:-1]] + ([sol.x[:-1]] if np.all(np.isfinite(sol.x)) else [])
    cost = [float(np.sum(fun(np.append(y, t)) ** 2)) for y in starts]
    start = starts[int(np.nanargmin(cost))] if np.any(np.isfinite(cost)) else x0[:-1]
    sub = least_squares(lambda y: fun(np.append(y, t)), start,
                        jac=lambda y: jac(np.append(y, t))[:, :-1], method="lm", x_scale="jac",
                        max_nfev=max_nfev, xtol=tol, ftol=tol, gtol=tol)
    x = np.append(sub.x, t)
    sub.x, sub.jac, sub.nfev = x, jac(x), sol.nfev + sub.nfev
    return sub
