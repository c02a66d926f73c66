"""Independent closed-loop poles of a multirate stage (an outer sampled loop around inner closed loops).

The AOCS shape: per axis, ``u (outer rate) -> ZOH -> M_in -> g_j(s) e^{-s tau_j} -> M_out ->
closed inner loop (T or S, run at R times the outer rate) -> CIC/averaging decimator -> outer
controller``, every axis of the stage closed at once (the matrices couple them).  Nothing here
uses nestdesign's stability, response or discretisation code: the blocks are python-control
systems (as in :mod:`stability_oracle`), the inner loops are their exact discrete models at the
inner rate (exported SOS x ZOH x fractional delay x plant, :func:`stability_oracle._sampled_plant`),
the plant ``g_j`` between the matrices is discretised exactly at the inner rate with its input
switching inside one fast step (the outer command changes at ``n T_outer + tau_j``), and the
decimator is its FIR (``(1/R sum_{i<R} z^-i)^N`` at the inner rate, read every ``R`` fast samples).

Lifting: over one outer period the fast-rate state ``xi`` (plants ``g_j`` and the closed inner
loops) is linear in ``xi`` at the period start and in the outer commands, so
``xi[n+1] = Phi xi[n] + Gamma W[n]`` with ``W[n] = (u[n], u[n-1], ...)``, and the decimator output
read at ``n`` is ``sum_m K_m xi[n-m] + G_m W[n-m]`` (its FIR spans ``N`` outer periods).  With the
outer controllers (their exported SOS as discrete state space) the lifted loop is one matrix
``F``; the stage is stable iff every eigenvalue of ``F`` has ``|lambda| < 1``.

:func:`stage_open_loop_response` gives the lifted plant's frequency response broken at one
axis's command (other axes closed), to check that this model is the loop the analysis describes;
:func:`brute_force_outputs` simulates the same components sample by sample at the inner rate, to
check the lifting's algebra (:func:`lifted_outputs` must give the same readings).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
from scipy import linalg

from nestdesign.analysis.loops import NestedSystem
from stability_oracle import _roots_from_hz, _sampled_plant, _zpk_sys, rational_chain

__all__ = ["LiftedStage", "lifted_stage", "multirate_stage_poles", "stage_open_loop_response"]


@dataclass
class LiftedStage:
    """Lifted open-loop plant of a stage, ``S[n+1] = F S[n] + B u[n]``, ``c[n] = P S[n] + Q u[n]``,
    and the outer controllers (block-diagonal discrete state space at the outer rate)."""

    F: np.ndarray
    B: np.ndarray
    P: np.ndarray
    Q: np.ndarray
    ctrl: tuple
    fs_hz: float
    axes: list
    #: the component models the lifting was built from (for :func:`brute_force_outputs`)
    parts: dict


def _scalar_sys(system: NestedSystem, b, i: int):
    """(python-control tf, delay s) of a scalar rational plant block, or None."""
    if b.type == "zpk":
        return (_zpk_sys(_roots_from_hz(b.zeros_hz or []), _roots_from_hz(b.poles_hz or []),
                         1.0 if b.k is None else b.k), b.delay_s or 0.0)
    if b.type == "model":
        pm = system.plant_model(b.path)
        return _zpk_sys(pm.zeros, pm.poles, pm.k), pm.delay_s
    if b.type == "gain":
        return control.tf([float(b.k)], [1.0]), 0.0
    if b.type == "delay":
        return control.tf([1.0], [1.0]), b.delay_s
    if b.role == "lti" and b.block_type.rational(b, system) is not None:
        z = b.block_type.rational(b, system)
        return _zpk_sys(z.zeros, z.poles, z.k), z.delay_s
    return None


def _split(blocks, system, axis_i):
    """Pre-chain (M_in, scalar, M_out), the closed_loop block and the decimator, or None.

    Supported: ``[matrices] [scalar rational blocks] [matrices] closed_loop``, plus at most one
    decimator anywhere after the last matrix and scalar rational blocks after the closed loop
    when no matrix follows the first scalar group: per-axis LTI blocks commute, so those are
    moved into the scalar group and the decimator to the end (its FIR acts at the inner rate).
    """
    n = len(system.axis_names)
    cls = [k for k, b in enumerate(blocks) if b.type == "closed_loop"]
    decs = [k for k, b in enumerate(blocks) if b.type == "decimator"]
    mats = [k for k, b in enumerate(blocks) if b.type == "matrix"]
    if len(cls) != 1 or len(decs) > 1 or any(k > cls[0] for k in mats):
        return None
    if decs and any(k > decs[0] for k in mats):
        return None
    dec = blocks[decs[0]] if decs else None
    cl = blocks[cls[0]]
    post = [b for k, b in enumerate(blocks) if k > cls[0] and b.type != "decimator"]
    blocks = [b for k, b in enumerate(blocks) if k < cls[0] and b.type != "decimator"]

    def run(k):
        """Product of the matrix blocks from k on (signal order), its leading n x n block (the
        analysis indexes matrices by the position of the axis among the spec's axes)."""
        m = None
        while k < len(blocks) and blocks[k].type == "matrix":
            M = system.block_matrix(blocks[k].name, blocks[k].inverse)
            m = M if m is None else M @ m
            k += 1
        return (np.eye(n) if m is None else m[:n, :n]), k, m is not None

    m_in, k, _ = run(0)
    scal = []
    while k < len(blocks) and blocks[k].type != "matrix":
        scal.append(blocks[k])
        k += 1
    m_out, k, has_out = run(k)
    if k != len(blocks) or (post and has_out):
        return None
    g, delay = control.tf([1.0], [1.0]), 0.0
    for j, b in enumerate(scal + post):
        r = _scalar_sys(system, b, j)
        if r is None:
            return None
        g, delay = g * r[0], delay + r[1]
    return m_in, (g, delay), m_out, cl, dec


def _zoh(A, B, tau):
    """(e^{A tau}, int_0^tau e^{A s} ds B)."""
    n, m = B.shape
    E = linalg.expm(np.block([[A, B], [np.zeros((m, n + m))]]) * tau)
    return E[:n, :n], E[:n, n:]


def _ss(sys):
    s = control.ss(sys)
    return tuple(np.atleast_2d(np.asarray(x, float)) for x in (s.A, s.B, s.C, s.D))


def _blockdiag(mats):
    return linalg.block_diag(*mats) if mats else np.zeros((0, 0))


def _fir(kind: str, order: int, R: int) -> np.ndarray:
    h = np.ones(1)
    for _ in range(1 if kind == "average" else order):
        h = np.convolve(h, np.ones(R) / R)
    return h


def lifted_stage(spec, stage: str, params=None) -> LiftedStage | None:
    """The lifted stage (see the module docstring), or None when its loops are not of the
    supported shape (every axis: see :func:`_split`; one closed inner loop sampled at an integer
    multiple of the outer rate; a ZOH outer loop)."""
    system = NestedSystem(spec, dict(params or {}))
    axes = system.axis_names
    loops = [spec.axes[a] and getattr(spec.axes[a], stage) for a in axes]
    if any(lp is None or lp.fs_hz is None or lp.hold != "zoh" for lp in loops):
        return None
    fs2 = loops[0].fs_hz
    if any(abs(lp.fs_hz / fs2 - 1) > 1e-12 for lp in loops):
        return None
    T2 = 1.0 / fs2
    parts = [_split(list(lp.plant), system, i) for i, lp in enumerate(loops)]
    if any(p is None for p in parts):
        return None
    m_in, m_out = parts[0][0], parts[0][2]
    if any(not (np.allclose(p[0], m_in) and np.allclose(p[2], m_out)) for p in parts):
        return None
    cds = {lp.computation_delay_samples for lp in loops}
    if len(cds) != 1:
        return None
    cd = cds.pop()
    # inner closed loops, exact at the fast rate
    inner, R, dec = [], None, None
    for a, p in zip(axes, parts, strict=True):
        cl, d = p[3], p[4]
        iname = f"{a}.{cl.loop}"
        ilp = spec.loop(iname)
        if ilp.fs_hz is None:
            return None
        r = ilp.fs_hz / fs2
        # rates within 1 ppm of an integer ratio are taken as commensurate (a rounded fs_hz in the
        # spec); the inner loop then runs at exactly R times the outer rate
        if abs(r - round(r)) > 1e-6 * r or (R is not None and round(r) != R):
            return None
        R = int(round(r))
        if d is not None and abs(d.fs_hz / fs2 - 1) > 1e-12:
            return None
        dk = None if d is None else (d.kind, 1 if d.kind == "average" else d.order)
        if dec is not None and dk != dec:
            return None
        dec = dk if d is not None else ("none", 0)
        chain = rational_chain(system, iname)
        if chain is None:
            return None
        g1, delay1 = chain
        fs1 = R * fs2
        ctrl = control.tf([1.0], [1.0], 1.0 / fs1)
        for row in system.discrete_compensator(iname).sos:
            ctrl = ctrl * control.tf(row[:3], row[3:], 1.0 / fs1)
        Ld = control.ss(ctrl) * _sampled_plant(g1, delay1 + ilp.computation_delay_samples / fs1, fs1)
        Tcl = control.feedback(Ld, 1)
        Ad, Bd, Cd, Dd = _ss(Tcl)
        if cl.function == "S":  # e = r - y
            Cd, Dd = -Cd, 1.0 - Dd
        inner.append((Ad, Bd, Cd, Dd))
    T1 = T2 / R
    h = _fir(*dec, R) if dec[0] != "none" else np.ones(1)
    Mx = int(math.ceil((h.size - 1) / R))  # outer periods the FIR reaches back
    # plants g_j: continuous state space, delay tau_j = cd T2 + own delay = D_j T2 + theta_j
    gs = []
    for p in parts:
        A, B, C, D = _ss(p[1][0])
        tau = cd * T2 + p[1][1]
        Dj = int(math.floor(tau / T2 + 1e-12))
        th = max(tau - Dj * T2, 0.0)
        i_s = int(math.floor(th / T1 + 1e-12))
        phi = th / T1 - i_s
        gs.append((A, B, C, D, Dj, i_s, phi))
    H = max(g[4] for g in gs) + 1  # W[n] = (u[n], ..., u[n-H])
    na = len(axes)
    nW = na * (H + 1)
    nh = [g[0].shape[0] for g in gs]
    nd = [x[0].shape[0] for x in inner]
    oh = np.concatenate([[0], np.cumsum(nh)]).astype(int)
    od = int(oh[-1]) + np.concatenate([[0], np.cumsum(nd)]).astype(int)
    nx = int(od[-1])
    Min_rows = m_in

    def sel(axis_j: int, lag: int) -> np.ndarray:
        """Row mapping W to (M_in u[n - lag])_j."""
        r = np.zeros((1, nW))
        if lag <= H:
            r[0, lag * na:(lag + 1) * na] = Min_rows[axis_j]
        return r

    Ah = _blockdiag([linalg.expm(g[0] * T1) for g in gs])
    Ch = _blockdiag([g[2] for g in gs])
    Dh = [float(g[3][0, 0]) for g in gs]
    A_f = np.zeros((nx, nx))
    A_f[:oh[-1], :oh[-1]] = Ah
    Bdiag = _blockdiag([x[1] for x in inner])
    Cdiag = _blockdiag([x[2] for x in inner])
    Ddiag = np.diag([float(x[3][0, 0]) for x in inner])
    A_f[oh[-1]:, oh[-1]:] = _blockdiag([x[0] for x in inner])
    A_f[oh[-1]:, :oh[-1]] = Bdiag @ m_out @ Ch
    # per fast step i: the plant input map (to x_h) and the instantaneous input (for D terms)
    full = [_zoh(g[0], g[1], T1)[1] for g in gs]
    splits = []
    for g in gs:
        A, B, _, _, Dj, i_s, phi = g
        if phi > 0:
            E1, G1 = _zoh(A, B, (1 - phi) * T1)
            _, Ge = _zoh(A, B, phi * T1)
            splits.append((E1 @ Ge, G1))  # old input for phi T1, then new
        else:
            splits.append(None)

    def step_maps(i: int):
        """(B_i: W -> x[i+1] contribution, V_i: W -> instantaneous g inputs at fast instant i)."""
        Bi = np.zeros((nx, nW))
        Vi = np.zeros((na, nW))
        for j, g in enumerate(gs):
            _, _, _, _, Dj, i_s, phi = g
            old, new = sel(j, Dj + 1), sel(j, Dj)
            rows = slice(oh[j], oh[j + 1])
            Vi[j] = (new if i > i_s or (i == i_s and phi == 0) else old)[0]  # the input at t = i T1
            if i < i_s:
                Bi[rows] = full[j] @ old
            elif i == i_s and phi > 0:
                Bi[rows] = splits[j][0] @ old + splits[j][1] @ new
            else:
                Bi[rows] = full[j] @ new
        Dv = np.diag(Dh) @ Vi  # g outputs' feedthrough part
        Bi[oh[-1]:] += Bdiag @ m_out @ Dv
        return Bi, Dv

    # z[i] (decimator input) = Cz xi[i] + Dz_i W
    Cz = np.zeros((na, nx))
    Cz[:, oh[-1]:] = Cdiag
    Cz[:, :oh[-1]] = Ddiag @ m_out @ Ch
    hp = np.zeros((Mx + 1) * R + 1)
    hp[:h.size] = h
    K = [np.zeros((na, nx)) for _ in range(Mx + 1)]
    G = [np.zeros((na, nW)) for _ in range(Mx + 1)]
    Mi, Ni = np.eye(nx), np.zeros((nx, nW))
    # a step's maps depend only on where it lies relative to each axis's switch step
    cache = {}
    for i in range(R):
        key = tuple((i > g[5]) - (i < g[5]) for g in gs)  # before / in / after each switch step
        if key not in cache:
            cache[key] = step_maps(i)
        Bi, Dv = cache[key]
        zM = Cz @ Mi
        zN = Cz @ Ni + Ddiag @ m_out @ Dv
        for m in range(Mx + 1):
            c = hp[m * R - i] if m * R - i >= 0 else 0.0
            if c:
                K[m] += c * zM
                G[m] += c * zN
        Mi, Ni = A_f @ Mi, A_f @ Ni + Bi
    Phi, Gam = Mi, Ni
    # lifted open-loop state S = [xi_n .. xi_{n-Mx}, u_{n-1} .. u_{n-Hu}]
    Hu = Mx + H
    nS = (Mx + 1) * nx + Hu * na
    ou = (Mx + 1) * nx

    def W_of(lag_m: int):
        """(map S -> W[n - m], map u_n -> W[n - m])."""
        WS = np.zeros((nW, nS))
        Wu = np.zeros((nW, na))
        for k in range(H + 1):
            lag = lag_m + k
            rows = slice(k * na, (k + 1) * na)
            if lag == 0:
                Wu[rows] = np.eye(na)
            else:
                WS[rows, ou + (lag - 1) * na: ou + lag * na] = np.eye(na)
        return WS, Wu

    P = np.zeros((na, nS))
    Q = np.zeros((na, na))
    for m in range(Mx + 1):
        P[:, m * nx:(m + 1) * nx] += K[m]
        WS, Wu = W_of(m)
        P += G[m] @ WS
        Q += G[m] @ Wu
    F = np.zeros((nS, nS))
    Bu = np.zeros((nS, na))
    WS0, Wu0 = W_of(0)
    F[:nx] = Gam @ WS0
    F[:nx, :nx] += Phi
    Bu[:nx] = Gam @ Wu0
    for m in range(1, Mx + 1):
        F[m * nx:(m + 1) * nx, (m - 1) * nx:m * nx] = np.eye(nx)
    Bu[ou:ou + na] = np.eye(na)
    for k in range(1, Hu):
        F[ou + k * na: ou + (k + 1) * na, ou + (k - 1) * na: ou + k * na] = np.eye(na)
    ctrls = []
    for a in axes:
        c = control.tf([1.0], [1.0], T2)
        for row in system.discrete_compensator(f"{a}.{stage}").sos:
            c = c * control.tf(row[:3], row[3:], T2)
        ctrls.append(_ss(c))
    Ac = _blockdiag([c[0] for c in ctrls])
    Bc = _blockdiag([c[1] for c in ctrls])
    Cc = _blockdiag([c[2] for c in ctrls])
    Dc = _blockdiag([c[3] for c in ctrls])
    parts = {"R": R, "T1": T1, "m_in": m_in, "m_out": m_out, "gs": gs, "inner": inner, "h": h}
    return LiftedStage(F, Bu, P, Q, (Ac, Bc, Cc, Dc), fs2, list(axes), parts)


def lifted_closed_loop(ls: LiftedStage):
    """``(Fcl, Bcl, Ccl, Dcl)``: the closed loop with a command disturbance ``d`` added to ``u``,
    state ``[S, x_c]``, output the decimator readings ``c[n]``.

    Negative feedback on every axis: ``e = -c``, ``u = C_d e + d``.
    """
    Ac, Bc, Cc, Dc = ls.ctrl
    # u = Cc xc - Dc (P S + Q u) + d  ->  u = X (Cc xc - Dc P S + d)
    X = np.linalg.inv(np.eye(Dc.shape[0]) + Dc @ ls.Q)
    uS, uc, ud = -X @ Dc @ ls.P, X @ Cc, X
    cS, cc, cd = ls.P + ls.Q @ uS, ls.Q @ uc, ls.Q @ ud
    top = np.hstack([ls.F + ls.B @ uS, ls.B @ uc])
    bot = np.hstack([-Bc @ cS, Ac - Bc @ cc])
    return (np.vstack([top, bot]), np.vstack([ls.B @ ud, -Bc @ cd]), np.hstack([cS, cc]), cd)


def multirate_stage_poles(spec, stage: str, params=None) -> np.ndarray | None:
    """Eigenvalues of the lifted closed loop (z-plane, outer rate), or None (unsupported shape)."""
    ls = lifted_stage(spec, stage, params)
    if ls is None:
        return None
    return np.linalg.eigvals(lifted_closed_loop(ls)[0])


def lifted_outputs(ls: LiftedStage, d: np.ndarray) -> np.ndarray:
    """Decimator readings ``c[n]`` (n, axes) of the lifted closed loop from rest, command
    disturbance ``d`` (n, axes)."""
    F, B, C, D = lifted_closed_loop(ls)
    x = np.zeros(F.shape[0])
    out = []
    for dn in d:
        out.append(C @ x + D @ dn)
        x = F @ x + B @ dn
    return np.asarray(out)


def brute_force_outputs(ls: LiftedStage, d: np.ndarray) -> np.ndarray:
    """The same readings by direct simulation at the inner rate, sample by sample, from rest.

    Shares only the component models with the lifting (plants ``g_j`` in continuous state space,
    the inner closed loops, the FIR, the controllers), not its algebra: every fast step is taken
    (exact ZOH of ``g_j``, split where its delayed command switches), the FIR is a dot product
    with the stored fast-rate outputs, the controllers run at every ``R``-th step.  Plants with
    a direct feedthrough are not supported here.
    """
    pr = ls.parts
    R, T1, m_in, m_out, gs, inner, h = (pr[k] for k in ("R", "T1", "m_in", "m_out", "gs", "inner", "h"))
    Ac, Bc, Cc, Dc = ls.ctrl
    na = len(gs)
    if any(abs(float(g[3][0, 0])) > 0 for g in gs):
        raise ValueError("brute_force_outputs: a plant with direct feedthrough")
    steps = []
    for A, B, C, _, Dj, i_s, phi in gs:
        E, G = _zoh(A, B, T1)
        Ea, Ga = _zoh(A, B, phi * T1)
        Eb, Gb = _zoh(A, B, (1 - phi) * T1)
        steps.append((E, G, Ea, Ga, Eb, Gb, C, Dj, i_s, phi))
    xh = [np.zeros(g[0].shape[0]) for g in gs]
    xd = [np.zeros(x[0].shape[0]) for x in inner]
    xc = np.zeros(Ac.shape[0])
    n_per = len(d)
    Y = np.zeros((n_per * R + 1, na))
    u = np.zeros((n_per, na))
    out = []
    hr = h[::-1]
    for n in range(n_per):
        for i in range(R):
            k = n * R + i
            a = m_out @ np.array([(st[6] @ x)[0] for st, x in zip(steps, xh, strict=True)])
            Y[k] = [(x[2] @ z)[0] + x[3][0, 0] * a[j] for j, (x, z) in enumerate(zip(inner, xd, strict=True))]
            if i == 0:
                lo = max(0, k - h.size + 1)
                c = hr[h.size - (k - lo + 1):] @ Y[lo:k + 1]
                out.append(c)
                e = -c
                u[n] = Cc @ xc + Dc @ e + d[n]
                xc = Ac @ xc + Bc @ e
            for j, (st, x) in enumerate(zip(steps, xh, strict=True)):
                E, G, Ea, Ga, Eb, Gb, _, Dj, i_s, phi = st
                old = (m_in @ u[n - Dj - 1])[j] if n - Dj - 1 >= 0 else 0.0
                new = (m_in @ u[n - Dj])[j] if n - Dj >= 0 else 0.0
                if i < i_s:
                    xh[j] = E @ x + G[:, 0] * old
                elif i == i_s and phi > 0:
                    xh[j] = Eb @ (Ea @ x + Ga[:, 0] * old) + Gb[:, 0] * new
                else:
                    xh[j] = E @ x + G[:, 0] * new
            xd = [x[0] @ z + x[1][:, 0] * a[j] for j, (x, z) in enumerate(zip(inner, xd, strict=True))]
    return np.asarray(out)


def stage_open_loop_response(spec, stage: str, axis: str, f_hz, params=None) -> np.ndarray:
    """``L`` of ``axis.stage`` broken at its own channel, the other axes closed, from the lifted
    model: ``L_k = 1 / ((I + C(z) G(z))^-1)_kk - 1`` with ``G(z) = P (zI - F)^-1 B + Q``."""
    ls = lifted_stage(spec, stage, params)
    k = ls.axes.index(axis)
    Ac, Bc, Cc, Dc = ls.ctrl
    out = []
    for f in np.atleast_1d(f_hz):
        z = np.exp(2j * np.pi * f / ls.fs_hz)
        Gz = ls.P @ np.linalg.solve(z * np.eye(ls.F.shape[0]) - ls.F, ls.B) + ls.Q
        Cz = Cc @ np.linalg.solve(z * np.eye(Ac.shape[0]) - Ac, Bc) + Dc
        S = np.linalg.inv(np.eye(Gz.shape[0]) + Cz @ Gz)
        out.append(1.0 / S[k, k] - 1.0)
    return np.asarray(out)


def multirate_unstable_count(spec, stage: str, params=None) -> int | None:
    """Lifted closed-loop poles with ``|z| >= 1`` (None: unsupported shape)."""
    ev = multirate_stage_poles(spec, stage, params)
    return None if ev is None else int(np.sum(np.abs(ev) >= 1.0 - 1e-9))

