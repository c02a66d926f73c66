"""Independent closed-loop poles of a spec's loops, for tests (python-control + scipy only).

Nothing here uses nestdesign's stability code: the plant chain is assembled block by block as
python-control systems (polynomial realisation), a sampled loop is discretised with scipy's
``cont2discrete`` (ZOH) split at the fractional delay (modified z-transform), the controller is the
product of its exported SOS rows as discrete transfer functions, and the poles come from
``control.feedback``.  A continuous loop's delay is a python-control Padé approximant.

Use :func:`assert_met_designs_stable` on every design a test reports ``met``::

    from stability_oracle import assert_met_designs_stable
    assert_met_designs_stable(spec, result.params)
"""

from __future__ import annotations

import math

import control
import numpy as np
from scipy import signal

from nestdesign.analysis.loops import NestedSystem

__all__ = ["independent_closed_loop_poles", "independent_unstable_count", "assert_met_designs_stable",
           "rational_chain"]


def _roots_from_hz(items, _where=""):
    """Spec roots (Hz) to rad/s, written out here: f -> -2 pi f; {f_hz, q|zeta} -> a pair."""
    out = []
    for it in items or []:
        if isinstance(it, dict):
            w = 2 * math.pi * float(it["f_hz"])
            zeta = float(it["zeta"]) if "zeta" in it else 1.0 / (2.0 * float(it["q"]))
            re = -zeta * w
            im = w * math.sqrt(max(1.0 - zeta * zeta, 0.0))
            out += [complex(re, im), complex(re, -im)] if im else [complex(-w * (zeta - math.sqrt(zeta**2 - 1))),
                                                                    complex(-w * (zeta + math.sqrt(zeta**2 - 1)))]
        else:
            out.append(complex(-2 * math.pi * float(it)))
    return out


def _zpk_sys(zeros, poles, k):
    num = np.real(np.poly(zeros)) * k if len(zeros) else np.array([float(np.real(k))])
    return control.tf(num, np.real(np.poly(poles)) if len(poles) else [1.0])


def rational_chain(system: NestedSystem, lname: str):
    """(continuous python-control plant, total plant delay s), or None for non-rational chains."""
    loop = system.spec.loop(lname)
    if system._stage_is_coupled(lname.partition(".")[2]):
        return None  # a coupled stage is MIMO: no SISO model to check independently
    i = system.axis_names.index(lname.partition(".")[0])
    g = control.tf([1.0], [1.0])
    delay = 0.0
    for b in loop.plant:
        if b.type == "zpk":
            g = g * _zpk_sys(_roots_from_hz(b.zeros_hz or [], ""), _roots_from_hz(b.poles_hz or [], ""),
                             1.0 if b.k is None else b.k)
            delay += b.delay_s or 0.0
        elif b.type == "model":
            pm = system.plant_model(b.path)
            g = g * _zpk_sys(pm.zeros, pm.poles, pm.k)
            delay += pm.delay_s
        elif b.type == "gain":
            g = g * b.k
        elif b.type == "delay":
            delay += b.delay_s
        elif b.type == "matrix":
            g = g * float(system.matrix(b.name)[i, i] if not b.inverse
                          else np.linalg.inv(system.matrix(b.name))[i, i])
        elif b.role == "lti" and b.block_type.rational(b, system) is not None:
            z = b.block_type.rational(b, system)  # compensator-shaped fixed blocks (lowpass, notch, ...)
            g = g * _zpk_sys(z.zeros, z.poles, z.k)
            delay += z.delay_s
        else:
            return None
    return g, delay


def _sampled_plant(g, delay_s: float, fs: float):
    """Exact discrete ``ZOH -> delay -> g`` at fs (scipy cont2discrete, split at the fraction)."""
    T = 1.0 / fs
    ss = control.tf2ss(g)
    A, B, C, D = (np.asarray(x, float) for x in (ss.A, ss.B, ss.C, ss.D))
    tau = delay_s * fs
    d = int(math.floor(tau + 1e-9))
    eps = tau - d if tau - d > 1e-9 else 0.0
    n = A.shape[0]
    if eps == 0.0:
        Phi, G, *_ = signal.cont2discrete((A, B, C, D), T, method="zoh")
        pd = control.ss(Phi, G, C, D, T)
    else:
        Phi1, G0, *_ = signal.cont2discrete((A, B, C, D), (1 - eps) * T, method="zoh")
        Phi2, Ge, *_ = signal.cont2discrete((A, B, C, D), eps * T, method="zoh")
        Phi = Phi1 @ Phi2
        G1 = Phi1 @ Ge
        # states [x, u[k-1]]: the input applied during the first eps T is the previous one
        Ad = np.block([[Phi, G1], [np.zeros((1, n + 1))]])
        Bd = np.vstack([G0, [[1.0]]])
        Cd = np.hstack([C, D])
        pd = control.ss(Ad, Bd, Cd, np.zeros((1, 1)), T)
    if d:
        pd = pd * control.tf([1.0], [1.0] + [0.0] * d, T)
    return pd


def independent_closed_loop_poles(spec, lname: str, params=None) -> tuple[np.ndarray, bool] | None:
    """Closed-loop poles of ``lname`` (z-plane if sampled, rad/s if continuous) and ``discrete``.

    None when the loop's plant chain is not rational (measurements, inner closed loops, ...).
    """
    system = NestedSystem(spec, dict(params or {}))
    loop = spec.loop(lname)
    chain = rational_chain(system, lname)
    if chain is None:
        return None
    g, delay = chain
    if loop.fs_hz is not None:
        fs = loop.fs_hz
        ctrl = control.tf([1.0], [1.0], 1.0 / fs)
        for row in system.discrete_compensator(lname).sos:
            ctrl = ctrl * control.tf(row[:3], row[3:], 1.0 / fs)
        pd = _sampled_plant(g, delay + loop.computation_delay_samples / fs, fs)
        cl = control.feedback(control.ss(ctrl) * pd, 1)
        return np.asarray(control.poles(cl)), True
    c = system.compensator(lname)
    L = _zpk_sys(c.zeros, c.poles, c.k) * g
    if delay > 0:
        num, den = control.pade(delay, 10)
        L = L * control.tf(num, den)
    return np.asarray(control.poles(control.feedback(L, 1))), False


def independent_unstable_count(spec, lname: str, params=None) -> int | None:
    """Closed-loop poles with ``|z| >= 1`` (sampled) or ``Re >= 0`` (continuous); None if not rational."""
    r = independent_closed_loop_poles(spec, lname, params)
    if r is None:
        return None
    p, discrete = r
    return int(np.sum(np.abs(p) >= 1.0 - 1e-9)) if discrete else int(np.sum(p.real >= -1e-9))


def assert_met_designs_stable(spec, params=None, skipped: list | None = None) -> int:
    """Assert every checkable loop of a (met) design is closed-loop stable by independent poles.

    Rational loops by their closed-loop poles; loops of a multirate stage (an outer sampled loop
    around inner closed loops, e.g. AOCS) by the eigenvalues of the lifted stage
    (:mod:`multirate_oracle`).  Returns the number of loops checked; the others (raw-data-only
    chains, unsupported multirate shapes) are appended to ``skipped`` as ``spec name: loop``.
    """
    from multirate_oracle import multirate_unstable_count  # it builds on this module (import cycle)

    checked = 0
    stages = set()
    for lname in spec.loop_names():
        n = independent_unstable_count(spec, lname, params)
        if n is None:
            stages.add(lname.partition(".")[2])
            continue
        assert n == 0, f"{lname}: a 'met' design has {n} unstable closed-loop poles (independent check)"
        checked += 1
    for stage in sorted(stages):
        n = multirate_unstable_count(spec, stage, params)
        if n is None:
            if skipped is not None:
                skipped.extend(f"{spec.name}: {ln}" for ln in spec.loop_names() if ln.partition(".")[2] == stage)
            continue
        assert n == 0, f"stage {stage}: a 'met' design has {n} unstable lifted closed-loop poles (independent check)"
        checked += sum(1 for ln in spec.loop_names() if ln.partition(".")[2] == stage)
    return checked
