"""Data-driven convex backend (cvxpy): the EPFL frequency-domain method on raw FRD.

Controller ``K = X / Y`` with ``X(s) = sum_i x_i s~^i`` and ``Y(s) = s~^n (1 + sum_i y_i s~^i)``
(``s~ = s / w_ref``, ``n`` fixed integrators, ``Y(0)`` normalised): linear in ``v = (x, y)``.  It is
evaluated at the Tustin-warped frequency, so it *is* the discrete controller.  With the plant
data ``G`` (raw FRD x hold x delay x closed inner loops) every goal is a bound between moduli of
affine expressions; the concave side is replaced by its linearisation around the previous
controller ``v_k`` (``|P| >= Re(conj(P_k) P) / |P_k|``), which gives second-order-cone constraints
that are exact at ``v_k`` and *inner* approximations elsewhere (Karimi et al.; see
``reference/tuning-anchors.md`` sec. 2):

=====================  ==========================================================================
``|S| <= 1/a``          ``a |Y| <= Re(phi_k (Y + G X))`` (modulus margin, ``s_peak``, ``|S|`` bounds;
                        in the UGF range ``a = 2 sin(PM/2)``, a convex stand-in for the PM; above
                        the range ``a >= 1 - 10^(-GM/20)`` for the GM)
``|L| >= 1`` below      ``|Y| <= Re(psi_k G X)``
``|L| <= 1`` above      ``|G X| <= Re(chi_k Y)``
objective               ``min gamma``: ``|Y| <= gamma Re(phi_k (Y + G X))`` on the low band (max
                        low-frequency gain = min ``|S|`` there), by bisection on ``gamma``
=====================  ==========================================================================

Every constraint is stacked over all plants given (several measurements of one axis, or model
and raw data), so the design is robust over them.  A *phase 1* first scales every goal weight by
``beta <= 1`` and maximises ``beta`` until the goals hold (the start controller is feasible for
small ``beta``).  Because the previous controller stays feasible, the true ``gamma`` (and
``beta``) never get worse from one iteration to the next; each iterate is verified afterwards.
The result is projected on the spec's block structure by least squares (and can initialise the
casadi backend).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from nestdesign.analysis.loops import NestedSystem
from nestdesign.errors import TuningError
from nestdesign.lti.interp import interp_response
from nestdesign.lti.zpk import Zpk
from nestdesign.tuning.problem import compile_problem
from nestdesign.tuning.result import SolverStats, StartRecord
from nestdesign.tuning.verify import verify_design

#: ``a`` of the controller-pole stability constraint ``a |Ybar| <= Re(conj(Ybar_k) Ybar) / |Ybar_k|``
YSTAB_MARGIN = 0.05

__all__ = ["XYController", "DataDrivenResult", "datadriven_tune", "tune_groups_cvxpy", "project_on_structure"]


@dataclass(frozen=True)
class XYController:
    """``K = X / Y`` in the normalised variable ``s~ = s / w_ref`` (see the module docstring)."""

    x: NDArray
    y: NDArray
    n_int: int
    w_ref: float

    def parts(self, w: NDArray) -> tuple[NDArray, NDArray]:
        """``X`` and ``Y`` at ``s = j w`` (w in rad/s, already warped for sampled loops)."""
        st = 1j * np.asarray(w, float) / self.w_ref
        X = np.polynomial.polynomial.polyval(st, self.x)
        Y = st**self.n_int * np.polynomial.polynomial.polyval(st, np.concatenate([[1.0], self.y]))
        return X, Y

    def response(self, w: NDArray) -> NDArray:
        """``K(j w)``."""
        X, Y = self.parts(w)
        return X / Y

    def to_zpk(self) -> Zpk:
        """The controller as zpk in rad/s."""
        xz = np.polynomial.polynomial.polyroots(self.x) if self.x.size > 1 else np.array([])
        yc = np.concatenate([[1.0], self.y])
        yp = np.polynomial.polynomial.polyroots(yc) if yc.size > 1 else np.array([])
        k = self.x[-1] / yc[-1] * self.w_ref ** (self.n_int + yp.size - xz.size)
        return Zpk(xz * self.w_ref, np.concatenate([np.zeros(self.n_int), yp * self.w_ref]), float(np.real(k)))

    @classmethod
    def from_zpk(cls, z: Zpk, w_ref: float) -> "XYController":
        """Exact ``X / Y`` form of a zpk with ``n`` poles at 0 (the rest must be non-zero)."""
        at0 = np.abs(z.poles) == 0
        n = int(np.sum(at0))
        zt, pt = z.zeros / w_ref, z.poles[~at0] / w_ref
        x = np.real(np.polynomial.polynomial.polyfromroots(zt)) if zt.size else np.array([1.0])
        y = np.real(np.polynomial.polynomial.polyfromroots(pt)) if pt.size else np.array([1.0])
        gain = z.k * w_ref ** (zt.size - n - pt.size)
        x, y = gain * x / y[0], y / y[0]
        return cls(np.asarray(x, float), np.asarray(y[1:], float), n, float(w_ref))


@dataclass
class DataDrivenResult:
    """Outcome of :func:`datadriven_tune`."""

    controller: XYController
    feasible: bool
    beta_history: list[float]
    gamma_history: list[float]
    socp_solves: int
    wall_s: float
    status: str
    extra: dict[str, Any] = field(default_factory=dict)


class _Family:
    """Constraints ``a_i |Q1_i(v)| <= Re(c_i Q2_i(v))`` with parameters ``a`` and ``c``."""

    def __init__(self, cp: Any, v: Any, Q1: tuple[NDArray, NDArray], Q2: tuple[NDArray, NDArray]) -> None:
        (A1, b1), (A2, b2) = Q1, Q2
        m = A1.shape[0]
        self.a = cp.Parameter(m, nonneg=True)
        self.cr = cp.Parameter(m)
        self.ci = cp.Parameter(m)
        q1r, q1i = A1.real @ v + b1.real, A1.imag @ v + b1.imag
        q2r, q2i = A2.real @ v + b2.real, A2.imag @ v + b2.imag
        lhs = cp.norm(cp.vstack([cp.multiply(self.a, q1r), cp.multiply(self.a, q1i)]), 2, axis=0)
        rhs = cp.multiply(self.cr, q2r) - cp.multiply(self.ci, q2i)
        self.constraint = lhs <= rhs
        self.m = m


def _affine_parts(st: NDArray, G: NDArray, n_x: int, n_y: int, n_int: int) -> dict[str, tuple[NDArray, NDArray]]:
    """Complex affine maps ``v -> Y, G X, P = Y + G X`` on the points (v = [x_0..x_nx, y_1..y_ny])."""
    Vx = np.stack([st**i for i in range(n_x + 1)], axis=1)
    Vy = np.stack([st ** (n_int + i) for i in range(1, n_y + 1)], axis=1) if n_y else np.zeros((st.size, 0))
    zx = np.zeros((st.size, n_x + 1))
    zy = np.zeros((st.size, n_y))
    Y = (np.hstack([zx, Vy]), st**n_int)
    GX = (np.hstack([G[:, None] * Vx, zy]), np.zeros(st.size, complex))
    P = (Y[0] + GX[0], Y[1])
    Ybar = (np.hstack([zx, Vy / st[:, None] ** n_int]), np.ones(st.size, complex))
    return {"Y": Y, "GX": GX, "P": P, "Ybar": Ybar}


def datadriven_tune(
    f_hz: NDArray,
    w_ctrl: NDArray,
    plants: Sequence[NDArray],
    initial: Zpk,
    *,
    w_ref: float | None = None,
    weights: Mapping[str, NDArray] | None = None,
    low_band: NDArray | None = None,
    max_iter: int = 12,
    bisections: int = 8,
    tol: float = 1e-3,
    solver: str = "CLARABEL",
) -> DataDrivenResult:
    """EPFL iterations for one loop on FRD data (robust over ``plants``).

    Parameters
    ----------
    f_hz : ndarray
        Grid (Hz) of the plant data; should reach the Nyquist frequency for sampled loops.
    w_ctrl : ndarray
        rad/s at which the continuous controller is evaluated (Tustin-warped ``w`` for sampled loops).
    plants : sequence of ndarray
        ``G_m(f)``: everything of the loop but the controller, one array per plant.
    initial : Zpk
        A stabilising start controller; fixes the structure (zeros, poles, integrators).
    w_ref : float, optional
        Normalisation of ``s`` (default: the geometric centre of ``w_ctrl``).
    weights : mapping
        Per point, ``"S"``: ``a`` of ``a |S| <= 1``-type bounds (0 where unconstrained), ``"below"`` /
        ``"above"``: 1 where ``|L|`` must be >= 1 / <= 1, else 0.
    low_band : bool ndarray
        Points of the objective (min max ``|S|`` there); None: phase 1 only.
    max_iter, bisections, tol
        Outer iterations, bisection steps per iteration, relative stopping tolerance.

    Returns
    -------
    DataDrivenResult
    """
    import cvxpy as cp  # deferred: import cost

    t0 = time.perf_counter()
    f_hz = np.asarray(f_hz, float)
    w_ctrl = np.asarray(w_ctrl, float)
    plants = [np.asarray(G, complex) for G in plants]
    if not plants or any(G.shape != f_hz.shape for G in plants):
        raise TuningError("datadriven_tune: every plant must be an array on f_hz")
    w_ref = float(w_ref or np.sqrt(w_ctrl[0] * w_ctrl[-1]))
    ctrl = XYController.from_zpk(initial, w_ref)
    n_x, n_y, n_int = ctrl.x.size - 1, ctrl.y.size, ctrl.n_int
    wts = {k: np.asarray(v, float) for k, v in (weights or {}).items()}
    aS = wts.get("S", np.zeros(f_hz.size))
    below = wts.get("below", np.zeros(f_hz.size)) > 0
    above = wts.get("above", np.zeros(f_hz.size)) > 0
    low = np.zeros(f_hz.size, bool) if low_band is None else np.asarray(low_band, bool)
    st = 1j * w_ctrl / w_ref
    v = cp.Variable(n_x + 1 + n_y)
    fam: dict[str, tuple[_Family, NDArray, int]] = {}
    for m, G in enumerate(plants):
        parts = _affine_parts(st, G, n_x, n_y, n_int)

        def sub(key: str, sel: NDArray, parts: dict = parts) -> tuple[NDArray, NDArray]:
            A, b = parts[key]
            return A[sel], b[sel]

        specs = [("S", aS > 0, "Y", "P"), ("below", below, "Y", "GX"), ("above", above, "GX", "Y"),
                 ("obj", low, "Y", "P")]
        if m == 0 and n_y:
            # Re(conj(Ybar_k) Ybar) > 0 on the whole grid: Ybar keeps its winding number, so the
            # controller gains no unstable pole (the certificate of the EPFL theorem needs this)
            specs.append(("ystab", np.ones(f_hz.size, bool), "Ybar", "Ybar"))
        for name, sel, q1, q2 in specs:
            if np.any(sel):
                fam[f"{name}{m}"] = (_Family(cp, v, sub(q1, sel), sub(q2, sel)), sel, m)
    if not fam:
        raise TuningError("datadriven_tune: no constraint and no objective points")
    problem = cp.Problem(cp.Minimize(0), [f.constraint for f, _, _ in fam.values()])

    def evaluate(c: XYController) -> tuple[float, float, list[dict[str, NDArray]]]:
        """True beta (goal scaling met) and gamma (max |S| on the low band), and the linearisation data."""
        X, Y = c.parts(w_ctrl)
        beta, gamma, lin = np.inf, 0.0, []
        for G in plants:
            GX, P = G * X, Y + G * X
            lin.append({"P": P, "GX": GX, "Y": Y, "Ybar": Y / (1j * w_ctrl / c.w_ref) ** c.n_int})
            with np.errstate(divide="ignore", invalid="ignore"):
                s_ratio = np.abs(P) / np.maximum(aS * np.abs(Y), 1e-300)
                for sel, r in ((aS > 0, s_ratio), (below, np.abs(GX) / np.abs(Y)), (above, np.abs(Y) / np.abs(GX))):
                    if np.any(sel):
                        beta = min(beta, float(np.min(r[sel])))
                if np.any(low):
                    gamma = max(gamma, float(np.max(np.abs(Y[low]) / np.abs(P[low]))))
        return min(beta, 1e6), gamma, lin

    def set_params(lin: list[dict[str, NDArray]], beta: float, gamma: float | None) -> None:
        for key, (f, sel, m) in fam.items():
            name = key.rstrip("0123456789")
            d = lin[m]
            ref = {"S": d["P"], "obj": d["P"], "below": d["GX"], "above": d["Y"], "ystab": d["Ybar"]}[name][sel]
            c = np.conj(ref) / np.abs(ref)
            f.cr.value, f.ci.value = c.real, c.imag
            if name == "S":
                f.a.value = beta * aS[sel]
            elif name == "obj":
                f.a.value = np.full(f.m, 0.0 if gamma is None else 1.0 / gamma)
            elif name == "ystab":
                f.a.value = np.full(f.m, YSTAB_MARGIN)
            else:
                f.a.value = np.full(f.m, beta)

    solves = 0

    def feasible() -> NDArray | None:
        nonlocal solves
        solves += 1
        try:
            problem.solve(solver=solver)
        except cp.error.SolverError:
            return None
        if problem.status not in ("optimal", "optimal_inaccurate") or v.value is None:
            return None
        return np.array(v.value, float)

    def to_ctrl(vv: NDArray) -> XYController:
        return XYController(vv[: n_x + 1], vv[n_x + 1:], n_int, w_ref)

    beta, gamma, lin = evaluate(ctrl)
    betas, gammas = [min(beta, 1.0)], [gamma]
    status = "max_iter"
    for _ in range(max_iter):
        if beta < 1.0:  # phase 1: largest beta in (beta, 1]
            lo, hi, best = beta, 1.0, None
            for k in range(bisections):
                mid = hi if k == 0 else np.sqrt(lo * hi)
                set_params(lin, mid, None)
                sol = feasible()
                if sol is not None:
                    lo, best = mid, sol
                    if mid == hi:
                        break
                else:
                    hi = mid
            if best is None:
                status = "phase1_stalled"
                break
            new = to_ctrl(best)
            nb, ng, nlin = evaluate(new)
            if nb <= beta * (1 + 1e-9):
                status = "phase1_stalled"
                break
            ctrl, beta, gamma, lin = new, nb, ng, nlin
            betas.append(min(beta, 1.0))
            gammas.append(gamma)
            continue
        if not np.any(low):
            status = "feasible"
            break
        lo, hi, best = gamma * 1e-3, gamma, None
        for _k in range(bisections):
            mid = np.sqrt(lo * hi)
            set_params(lin, 1.0, mid)
            sol = feasible()
            if sol is not None:
                hi, best = mid, sol
            else:
                lo = mid
        if best is None:
            status = "converged"
            break
        new = to_ctrl(best)
        nb, ng, nlin = evaluate(new)
        if nb < 1.0 - 1e-6 or ng >= gamma * (1 - tol):
            if nb >= 1.0 - 1e-6 and ng < gamma:
                ctrl, beta, gamma, lin = new, nb, ng, nlin
                betas.append(min(beta, 1.0))
                gammas.append(gamma)
            status = "converged"
            break
        ctrl, beta, gamma, lin = new, nb, ng, nlin
        betas.append(min(beta, 1.0))
        gammas.append(gamma)
    return DataDrivenResult(ctrl, beta >= 1.0 - 1e-6, betas, gammas, solves, time.perf_counter() - t0, status)


# ------------------------------------------------------------------------------ spec integration
def project_on_structure(problem: Any, lname: str, K: NDArray, fs: Any, z0: NDArray) -> NDArray:
    """Least-squares fit of the spec's block parameters of ``lname`` to a controller response ``K``."""
    from scipy.optimize import least_squares  # deferred: import cost

    idx = [i for i, v in enumerate(problem.variables) if v.loop == lname]
    wts = np.ones(fs.f_hz.size)
    band = problem.plans[lname].ugf_band_hz
    if band is not None:
        wts = 1.0 + 9.0 * ((fs.f_hz > band[0] / 3) & (fs.f_hz < band[1] * 3))

    def resid(zs: NDArray) -> NDArray:
        z = np.array(z0, float)
        z[idx] = zs
        C = np.broadcast_to(problem.controller(lname, fs.s(lname, False), problem.params(z), False), K.shape)
        r = np.log(C / K)
        r = r.real + 1j * np.angle(np.exp(1j * r.imag))
        return np.concatenate([wts * r.real, wts * r.imag])

    sol = least_squares(resid, np.asarray(z0, float)[idx], bounds=(0.0, 1.0), xtol=1e-10, ftol=1e-12)
    z = np.array(z0, float)
    z[idx] = sol.x
    return z


def _weights(problem: Any, lname: str) -> tuple[dict[str, NDArray], NDArray | None]:
    plan = problem.plans[lname]
    g = plan.goals
    f = plan.grid.f_hz
    aS = np.zeros(f.size)
    if g.modulus_margin_min is not None:
        aS = np.maximum(aS, g.modulus_margin_min)
    if g.s_peak_max_db is not None:
        aS = np.maximum(aS, 10 ** (-g.s_peak_max_db / 20))
    below = np.zeros(f.size)
    above = np.zeros(f.size)
    if plan.ugf_band_hz is not None:
        lo, hi = plan.ugf_band_hz
        inband = (f >= lo) & (f <= hi)
        below[f < lo] = 1.0
        above[f > hi] = 1.0
        if g.pm_min_deg is not None:
            aS[inband] = np.maximum(aS[inband], 2 * np.sin(np.radians(g.pm_min_deg) / 2))
        if g.gm_min_db is not None:
            aS[f > lo] = np.maximum(aS[f > lo], 1 - 10 ** (-g.gm_min_db / 20))
    for b in g.s_bounds:
        if b.function != "S" or b.sense != "max":
            continue  # |T| bounds and lower bounds are not convex here: left to verification / casadi polish
        sel = (np.abs(f - b.f_hz) == np.min(np.abs(f - b.f_hz))) if b.f_hz is not None else \
            (f >= b.band_hz[0]) & (f <= b.band_hz[1])
        aS[sel] = np.maximum(aS[sel], 10 ** (-b.max_db / 20))
    aS = np.maximum(aS, 0.05)  # stability guard everywhere
    low = None
    if plan.low_band is not None:
        lb = plan.low_band.f_hz
        low = (f >= lb[0]) & (f <= lb[-1])
        if not np.any(low):
            low = None
    return {"S": aS, "below": below, "above": above}, low


def tune_groups_cvxpy(spec: Any, groups: Sequence[Sequence[str]], params: dict[str, float], *, history: list,
                      stats: SolverStats, raw: bool = True, progress: Any = None,
                      extra_plants: Mapping[str, Sequence[NDArray]] | None = None
                      ) -> tuple[dict[str, float], dict[str, bool]]:
    """Tune every group loop by loop, inner -> outer, with :func:`datadriven_tune`.

    The plants of a loop are its raw-data view when it has measurements and its model view when it
    has one (both when both exist: the design is then robust over model and measurement).
    """

    params = dict(params)
    ok_groups: dict[str, bool] = {}
    for group in groups:
        ok = True
        for lname in group:
            system = NestedSystem(spec, params)
            sources = [s for s, has in (("raw", bool(system.raw_paths(lname))),
                                        ("model", system.has_model_view(lname))) if has]
            probs = {s: compile_problem(spec, loops=[lname], params=params, source=s) for s in sources}
            base = probs[sources[0]]
            z0 = base.z_of(params)
            pv = base.params(z0)
            fs = base.plans[lname].grid
            plants = []
            for s in sources:
                p = probs[s]
                fs_s = p.plans[lname].grid
                L = p.loop_L(lname, fs_s, pv)
                C = p.controller(lname, fs_s.s(lname, False), pv, False)
                G = L / C
                if fs_s.f_hz.shape != fs.f_hz.shape or not np.allclose(fs_s.f_hz, fs.f_hz):
                    G = interp_response(fs_s.f_hz, G, fs.f_hz)
                plants.append(G)
            for G in (extra_plants or {}).get(lname, ()):
                plants.append(np.asarray(G, complex))
            wts, low = _weights(base, lname)
            t0 = time.perf_counter()
            res = datadriven_tune(fs.f_hz, fs.ctrl_w[lname], plants, system.compensator(lname), weights=wts,
                                  low_band=low)
            K = res.controller.response(fs.ctrl_w[lname])
            z = project_on_structure(base, lname, K, fs, z0)
            cand = {**params, **{k: v for k, v in base.params(z).items() if k.startswith(lname + ".")}}
            ver = verify_design(spec, cand, [lname], raw=raw)
            ver0 = verify_design(spec, params, [lname], raw=raw)
            better = ver.hard_met or ver.worst_violation() < ver0.worst_violation()
            if better:
                params = cand
            ok = ok and (ver.hard_met if better else ver0.hard_met)
            stats.record(res.status, iterations=len(res.gamma_history) - 1, wall_s=time.perf_counter() - t0,
                         socp_solves=res.socp_solves)
            history.append(StartRecord(
                group=lname.partition(".")[0], start=0, stage=f"{lname}:cvxpy", solver_status=res.status,
                success=res.feasible, objective=float(res.gamma_history[-1]) if res.gamma_history else None,
                iterations=len(res.gamma_history) - 1, wall_s=res.wall_s, verified=ver.hard_met,
                worst_violation=ver.worst_violation(),
                params={k: v for k, v in cand.items() if k.startswith(lname + ".")}))
            if progress:
                progress(f"{lname}: cvxpy ({res.status}, {res.socp_solves} SOCPs)", 1, 0)
        ok_groups[group[0].partition(".")[0]] = ok
    return params, ok_groups
