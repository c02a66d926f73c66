"""casadi/IPOPT backend: the fixed-structure parameterisation of every loop at once.

Formulation (all loops of the problem jointly; outer loops see their inner loops closed in the
same expression graph).  Unknowns: the log-scaled parameters ``z`` and, per loop with a UGF goal,
``u_c = ln w_c`` of its gain crossover.  Constraints, per loop, every one written so that
``expr >= 0`` holds when the goal is met (log forms keep them O(1)):

=====================  ===============================================================================
crossover              ``ln |L(j w_c)|^2 = 0`` with ``w_c`` inside the UGF range (bounds on ``u_c``)
``ugf_hz``             ``ln |L|^2 >= 0`` on grid points below the range, ``<= 0`` above it
``pm_min_deg``         ``ln |1 + L(j w_c)|^2 >= ln (2 sin(PM/2))^2`` and ``-Im L(j w_c) >= 0``
``gm_min_db``          Nyquist curve outside a thin wedge (half-angle 10 deg) around the ray ``(-inf, -a]``,
                       ``a = 10^(-GM/20)``: ``(Re L + a + k |Im L|) / (|L| + a) >= 0`` from half the UGF up
``modulus_margin_min`` ``ln |1 + L|^2 >= ln mm^2`` on the whole grid (to Nyquist)
``s_peak_max_db``      the same with ``mm = 10^(-max_db/20)``
``s_bounds[i]``        ``|S|`` (or ``|T|``) below the bound at its frequency / on its band
pointing mask          ``ln PSD_total <= ln mask^2`` on the mask band (when ``requirements.pointing.goal``)
(implicit)             ``|1 + L| >= 0.1`` everywhere: a stability guard as systune's implicit constraints
=====================  ===============================================================================

Soft goals (``goals.soft``) get a non-negative slack added to their expressions and penalised
(weight :data:`SOFT_WEIGHT`) in the objective.  In *best-effort* mode every hard goal shares one
slack ``t`` that is minimised first (``min max`` violation as systune's hard-goal phase), the
objective second.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from ..units import TWO_PI
from .blocks import CX
from .problem import FreqSet, TuningProblem

__all__ = ["CasadiSolver", "StartResult", "SOFT_WEIGHT", "GM_WEDGE_DEG", "MM_GUARD"]

SOFT_WEIGHT = 10.0
BEST_EFFORT_WEIGHT = 1e3
GM_WEDGE_DEG = 10.0
MM_GUARD = 0.1
#: constraint screening: rows whose slack at the start exceeds this (log units) are left out unless
#: they fall on the sparse sample; rows violated at a solution are added back and the solve repeated
SCREEN_SLACK = 1.5
SCREEN_STRIDE = 6
SCREEN_ROUNDS = 5
#: IPOPT iteration cap per local solve (converging starts need 30-90; the rest are cut short)
MAX_ITER = 150
LN10 = float(np.log(10.0))


@dataclass
class StartResult:
    """Outcome of one local solve."""

    start: int
    z0: np.ndarray
    z: np.ndarray
    crossovers_hz: dict[str, float]
    objective: float
    solver_status: str
    success: bool
    iterations: int
    wall_s: float
    max_violation: float | None = None
    extra: dict[str, Any] = field(default_factory=dict)


def _ln_abs2(x: CX) -> Any:
    import casadi as ca

    return ca.log(x.abs2())


class CasadiSolver:
    """Build the NLP of a :class:`TuningProblem` once; solve it from many starts.

    Parameters
    ----------
    problem : TuningProblem
    best_effort : bool
        Relax every hard goal by one shared, minimised slack (see the module docstring).
    ipopt_options : mapping, optional
        Extra IPOPT options (``max_iter``, ``tol``, ...).
    """

    def __init__(self, problem: TuningProblem, *, best_effort: bool = False,
                 ipopt_options: Mapping[str, Any] | None = None) -> None:
        import casadi as ca

        t0 = time.perf_counter()
        self.problem = problem
        self.best_effort = best_effort
        p = problem
        z = ca.MX.sym("z", p.n)
        zs = ca.SX.sym("z", p.n)
        pv: dict[str, Any] = dict(p.fixed_params)
        for i, v in enumerate(p.variables):
            pv[v.key] = v.lower * ca.exp(zs[i] * float(np.log(v.upper / v.lower)))
        lfuns: dict[str, Any] = {}

        def lfun(lname: str) -> Any:
            # L at one frequency as an SX function of (z, data); mapped over grids below
            if lname not in lfuns:
                chain = p.chain(lname)
                d = ca.SX.sym("d", 3 * len(chain))
                fs = FreqSet(None, {k: d[3 * i] for i, k in enumerate(chain)},
                             {k: CX(d[3 * i + 1], d[3 * i + 2]) for i, k in enumerate(chain)})
                L = p.loop_L(lname, fs, pv, casadi=True)
                lfuns[lname] = ca.Function("L_" + lname.replace(".", "_"), [zs, d], [L.re, L.im])
            return lfuns[lname]

        def L_on(lname: str, fs: FreqSet) -> CX:
            D = fs.data_matrix(p.chain(lname))
            re, im = lfun(lname).map(D.shape[1])(z, ca.DM(D))
            return CX(re.T, im.T)

        def L_at(lname: str, xfit: Any, uj: Any) -> CX:
            re, im = lfun(lname)(z, xfit.data_at(p.chain(lname), uj))
            return CX(re, im)

        self.xloops = [k for k in p.loops if p.plans[k].xfit is not None]
        u = ca.MX.sym("u", len(self.xloops))
        soft_names: list[str] = []
        for k in p.loops:
            for gname in p.plans[k].goals.soft:
                soft_names.append(f"{k}:{gname}")
        sl = ca.MX.sym("s", len(soft_names))
        t = ca.MX.sym("t", 1 if best_effort else 0)
        self.soft_names = soft_names
        g_list, lbg, ubg, self.g_labels = [], [], [], []

        def add(label: str, expr: Any, lo: float = 0.0, hi: float = np.inf, relax: bool = True) -> None:
            loop, _, goal = label.partition(":")
            base = goal.split("[")[0]
            key = f"{loop}:{goal}" if f"{loop}:{goal}" in soft_names else f"{loop}:{base}"
            if relax and key in soft_names:
                expr = expr + sl[soft_names.index(key)] * (1 if np.isinf(hi) else -1)
            elif relax and best_effort:
                expr = expr + t[0] * (1 if np.isinf(hi) else -1)
            g_list.append(expr)
            n = int(expr.shape[0])
            lbg.extend([lo] * n)
            ubg.extend([hi] * n)
            self.g_labels.extend([label] * n)

        lbu, ubu = [], []
        for lname in p.loops:
            plan = p.plans[lname]
            goals = plan.goals
            soft = set(goals.soft)
            tight = plan.tighten
            L = L_on(lname, plan.grid)
            f = plan.grid.f_hz
            lnL2 = _ln_abs2(L)
            ln1L2 = _ln_abs2(1.0 + L)
            Lc = None
            if plan.xfit is not None:
                j = self.xloops.index(lname)
                lo, hi = plan.ugf_band_hz
                e = tight.get("ugf_hz", 0.0)
                lo_t, hi_t = lo * (1 + e), hi * (1 - e)
                relax_ugf = "ugf_hz" in soft or best_effort
                w_lo, w_hi = (lo_t / 3.0, hi_t * 3.0) if relax_ugf else (lo_t, hi_t)
                lbu.append(float(np.log(TWO_PI * max(w_lo, plan.xfit.band_hz[0]))))
                ubu.append(float(np.log(TWO_PI * min(w_hi, plan.xfit.band_hz[1]))))
                Lc = L_at(lname, plan.xfit, u[j])
                add(f"{lname}:crossover", _ln_abs2(Lc), 0.0, 0.0, relax=False)
                if relax_ugf:
                    add(f"{lname}:ugf_hz", u[j] - float(np.log(TWO_PI * lo_t)))
                    add(f"{lname}:ugf_hz", float(np.log(TWO_PI * hi_t)) - u[j])
                below, above = f < lo_t, f > hi_t
                if below.any():
                    add(f"{lname}:ugf_hz", lnL2[np.flatnonzero(below).tolist()])
                if above.any():
                    add(f"{lname}:ugf_hz", -lnL2[np.flatnonzero(above).tolist()])
            if goals.pm_min_deg is not None and Lc is not None:
                pm = np.radians(goals.pm_min_deg + tight.get("pm_min_deg", 0.0))
                add(f"{lname}:pm_min_deg", _ln_abs2(1.0 + Lc) - float(np.log((2 * np.sin(pm / 2)) ** 2)))
                add(f"{lname}:pm_min_deg", -Lc.im)
            if goals.gm_min_db is not None:
                a = 10 ** (-(goals.gm_min_db + tight.get("gm_min_db", 0.0)) / 20.0)
                kap = 1.0 / np.tan(np.radians(GM_WEDGE_DEG))
                start = plan.ugf_band_hz[0] / 2.0 if plan.ugf_band_hz else f[0]
                idx = np.flatnonzero(f >= start).tolist()
                if idx:
                    Li = CX(L.re[idx], L.im[idx])
                    expr = (Li.re + a + kap * ca.sqrt(Li.im * Li.im + (1e-3 * a) ** 2)) / (ca.sqrt(Li.abs2()) + a)
                    add(f"{lname}:gm_min_db", expr)
            mm_floor = []
            if goals.modulus_margin_min is not None:
                mm_floor.append(("modulus_margin_min", goals.modulus_margin_min * (1 + tight.get("modulus_margin_min", 0))))
            if goals.s_peak_max_db is not None:
                mm_floor.append(("s_peak_max_db", 10 ** (-(goals.s_peak_max_db - tight.get("s_peak_max_db", 0)) / 20)))
            for gname, mm in mm_floor:
                add(f"{lname}:{gname}", ln1L2 - float(np.log(mm**2)))
            if not mm_floor or best_effort:
                add(f"{lname}:stability_guard", ln1L2 - float(np.log(MM_GUARD**2)), relax=best_effort)
            for i, b in enumerate(goals.s_bounds):
                lim = 2.0 * (b.max_db - tight.get("s_bounds", 0.0)) / 20.0 * LN10
                if b.f_hz is not None:
                    idx = [int(np.argmin(np.abs(f - b.f_hz)))]
                else:
                    idx = np.flatnonzero((f >= b.band_hz[0]) & (f <= b.band_hz[1])).tolist()
                if b.function == "S":
                    add(f"{lname}:s_bounds[{i}]", ln1L2[idx] + lim)
                else:
                    add(f"{lname}:s_bounds[{i}]", lim - (lnL2[idx] - ln1L2[idx]))
        for axis, d in p.pointing.items():
            if d["goal"]:
                idx = np.flatnonzero(d["mask_sel"]).tolist()
                psd = p.pointing_asd2(axis, pv, casadi=True, L_on=L_on)
                add(f"{axis}:pointing_mask", ca.log(ca.DM(d["mask2"][idx])) - ca.log(psd[idx]))
        J = p.objective_value(pv, casadi=True, L_on=L_on)
        self.objective_fn = ca.Function("J", [z], [J])
        obj = J
        if soft_names:
            obj = obj + SOFT_WEIGHT * ca.sum1(sl)
        if best_effort:
            obj = obj * 1e-2 + BEST_EFFORT_WEIGHT * t[0]
        x = ca.vertcat(z, u, sl, t)
        g = ca.vertcat(*g_list) if g_list else ca.MX(0, 1)
        self.lbx = np.concatenate([np.zeros(p.n), lbu, np.zeros(len(soft_names)), np.zeros(t.shape[0])])
        self.ubx = np.concatenate([np.ones(p.n), ubu, np.full(len(soft_names), np.inf), np.full(t.shape[0], np.inf)])
        self.lbg, self.ubg = np.array(lbg, float), np.array(ubg, float)
        self.g_fn = ca.Function("g", [x], [g])
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.max_iter": MAX_ITER,
                "ipopt.tol": 1e-8, "ipopt.acceptable_tol": 1e-6, "ipopt.constr_viol_tol": 1e-7,
                "ipopt.mu_strategy": "adaptive"}
        for k, v in (ipopt_options or {}).items():
            opts[k if "." in k else f"ipopt.{k}"] = v
        self._nlp = {"x": x, "f": obj, "g": g}
        self._opts = opts
        self._solvers: dict[tuple[int, ...], Any] = {}
        self.n_constraints = int(g.shape[0])
        self._always = np.array([lab.endswith((":crossover", ":pm_min_deg")) or lo == hi
                                 for lab, lo, hi in zip(self.g_labels, self.lbg, self.ubg)], bool)
        self.build_s = time.perf_counter() - t0

    def _solver(self, rows: np.ndarray) -> Any:
        """IPOPT on the constraint rows ``rows`` (cached per row set)."""
        import casadi as ca

        key = tuple(int(i) for i in rows)
        if key not in self._solvers:
            t0 = time.perf_counter()
            nlp = dict(self._nlp)
            nlp["g"] = self._nlp["g"][list(key)] if len(key) < self.n_constraints else self._nlp["g"]
            self._solvers[key] = ca.nlpsol("nestdesign_tune", "ipopt", nlp, self._opts)
            self.build_s += time.perf_counter() - t0
        return self._solvers[key]

    def _slack(self, x: np.ndarray) -> np.ndarray:
        g = np.asarray(self.g_fn(x)).ravel()
        return np.minimum(g - self.lbg, self.ubg - g)

    def _screen(self, x0: np.ndarray) -> np.ndarray:
        """Rows near activity at ``x0`` (plus a sparse sample and the crossover/PM rows)."""
        sl = self._slack(x0)
        keep = self._always | (sl < SCREEN_SLACK) | (np.arange(sl.size) % SCREEN_STRIDE == 0)
        return np.flatnonzero(keep)

    # ------------------------------------------------------------------ helpers
    def crossover_start(self, z0: np.ndarray) -> np.ndarray:
        """``u_c`` start values: the start design's crossover inside each UGF range (else the centre)."""
        p = self.problem
        pv = p.params(z0)
        out = []
        for lname in self.xloops:
            plan = p.plans[lname]
            lo, hi = self.lbx[p.n + len(out)], self.ubx[p.n + len(out)]
            f = plan.grid.f_hz
            L = p.loop_L(lname, plan.grid, pv)
            lm = np.log(np.abs(L))
            cross = np.flatnonzero(np.sign(lm[:-1]) != np.sign(lm[1:]))
            wc = [np.log(TWO_PI * f[i]) for i in cross]
            wc = [w for w in wc if lo <= w <= hi]
            centre = 0.5 * (lo + hi)
            out.append(min(wc, key=lambda w: abs(w - centre)) if wc else centre)
        return np.array(out, float)

    def solve(self, z0: Sequence[float], start: int = 0) -> StartResult:
        """One IPOPT run from ``z0``."""
        p = self.problem
        z0 = np.clip(np.asarray(z0, float), 0.0, 1.0)
        x0 = np.concatenate([z0, self.crossover_start(z0), np.zeros(len(self.soft_names)),
                             np.ones(1 if self.best_effort else 0)])
        t0 = time.perf_counter()
        rows = self._screen(x0)
        iters, x = 0, x0
        for _ in range(SCREEN_ROUNDS):
            solver = self._solver(rows)
            sol = solver(x0=x, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg[rows], ubg=self.ubg[rows])
            st = solver.stats()
            iters += int(st.get("iter_count", 0))
            x = np.asarray(sol["x"]).ravel()
            bad = np.flatnonzero(self._slack(x) < -1e-7)
            bad = np.setdiff1d(bad, rows)
            if bad.size == 0 or not st.get("success", False):
                break
            near = np.concatenate([bad + d for d in range(-3, 4)])
            rows = np.union1d(rows, near[(near >= 0) & (near < self.n_constraints)])
        wall = time.perf_counter() - t0
        z = np.clip(x[: p.n], 0.0, 1.0)
        u = x[p.n: p.n + len(self.xloops)]
        g = np.asarray(self.g_fn(x)).ravel()
        viol = float(np.max(np.concatenate([[0.0], self.lbg - g, g - self.ubg]))) if g.size else 0.0
        status = str(st.get("return_status", "unknown"))
        return StartResult(
            start=start, z0=z0, z=z, crossovers_hz={k: float(np.exp(u[i]) / TWO_PI) for i, k in enumerate(self.xloops)},
            objective=float(self.objective_fn(z)), solver_status=status,
            success=bool(st.get("success", False)), iterations=iters, wall_s=wall,
            max_violation=viol,
            extra={"slack": float(x[-1]) if self.best_effort else None},
        )
