"""casadi/IPOPT backend: the fixed-structure parameterisation of every loop at once.

Formulation (all loops of the problem jointly; outer loops see their inner loops closed in the
same expression graph).  Unknowns: the log-scaled parameters ``z`` and, per loop with a UGF goal,
``u_c = ln w_c`` of its gain crossover.  Constraints, per loop, every one written so that
``expr >= 0`` holds when the goal is met (log forms keep them O(1)):

=====================  ===============================================================================
crossover              ``ln |L(j w_c)|^2 = 0`` with ``w_c`` inside the UGF range (bounds on ``u_c``)
``ugf_hz``             ``ln |L|^2 >= 0`` on grid points below the range, ``<= 0`` above it (every
                       crossover in the range; only ``w_c`` with ``allow_extra_crossovers``)
``pm_min_deg``         ``ln |1 + L(j w_c)|^2 >= ln (2 sin(PM/2))^2`` and ``-Im L(j w_c) >= 0``
``gm_min_db``          Nyquist curve outside a thin wedge (half-angle 10 deg) around the ray ``(-inf, -a]``,
                       ``a = 10^(-GM/20)``: ``(Re L + a + k |Im L|) / (|L| + a) >= 0`` from half the UGF up
``modulus_margin_min`` ``ln |1 + L|^2 >= ln mm^2`` on the whole grid (to Nyquist)
``s_peak_max_db``      the same with ``mm = 10^(-max_db/20)``
``s_bounds[i]``        ``|S|`` (or ``|T|``) below (``max_db``) / above (``min_db``) the bound at its
                       frequency / on its band; ``l_bounds[i]`` the same on ``|L|``
``gain_stabilised``    ``ln |L|^2 <= -2 N ln10 / 20`` on grid points above the UGF range near the loop's
                       resonances and near the local maxima of ``|L|`` at the compile-time design
pointing mask          ``ln PSD_total <= ln mask^2`` on the mask band (when ``requirements.pointing.goal``),
                       for the axes of the loops being tuned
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

from nestdesign.analysis.requirements import GoalId
from nestdesign.tuning.blocks import CX
from nestdesign.tuning.problem import FreqSet, TuningProblem
from nestdesign.units import TWO_PI

__all__ = ["CasadiSolver", "StartResult", "PredictedCrossover", "SOFT_WEIGHT", "GM_WEDGE_DEG", "MM_GUARD"]

SOFT_WEIGHT = 10.0
BEST_EFFORT_WEIGHT = 1e3
GM_WEDGE_DEG = 30.0
MM_GUARD = 0.1
#: constraint screening: rows whose slack at the start exceeds this (log units) are left out unless
#: they fall on the sparse sample; rows violated at a solution are added back and the solve repeated
SCREEN_SLACK = 0.5
SCREEN_STRIDE = 24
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
    best_effort_slack: float | None = None  # the shared hard-goal slack ``t`` (best-effort mode only)
    predicted: dict[str, "PredictedCrossover"] = field(default_factory=dict)


@dataclass(frozen=True)
class PredictedCrossover:
    """What the optimiser believes about a loop's designated crossover at its solution.

    ``ugf_hz`` is the crossover variable ``w_c / 2 pi``; ``pm_deg`` is ``180 deg + arg L(j w_c)``
    from the same expression the PM constraint uses.  Verification must find the same numbers
    (the tuner and verification share the controller, prewarp, hold and delay by construction).
    """

    ugf_hz: float
    pm_deg: float
    abs_L: float


def _pointing_key(axis: str) -> str:
    """Origin key of an axis' pointing-mask rows (their points index the axis' pointing grid)."""
    return f"{axis}:pointing"


def _ln_abs2(x: CX) -> Any:
    import casadi as ca  # deferred: import cost

    return ca.log(x.abs2())


def _gm_wedge(L: CX, a: float) -> Any:
    """The GM row: ``(Re L + a + k |Im L|) / (|L| + a)`` (``|Im L|`` smoothed at 1e-3 a), >= 0 outside
    the wedge of half-angle :data:`GM_WEDGE_DEG` around ``(-inf, -a]``."""
    import casadi as ca  # deferred: import cost

    kap = 1.0 / np.tan(np.radians(GM_WEDGE_DEG))
    return (L.re + a + kap * ca.sqrt(L.im * L.im + (1e-3 * a) ** 2)) / (ca.sqrt(L.abs2()) + a)


#: the per-point quantities every grid row is affine in: ln|L|^2, ln|1+L|^2 and the GM wedge
Q_LNL2, Q_LN1L2, Q_GM = 0, 1, 2


class CasadiSolver:
    """Build the NLP of a :class:`TuningProblem` once; solve it from many starts.

    The full constraint set (every grid point) is kept as a numeric function; each local solve
    runs IPOPT on the grid points that matter (see :data:`SCREEN_SLACK`), re-adding points the
    solution violates, so the exact-Hessian NLP stays small.  The pointing-mask rows are screened
    the same way: each is one point of its axis' pointing grid, and only the kept points' budgets
    are evaluated.  IPOPT's exact Hessian of the Lagrangian is assembled per frequency point
    (:meth:`_hess_lag`): every grid row is affine in three per-point quantities of its loop, whose
    symbolic Hessians are mapped over the kept points and weighted by the multipliers -- the same
    values as casadi's AD of the whole graph (tested to 1e-9) at about half the cost.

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
        import casadi as ca  # deferred: import cost

        t0 = time.perf_counter()
        self.problem = problem
        self.best_effort = best_effort
        p = problem
        self._z = ca.MX.sym("z", p.n)
        zs = ca.SX.sym("z", p.n)
        self._pv_sx: dict[str, Any] = dict(p.fixed_params)
        for i, v in enumerate(p.variables):
            self._pv_sx[v.key] = v.lower * ca.exp(zs[i] * float(np.log(v.upper / v.lower)))
        self._zs = zs
        self._lfuns: dict[str, Any] = {}
        self._phess: dict[str, Any] = {}
        #: IPOPT gets :meth:`_hess_lag` (False: casadi's own AD of the whole Lagrangian; same values)
        self.point_hessian = True
        self.xloops = [k for k in p.loops if p.plans[k].xfit is not None]
        self._u = ca.MX.sym("u", len(self.xloops))
        self.soft_names = [f"{k}:{g}" for k in p.loops for g in p.plans[k].goals.soft]
        self._sl = ca.MX.sym("s", len(self.soft_names))
        self._t = ca.MX.sym("t", 1 if best_effort else 0)
        self._x = ca.vertcat(self._z, self._u, self._sl, self._t)
        full = self._assemble(None)
        self.g_labels, self.lbg, self.ubg, self._origin = full["labels"], full["lbg"], full["ubg"], full["origin"]
        self.g_fn = ca.Function("g", [self._x], [full["g"]])
        self._lc_fns = {}
        for j, lname in enumerate(self.xloops):
            re, im = self._lfun(lname)(self._z, p.plans[lname].xfit.data_at(p.chain(lname), self._u[j]))
            self._lc_fns[lname] = ca.Function("Lc", [self._z, self._u], [re, im])
        self.objective_fn = ca.Function("J", [self._z], [full["J"]])
        self.lbx = np.concatenate([np.zeros(p.n), full["lbu"], np.zeros(len(self.soft_names)),
                                   np.zeros(self._t.shape[0])])
        self.ubx = np.concatenate([np.ones(p.n), full["ubu"], np.full(len(self.soft_names), np.inf),
                                   np.full(self._t.shape[0], np.inf)])
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.max_iter": MAX_ITER,
                "ipopt.tol": 1e-8, "ipopt.acceptable_tol": 1e-6, "ipopt.constr_viol_tol": 1e-7,
                "ipopt.mu_strategy": "adaptive"}
        for k, v in (ipopt_options or {}).items():
            opts[k if "." in k else f"ipopt.{k}"] = v
        self._opts = opts
        self._solvers: dict[tuple, Any] = {}
        self.n_constraints = int(self.lbg.size)
        self.build_s = time.perf_counter() - t0

    # ------------------------------------------------------------------ NLP assembly
    def _lfun(self, lname: str) -> Any:
        """L at one frequency as an SX function of (z, data); mapped over grids."""
        import casadi as ca  # deferred: import cost

        if lname not in self._lfuns:
            d, L = self._point_L(lname)
            self._lfuns[lname] = ca.Function("L_" + lname.replace(".", "_"), [self._zs, d], [L.re, L.im])
        return self._lfuns[lname]

    def _point_L(self, lname: str) -> tuple[Any, CX]:
        """``(d, L)``: the loop at one frequency as SX of the parameters and the data column ``d``
        (``[ctrl_w, Re fixed, Im fixed]`` per loop of its chain)."""
        import casadi as ca  # deferred: import cost

        chain = self.problem.chain(lname)
        d = ca.SX.sym("d", 3 * len(chain))
        fs = FreqSet(None, {k: d[3 * i] for i, k in enumerate(chain)},
                     {k: CX(d[3 * i + 1], d[3 * i + 2]) for i, k in enumerate(chain)})
        return d, self.problem.loop_L(lname, fs, self._pv_sx, casadi=True)

    def _gm_a(self, lname: str) -> float:
        """``a = 10^(-GM/20)`` of the loop's GM row (its goal plus the tightening), 1 without one."""
        plan = self.problem.plans[lname]
        if plan.goals.gm_min_db is None:
            return 1.0
        return float(10 ** (-(plan.goals.gm_min_db + plan.tighten.get("gm_min_db", 0.0)) / 20.0))

    def _point_hessian(self, lname: str) -> Any:
        """SX function ``(z, d, w) -> vec(d^2/dz^2 sum_k w_k q_k(z, d))`` of the per-point quantities
        (:data:`Q_LNL2`, :data:`Q_LN1L2`, :data:`Q_GM`) at one frequency: symbolic, so a row block's
        Hessian costs one mapped evaluation instead of forward-over-reverse sweeps of the grid."""
        import casadi as ca  # deferred: import cost

        if lname not in self._phess:
            d, L = self._point_L(lname)
            w = ca.SX.sym("w", 3)
            q = w[Q_LNL2] * _ln_abs2(L) + w[Q_LN1L2] * _ln_abs2(1.0 + L)
            if self.problem.plans[lname].goals.gm_min_db is not None:
                q = q + w[Q_GM] * _gm_wedge(L, self._gm_a(lname))
            H, _ = ca.hessian(q, self._zs)
            self._phess[lname] = ca.Function("H_" + lname.replace(".", "_"), [self._zs, d, w], [ca.vec(H)])
        return self._phess[lname]

    def _hess_lag(self, part: Mapping[str, Any]) -> Any:
        """IPOPT's Hessian of the Lagrangian of an assembled subproblem, exact: casadi's own AD of
        the objective and the generic rows, plus, per loop, the per-point Hessians of the grid rows
        (every one affine in ``q_k`` at its point, :meth:`_point_hessian`) weighted by their
        multipliers and summed."""
        import casadi as ca  # deferred: import cost

        p = self.problem
        nx, n_rows = int(self._x.shape[0]), len(part["meta"])
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", n_rows)
        lag = lam_f * part["f"]
        for r0, expr in part["generic"]:
            lag = lag + ca.dot(lam_g[r0: r0 + int(expr.shape[0])], expr)
        H = ca.hessian(lag, self._x)[0]
        # per loop, the weights w[k, point] = sum over the point's rows of coef * lam_g[row], as a
        # sparse (k, point) x row matrix (one entry per row and quantity)
        trip: dict[str, tuple[list[int], list[int], list[float]]] = {}
        for r, m in enumerate(part["meta"]):
            if m is not None:
                rr, cc, vv = trip.setdefault(m[0], ([], [], []))
                n_pts = part["subsets"][m[0]].f_hz.size
                for k, coef in m[2]:
                    rr.append(k * n_pts + m[1])
                    cc.append(r)
                    vv.append(coef)
        Hz = ca.MX(p.n, p.n)
        for lname, (rr, cc, vv) in trip.items():
            fs = part["subsets"][lname]
            n_pts = fs.f_hz.size
            A = ca.DM.triplet(rr, cc, ca.DM(vv), 3 * n_pts, n_rows)
            W = ca.reshape(ca.mtimes(A, lam_g), n_pts, 3).T
            D = ca.DM(fs.data_matrix(p.chain(lname)))
            Hz = Hz + ca.reshape(ca.sum2(self._point_hessian(lname).map(n_pts)(self._z, D, W)), p.n, p.n)
        H = H + ca.diagcat(Hz, ca.MX(nx - p.n, nx - p.n))
        return ca.Function("nestdesign_hess_lag", [self._x, ca.MX.sym("p", 0), lam_f, lam_g], [ca.triu(H)],
                           ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])

    def _L_on(self, lname: str, fs: FreqSet) -> CX:
        import casadi as ca  # deferred: import cost

        D = fs.data_matrix(self.problem.chain(lname))
        re, im = self._lfun(lname).map(D.shape[1])(self._z, ca.DM(D))
        return CX(re.T, im.T)

    def _assemble(self, sel: Mapping[str, np.ndarray] | None, keep: set | None = None) -> dict[str, Any]:
        """Constraints and objective on the grid points ``sel[loop]`` (all points when None).

        ``keep``: the ``(label, point)`` rows to include (rows without a grid point always are).
        """
        import casadi as ca  # deferred: import cost

        p = self.problem
        u, sl, t, best_effort, soft_names = self._u, self._sl, self._t, self.best_effort, self.soft_names
        g_list: list[Any] = []
        lbg: list[float] = []
        ubg: list[float] = []
        labels: list[str] = []
        origin: list[tuple[str, int]] = []
        meta: list[tuple[str, int, tuple[tuple[int, float], ...]] | None] = []  # per row (see add)
        generic: list[tuple[int, Any]] = []  # (first row, expression) of the generic blocks
        subsets: dict[str, FreqSet] = {}

        def add(loop: str, gid: GoalId, expr: Any, pts: Sequence[int] | None = None, lo: float = 0.0,
                hi: float = np.inf, relax: bool = True, grid: str | None = None,
                prim: Sequence[tuple[int, float]] | None = None, loc: Sequence[int] | None = None) -> None:
            """Rows ``expr`` (at grid points ``pts``).  ``prim``: the rows are ``c + sum(coef q_k)``
            of the per-point quantities ``q_k`` of ``loop`` at its subset positions ``loc`` (their
            Hessian is assembled per point, see :meth:`_hess_lag`); else they are generic."""
            label = f"{loop}:{gid}"
            if keep is not None and pts is not None:
                m = [i for i, q in enumerate(pts) if (label, int(q)) in keep]
                if not m:
                    return
                if len(m) < len(pts):
                    expr, pts = expr[m], [pts[i] for i in m]
                    loc = None if loc is None else [loc[i] for i in m]
            key = label if label in soft_names else f"{loop}:{gid.name}"
            if relax and key in soft_names:
                expr = expr + sl[soft_names.index(key)] * (1 if np.isinf(hi) else -1)
            elif relax and best_effort:
                expr = expr + t[0] * (1 if np.isinf(hi) else -1)
            g_list.append(expr)
            n = int(expr.shape[0])
            if prim is None:
                generic.append((len(lbg), expr))
                meta.extend([None] * n)
            else:
                meta.extend((loop, int(i), tuple(prim)) for i in loc)
            lbg.extend([lo] * n)
            ubg.extend([hi] * n)
            labels.extend([label] * n)
            origin.extend([(grid or loop, int(i)) for i in pts] if pts is not None else [(loop, -1)] * n)

        lbu, ubu = [], []
        for lname in p.loops:
            plan = p.plans[lname]
            goals = plan.goals
            soft = set(goals.soft)
            tight = plan.tighten
            gidx = np.arange(plan.grid.f_hz.size) if sel is None else np.asarray(sel[lname], int)
            fs = plan.grid if sel is None else plan.grid.at(gidx)
            subsets[lname] = fs
            f = fs.f_hz
            L = self._L_on(lname, fs)
            lnL2 = _ln_abs2(L)
            ln1L2 = _ln_abs2(1.0 + L)

            def rows(mask: np.ndarray, gidx: np.ndarray = gidx) -> tuple[list[int], np.ndarray]:
                loc = np.flatnonzero(mask)
                return loc.tolist(), gidx[loc]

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
                re, im = self._lfun(lname)(self._z, plan.xfit.data_at(p.chain(lname), u[j]))
                Lc = CX(re, im)
                add(lname, GoalId("crossover"), _ln_abs2(Lc), None, 0.0, 0.0, relax=False)
                if relax_ugf:
                    add(lname, GoalId("ugf_hz"), u[j] - float(np.log(TWO_PI * lo_t)))
                    add(lname, GoalId("ugf_hz"), float(np.log(TWO_PI * hi_t)) - u[j])
                if not goals.allow_extra_crossovers:
                    # every crossover in the range: |L| >= 1 below it, <= 1 above it
                    for mask, sign in ((f < lo_t, 1.0), (f > hi_t, -1.0)):
                        loc, pts = rows(mask)
                        if loc:
                            add(lname, GoalId("ugf_hz"), sign * lnL2[loc], pts, prim=((Q_LNL2, sign),), loc=loc)
            if goals.gain_stabilised_min_db is not None and plan.peak_idx is not None:
                lim = 2.0 * (goals.gain_stabilised_min_db + tight.get("gain_stabilised_min_db", 0.0)) / 20.0 * LN10
                loc, pts = rows(np.isin(gidx, plan.peak_idx))
                if loc:
                    add(lname, GoalId("gain_stabilised_min_db"), -lim - lnL2[loc], pts, prim=((Q_LNL2, -1.0),),
                        loc=loc)
            if goals.pm_min_deg is not None and Lc is not None:
                pm = np.radians(goals.pm_min_deg + tight.get("pm_min_deg", 0.0))
                add(lname, GoalId("pm_min_deg"), _ln_abs2(1.0 + Lc) - float(np.log((2 * np.sin(pm / 2)) ** 2)))
                add(lname, GoalId("pm_min_deg"), -Lc.im)
            if goals.gm_min_db is not None:
                start = plan.ugf_band_hz[0] / 2.0 if plan.ugf_band_hz else plan.grid.f_hz[0]
                loc, pts = rows(f >= start)
                if loc:
                    expr = _gm_wedge(CX(L.re[loc], L.im[loc]), self._gm_a(lname))
                    add(lname, GoalId("gm_min_db"), expr, pts, prim=((Q_GM, 1.0),), loc=loc)
            mm_floor = []
            if goals.modulus_margin_min is not None:
                mm_floor.append(("modulus_margin_min",
                                 goals.modulus_margin_min * (1 + tight.get("modulus_margin_min", 0))))
            if goals.s_peak_max_db is not None:
                mm_floor.append(("s_peak_max_db",
                                 10 ** (-(goals.s_peak_max_db - tight.get("s_peak_max_db", 0)) / 20)))
            all_loc, all_pts = rows(np.ones(f.size, bool))
            for gname, mm in mm_floor:
                add(lname, GoalId(gname), ln1L2 - float(np.log(mm**2)), all_pts, prim=((Q_LN1L2, 1.0),), loc=all_loc)
            if not mm_floor or best_effort:
                add(lname, GoalId("stability_guard"), ln1L2 - float(np.log(MM_GUARD**2)), all_pts, relax=best_effort,
                    prim=((Q_LN1L2, 1.0),), loc=all_loc)
            for kind, bounds in (("s_bounds", goals.s_bounds), ("l_bounds", goals.l_bounds)):
                for i, b in enumerate(bounds):
                    fg = plan.grid.f_hz
                    if b.f_hz is not None:
                        mask = np.isin(gidx, [int(np.argmin(np.abs(fg - b.f_hz)))])
                    else:
                        mask = (f >= b.band_hz[0]) & (f <= b.band_hz[1])
                    loc, pts = rows(mask)
                    if not loc:
                        continue
                    # ln|X|^2 of the bounded response, and the bound with its safety margin, both signed
                    # so that "expr >= 0" means met
                    fn = getattr(b, "function", "L")
                    ln_x2 = {"S": -ln1L2[loc], "T": lnL2[loc] - ln1L2[loc], "L": lnL2[loc]}[fn]
                    sign = 1.0 if b.sense == "max" else -1.0
                    lim = 2.0 * (b.limit_db - sign * tight.get(kind, 0.0)) / 20.0 * LN10
                    prim = {"S": ((Q_LN1L2, sign),), "T": ((Q_LNL2, -sign), (Q_LN1L2, sign)), "L": ((Q_LNL2, -sign),)}[fn]
                    add(lname, GoalId(kind, i), sign * (lim - ln_x2), pts, prim=prim, loc=loc)
        tuned_axes = {k.partition(".")[0] for k in p.loops}
        for axis, d in p.pointing.items():
            if d.goal and axis in tuned_axes:  # another axis' budget does not depend on these loops
                # pointwise rows on the mask band (origin: the axis' pointing grid), screened like the rest
                idx = np.flatnonzero(d.mask_sel)
                if sel is not None:
                    idx = np.intersect1d(idx, sel.get(_pointing_key(axis), []))
                if idx.size:
                    di = d.at(idx)
                    psd = p.pointing_asd2(axis, self._pv_sx, casadi=True, L_on=self._L_on, data=di)
                    add(axis, GoalId("pointing_mask"), ca.log(ca.DM(di.mask2)) - ca.log(psd), idx.tolist(),
                        grid=_pointing_key(axis))
        J = p.objective_value(self._pv_sx, casadi=True, L_on=self._L_on)
        obj = J
        if soft_names:
            obj = obj + SOFT_WEIGHT * ca.sum1(sl)
        if best_effort:
            obj = obj * 1e-2 + BEST_EFFORT_WEIGHT * t[0]
        g = ca.vertcat(*g_list) if g_list else ca.MX(0, 1)
        return {"g": g, "f": obj, "J": J, "lbg": np.array(lbg, float), "ubg": np.array(ubg, float),
                "labels": labels, "origin": origin, "lbu": np.array(lbu, float), "ubu": np.array(ubu, float),
                "meta": meta, "generic": generic, "subsets": subsets}

    def _solver(self, rows: np.ndarray) -> tuple[Any, np.ndarray, np.ndarray]:
        """IPOPT on the constraint rows ``rows`` (cached per row set) and their bounds."""
        import casadi as ca  # deferred: import cost

        key = tuple(int(r) for r in rows)
        if key not in self._solvers:
            t0 = time.perf_counter()
            sel = self._points(rows)
            keep = {(self.g_labels[r], self._origin[r][1]) for r in key}
            part = self._assemble(sel, keep)
            nlp = {"x": self._x, "f": part["f"], "g": part["g"]}
            opts = {**self._opts, "hess_lag": self._hess_lag(part)} if self.point_hessian else self._opts
            self._solvers[key] = (ca.nlpsol("nestdesign_tune", "ipopt", nlp, opts), part["lbg"], part["ubg"])
            self.build_s += time.perf_counter() - t0
        return self._solvers[key]

    def _slack(self, x: np.ndarray) -> np.ndarray:
        g = np.asarray(self.g_fn(x)).ravel()
        return np.minimum(g - self.lbg, self.ubg - g)

    def _points(self, rows: np.ndarray) -> dict[str, np.ndarray]:
        """Grid points of the given constraint rows, per loop (plus the ends of each grid)."""
        out: dict[str, set[int]] = {k: {0, self.problem.plans[k].grid.f_hz.size - 1} for k in self.problem.loops}
        out.update({_pointing_key(a): set() for a in self.problem.pointing})
        for r in rows:
            loop, i = self._origin[int(r)]
            if i >= 0 and loop in out:
                out[loop].add(i)
        return {k: np.array(sorted(v), int) for k, v in out.items()}

    def _screen(self, x0: np.ndarray) -> np.ndarray:
        """Constraint rows near activity at ``x0`` plus a sparse sample (and every row without a point)."""
        sl = self._slack(x0)
        nopoint = np.array([o[1] < 0 for o in self._origin], bool)
        keep = nopoint | (sl < SCREEN_SLACK) | (np.arange(sl.size) % SCREEN_STRIDE == 0)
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

    def screen(self, zs: np.ndarray) -> list[tuple[float, float]]:
        """``(worst constraint violation, objective)`` of the full numeric model at each row of ``zs``
        (the crossover variables at the design's own crossing; the crossover rows themselves are
        left out): cheap, used to pick start points before any local solve."""
        keep = np.array([not lab.endswith(":crossover") for lab in self.g_labels], bool)
        out = []
        n_extra = len(self.soft_names) + (1 if self.best_effort else 0)
        for z in np.atleast_2d(zs):
            x = np.concatenate([z, self.crossover_start(z), np.zeros(n_extra)])
            if self.best_effort:
                x[-1] = 0.0
            g = np.asarray(self.g_fn(x)).ravel()
            v = np.maximum(self.lbg - g, g - self.ubg)[keep]
            out.append((float(np.max(v, initial=0.0)), float(self.objective_fn(z))))
        return out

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
            solver, lbg, ubg = self._solver(rows)
            sol = solver(x0=x, lbx=self.lbx, ubx=self.ubx, lbg=lbg, ubg=ubg)
            st = solver.stats()
            iters += int(st.get("iter_count", 0))
            x = np.asarray(sol["x"]).ravel()
            bad = np.setdiff1d(np.flatnonzero(self._slack(x) < -1e-7), rows)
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
        predicted = {}
        for i, k in enumerate(self.xloops):
            re, im = (float(v) for v in self._lc_fns[k](z, u))
            predicted[k] = PredictedCrossover(float(np.exp(u[i]) / TWO_PI),
                                              float(180.0 + np.degrees(np.arctan2(im, re))), float(np.hypot(re, im)))
        return StartResult(
            start=start, z0=z0, z=z, crossovers_hz={k: float(np.exp(u[i]) / TWO_PI) for i, k in enumerate(self.xloops)},
            objective=float(self.objective_fn(z)), solver_status=status,
            success=bool(st.get("success", False)), iterations=iters, wall_s=wall,
            max_violation=viol,
            best_effort_slack=float(x[-1]) if self.best_effort else None, predicted=predicted,
        )
