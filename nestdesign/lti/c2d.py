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
``"lsq"``
    least-squares frequency-response fit of the same order (:mod:`nestdesign.lti.c2d_lsq`):
    starts from ``"tustin_prewarp"`` at ``prewarp_hz`` and refines gain and roots so that the
    response matches the continuous design up to ``f_max_fraction`` of Nyquist (default 0.1, i.e.
    fs/20), weighted toward the crossover ``ugf_hz``; integrators stay at ``z = 1``.
``"zoh"``
    step-invariant (zero-order-hold) equivalent, by :func:`nestdesign.lti.plant_c2d.discretize_plant`
    (real modal cascade, matrix exponential, zeros from the Rosenbrock pencil, gain from the
    leading Markov parameter, poles ``exp(p T)``).

In every method a pole at ``s = 0`` becomes a pole at exactly ``z = 1.0``, which the SOS builder
keeps exact.  The discrete controller is the controller alone (no computation delay, no hold);
:func:`nestdesign.analysis.sampled.sampled_loop_response` adds those for loop analysis.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from nestdesign.errors import ExportError
from nestdesign.lti.plant_c2d import discretize_plant
from nestdesign.lti.c2d_lsq import lsq_refine
from nestdesign.lti.discrete import DiscreteController
from nestdesign.lti.sos import zpk_to_sos
from nestdesign.lti.zpk import Zpk, pair_conjugates
from nestdesign.units import TWO_PI

__all__ = ["METHODS", "discretize", "inverse_tustin"]

METHODS = ("tustin_prewarp", "tustin", "matched", "zoh", "lsq")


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


def _zoh(zpk: Zpk, T: float) -> tuple[NDArray, NDArray, float]:
    """Step-invariant equivalent: the plant discretisation (one ZOH implementation)."""
    d = discretize_plant(zpk, 1.0 / T)
    return d.zeros_z, d.poles_z, d.k


def discretize(
    zpk: Zpk,
    fs_hz: float,
    method: str = "tustin_prewarp",
    *,
    prewarp_hz: float | None = None,
    pairing: str = "nearest",
    order: str = "up",
    ugf_hz: float | None = None,
    f_max_fraction: float | None = None,
    crossover_weight: float | None = None,
    crossover_width: float | None = None,
) -> DiscreteController:
    """Discretise a continuous compensator at ``fs_hz``.

    Parameters
    ----------
    zpk : Zpk
        Continuous controller (rad/s roots).  Its ``delay_s`` must be 0: the computation delay
        belongs to the loop (see :func:`sampled_loop_response`), not to the coefficients.
    fs_hz : float
        Sample rate in Hz.
    method : {"tustin_prewarp", "tustin", "matched", "zoh", "lsq"}
        See the module docstring.
    prewarp_hz : float, optional
        Required for ``"tustin_prewarp"`` and ``"lsq"`` (use the loop's UGF); below Nyquist.
    pairing, order : str
        Passed to :func:`nestdesign.sos.zpk_to_sos`.
    ugf_hz, f_max_fraction, crossover_weight, crossover_width : float, optional
        ``"lsq"`` only: centre of the weighted band (default ``prewarp_hz``), band edge as a
        fraction of Nyquist and the crossover weighting (defaults in
        :data:`nestdesign.lti.c2d_lsq.LSQ_DEFAULTS`).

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
    lsq_opts = {k: v for k, v in (("f_max_fraction", f_max_fraction),
                                  ("crossover_weight", crossover_weight),
                                  ("crossover_width", crossover_width)) if v is not None}
    if method != "lsq" and (lsq_opts or ugf_hz is not None):
        given = sorted([*lsq_opts, *(["ugf_hz"] if ugf_hz is not None else [])])
        raise ExportError(f"{', '.join(given)}: only used by method='lsq', not {method!r}")
    if method in ("tustin_prewarp", "lsq"):
        if prewarp_hz is None:
            raise ExportError(f"method={method!r} needs prewarp_hz (the loop UGF in Hz)")
        pw = float(prewarp_hz)
        if not (0 < pw < 0.5 * fs):
            raise ExportError(f"prewarp_hz={prewarp_hz!r}: expected 0 < prewarp_hz < fs/2 = {0.5 * fs}")
        w0 = TWO_PI * pw
        zz, pz, k = _bilinear(zpk, w0 / np.tan(0.5 * w0 * T))
        if method == "lsq":
            fit = lsq_refine(zpk, fs, zz, pz, k, crossover_hz=pw if ugf_hz is None else float(ugf_hz),
                             **lsq_opts)
            zz, pz, k = fit.zeros_z, fit.poles_z, fit.k
    elif prewarp_hz is not None:
        raise ExportError(f"prewarp_hz is only used by methods 'tustin_prewarp' and 'lsq', not {method!r}")
    elif method == "tustin":
        zz, pz, k = _bilinear(zpk, 2.0 * fs)
    elif method == "matched":
        zz, pz, k = _matched(zpk, T)
    else:
        zz, pz, k = _zoh(zpk, T)
    sos = zpk_to_sos(zz, pz, k, pairing=pairing, order=order, fs_hz=fs)
    return DiscreteController(
        np.asarray(zz, complex), np.asarray(pz, complex), float(k), fs, method=method,
        prewarp_hz=None if prewarp_hz is None else float(prewarp_hz), sos=sos, continuous=zpk,
    )


def inverse_tustin(controller: DiscreteController, *, tol: float = 1e-9) -> Zpk:
    """The continuous zpk whose plain Tustin map (``s = 2 fs (z - 1)/(z + 1)``) is ``controller``.

    Each root ``r`` maps to ``s_r = c (r - 1)/(r + 1)`` (``c = 2 fs``; ``z = 1`` to ``s = 0``
    exactly); zeros at ``z = -1`` (within ``tol``) are the ones Tustin adds for a strictly proper
    filter and go to infinity; the gain follows from ``z - r = (1 + r)(s - s_r)/(c - s)``, and
    unequal numbers of zeros and poles leave ``(c - s)`` factors (roots at ``s = c``).
    ``discretize(inverse_tustin(d), d.fs_hz, "tustin")`` is ``d`` again.

    Parameters
    ----------
    controller : DiscreteController
        Its whole-sample delays count as poles at ``z = 0``.
    tol : float
        Distance from ``z = -1`` below which a zero is taken to be at ``z = -1``.

    Raises
    ------
    ExportError
        A pole at ``z = -1`` (no finite continuous equivalent).
    """
    c = 2.0 * controller.fs_hz
    zeros = np.asarray(controller.zeros_z, complex)
    poles = np.concatenate([np.asarray(controller.poles_z, complex),
                            np.zeros(controller.delay_samples, complex)])
    if np.any(np.abs(poles + 1.0) <= tol):
        raise ExportError("inverse_tustin: a pole at z = -1 has no continuous equivalent")
    at_m1 = np.abs(zeros + 1.0) <= tol
    m = int(np.sum(at_m1))
    zr = zeros[~at_m1]

    def s_of(r: NDArray) -> NDArray:
        out = c * (r - 1.0) / (r + 1.0)
        out[r == 1.0] = 0.0
        return out

    k = controller.k * np.prod(1.0 + zr) * (2.0 * c) ** m / np.prod(1.0 + poles)
    n = len(poles) - len(zeros)  # (c - s)^n = (-1)^n (s - c)^n
    zs, ps = s_of(zr), s_of(poles)
    if n > 0:
        zs = np.concatenate([zs, np.full(n, c, complex)])
    elif n < 0:
        ps = np.concatenate([ps, np.full(-n, c, complex)])
    k = k * (-1.0) ** abs(n)
    return Zpk(pair_conjugates(zs, tol=1e-7), pair_conjugates(ps, tol=1e-7), float(np.real(k)))
