"""Data model of a compiled tuning problem: frequency sets, crossover fits, loop plans and
:class:`TuningProblem` (maps between the decision vector and named parameters, and the loop
algebra evaluated numerically or symbolically with casadi).

Decision vector
    ``z`` in ``[0, 1]^n``, one entry per tunable parameter of the loops being tuned, log-scaled
    within its bounds: ``value = lower * (upper / lower) ** z``.  :meth:`TuningProblem.params`
    is the inverse map back to named (dotted) parameters.
Crossover
    Each loop with a UGF goal gets a crossover frequency ``w_c`` as an extra decision variable
    inside the UGF range; the parameter-independent part of its loop (and of its inner loops) is
    fitted there by Chebyshev series in ``log w`` so that ``L(j w_c)`` is a smooth expression.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from nestdesign.analysis.loops import NestedSystem
from nestdesign.analysis.params import TunableParam
from nestdesign.spec.schema import Spec
from nestdesign.tuning.blocks import CX, abs2, compensator_response

__all__ = ["TuningProblem", "FreqSet", "CrossoverFit", "LoopPlan", "PointingData"]


@dataclass
class FreqSet:
    """Numeric frequencies and the parameter-independent data of every loop needed on them."""

    f_hz: NDArray
    ctrl_w: dict[str, NDArray]  # rad/s at which each loop's continuous compensator is evaluated
    fixed: dict[str, NDArray]  # hold * delay * plant blocks other than closed inner loops

    def s(self, lname: str, casadi: bool) -> Any:
        """Laplace variable at which the loop's continuous compensator is evaluated."""
        w = self.ctrl_w[lname]
        if not isinstance(w, np.ndarray):
            return CX(0.0, w)  # symbolic
        return CX(0.0, _dm(w)) if casadi else 1j * w

    def fixed_of(self, lname: str, casadi: bool) -> Any:
        """Parameter-independent part of the loop (a :class:`CX` when symbolic)."""
        g = self.fixed[lname]
        if isinstance(g, CX):
            return g
        return CX(_dm(g.real), _dm(g.imag)) if casadi else g

    def at(self, idx: Sequence[int]) -> "FreqSet":
        """The set on the frequencies ``idx`` only."""
        i = np.asarray(idx, int)
        return FreqSet(self.f_hz[i], {k: v[i] for k, v in self.ctrl_w.items()}, {k: v[i] for k, v in self.fixed.items()})

    def data_matrix(self, chain: Sequence[str]) -> NDArray:
        """Rows ``[ctrl_w, Re fixed, Im fixed]`` per loop of ``chain``, one column per frequency."""
        rows = []
        for k in chain:
            rows.extend([self.ctrl_w[k], self.fixed[k].real, self.fixed[k].imag])
        return np.array(rows, float)


def _dm(x: NDArray) -> Any:
    import casadi as ca  # deferred: import cost

    return ca.DM(np.asarray(x, float))


@dataclass
class CrossoverFit:
    """Chebyshev fits (in ``x = (ln w - mid) / half``) of the fixed parts of a loop chain on a band."""

    band_hz: tuple[float, float]
    mid: float
    half: float
    mag: dict[str, NDArray]
    phase: dict[str, NDArray]
    warp: dict[str, tuple[float | None, float | None]]  # (c, T) of Tustin loops, (None, None) else
    max_error: float

    def data_at(self, chain: Sequence[str], u: Any) -> Any:
        """Column ``[ctrl_w, Re fixed, Im fixed]`` per loop of ``chain`` at ``w = exp(u)`` (casadi)."""
        import casadi as ca  # deferred: import cost

        x = (u - self.mid) / self.half
        w = ca.exp(u)
        rows = []
        for k in chain:
            c, T = self.warp[k]
            amp = ca.exp(_clenshaw(self.mag[k], x))
            ph = _clenshaw(self.phase[k], x)
            rows.extend([c * ca.tan(w * T / 2.0) if c is not None else w, amp * ca.cos(ph), amp * ca.sin(ph)])
        return ca.vertcat(*rows)


def _clenshaw(c: NDArray, x: Any) -> Any:
    b1: Any = 0.0
    b2: Any = 0.0
    for ck in c[:0:-1]:
        b1, b2 = 2.0 * x * b1 - b2 + float(ck), b1
    return x * b1 - b2 + float(c[0])


@dataclass
class LoopPlan:
    """One loop being tuned: grid, goals, crossover band and the loops it closes."""

    name: str
    fs_hz: float | None
    grid: FreqSet
    ugf_band_hz: tuple[float, float] | None
    xfit: CrossoverFit | None
    low_band: FreqSet | None
    goals: Any
    tighten: dict[str, float] = field(default_factory=dict)
    #: grid indices where ``gain_stabilised_min_db`` is enforced (None without that goal)
    peak_idx: NDArray | None = None


@dataclass
class PointingData:
    """One axis' pointing budget on its grid: what the rms objectives and the mask goal need.

    ``sources``: ``(path factors, ASD on f_hz)`` per source; ``weights``: trapezoid weights of the
    rms band (0 outside it); ``ttl_weight2``: squared linear TTL coefficient of the axis (1 unless
    the objective is ``min_ttl``); ``mask2`` / ``mask_sel``: squared mask and the mask band;
    ``goal``: the mask is a hard goal.
    """

    freqs: FreqSet
    sources: list[tuple[tuple[Any, ...], NDArray]]
    weights: NDArray
    ttl_weight2: float
    mask2: NDArray
    mask_sel: NDArray
    goal: bool

    def at(self, idx: Sequence[int]) -> "PointingData":
        """The same budget on the grid points ``idx`` only (every term is pointwise in frequency:
        the constraint backends evaluate the mask rows they keep, not the whole grid)."""
        i = np.asarray(idx, int)
        return PointingData(self.freqs.at(i), [(path, asd[i]) for path, asd in self.sources], self.weights[i], self.ttl_weight2,
                            self.mask2[i], self.mask_sel[i], self.goal)


@dataclass
class TuningProblem:
    """A compiled tuning problem (see the module docstring).

    Attributes
    ----------
    spec : Spec
    loops : list of str
        Loops whose parameters and goals are in the problem (others are fixed).
    variables : list of TunableParam
        One per entry of the decision vector ``z``.
    fixed_params : dict
        Values of tunable parameters of loops outside the problem.
    plans : dict
        :class:`LoopPlan` per loop.
    closures : dict
        ``loop -> [(inner_loop, "T"|"S")]`` from the plant chains.
    pointing : dict
        Per axis, a :class:`FreqSet` on the pointing band with the source ASDs and mask.
    objective : str
    """

    spec: Spec
    system: NestedSystem
    loops: list[str]
    variables: list[TunableParam]
    fixed_params: dict[str, float]
    plans: dict[str, LoopPlan]
    closures: dict[str, list[tuple[str, str]]]
    pointing: dict[str, PointingData]
    objective: str
    objective_loops: list[str]
    source: str = "model"

    # ------------------------------------------------------------ maps
    @property
    def n(self) -> int:
        """Number of decision variables (without crossovers)."""
        return len(self.variables)

    def params(self, z: Sequence[float]) -> dict[str, float]:
        """Named parameters (physical units) from a decision vector."""
        z = np.clip(np.asarray(z, float), 0.0, 1.0)
        out = dict(self.fixed_params)
        for v, zi in zip(self.variables, z, strict=False):
            out[v.key] = float(v.lower * (v.upper / v.lower) ** zi)
        return out

    def z_of(self, params: Mapping[str, float]) -> NDArray:
        """Decision vector of named parameters (values clipped into the bounds)."""
        z = []
        for v in self.variables:
            val = float(params.get(v.key, v.value))
            z.append(np.log(val / v.lower) / np.log(v.upper / v.lower) if v.upper > v.lower else 0.0)
        return np.clip(np.array(z, float), 0.0, 1.0)

    def z_start(self) -> NDArray:
        """Decision vector of the spec's start values."""
        return self.z_of({v.key: v.value for v in self.variables})

    # ------------------------------------------------------------ loop algebra (numpy or casadi)
    def blocks(self, lname: str, pv: Mapping[str, Any]) -> list[tuple[str, dict[str, Any]]]:
        """``(type, values)`` of a loop's compensator blocks with parameters from ``pv``."""
        out = []
        for label, btype, vals in self.system.compensator_values(lname):
            v = dict(vals)
            for pname in list(v):
                key = f"{lname}.{label}.{pname}"
                if key in pv:
                    v[pname] = pv[key]
            out.append((btype, v))
        return out

    def controller(self, lname: str, s: Any, pv: Mapping[str, Any], casadi: bool) -> Any:
        """Continuous compensator at ``s``."""
        c = compensator_response(self.blocks(lname, pv), s)
        return CX.wrap(c) if casadi and not isinstance(c, CX) else c

    def loop_L(self, lname: str, fs: FreqSet, pv: Mapping[str, Any], casadi: bool = False) -> Any:
        """Open loop of ``lname`` on a numeric :class:`FreqSet` (inner loops closed)."""
        L = self.controller(lname, fs.s(lname, casadi), pv, casadi) * fs.fixed_of(lname, casadi)
        for inner, fn in self.closures[lname]:
            Li = self.loop_L(inner, fs, pv, casadi)
            L = L * (Li / (1.0 + Li) if fn == "T" else 1.0 / (1.0 + Li))
        return L

    def chain(self, lname: str) -> list[str]:
        """The loop and every loop it closes (recursively)."""
        out = [lname]
        for inner, _ in self.closures[lname]:
            out.extend(k for k in self.chain(inner) if k not in out)
        return out

    # ------------------------------------------------------------ objective / pointing (generic)
    def pointing_asd2(self, axis: str, pv: Mapping[str, Any], casadi: bool = False, L_on: Any = None,
                      data: PointingData | None = None) -> Any:
        """Total pointing-error PSD (rad^2/Hz) of an axis on its pointing grid.

        ``L_on(lname, freqset)`` evaluates a loop (default :meth:`loop_L`); backends pass their own.
        ``data``: the axis' budget on a subset of its grid (:meth:`PointingData.at`; default all of it).
        """
        L_on = L_on or (lambda k, fs: self.loop_L(k, fs, pv, casadi))
        d = self.pointing[axis] if data is None else data
        fs = d.freqs
        cache: dict[str, Any] = {}
        total: Any = 0.0
        for src_path, asd in d.sources:
            g2: Any = 1.0
            for factor in src_path:
                if not isinstance(factor, str):
                    g2 = g2 * float(factor) ** 2
                    continue
                fn, _, loop = factor.partition(".")
                lname = f"{axis}.{loop}"
                if lname not in fs.ctrl_w:
                    g2 = g2 * (1.0 if fn == "S" else 0.0)
                    continue
                if lname not in cache:
                    cache[lname] = L_on(lname, fs)
                L = cache[lname]
                g2 = g2 * (abs2(1.0 / (1.0 + L)) if fn == "S" else abs2(L / (1.0 + L)))
            total = total + g2 * (asd**2 if casadi is False else _dm(asd**2))
        return total

    def objective_value(self, pv: Mapping[str, Any], casadi: bool = False, L_on: Any = None) -> Any:
        """The objective in *minimisation* form, log-scaled (see :meth:`objective_display`)."""
        L_on = L_on or (lambda k, fs: self.loop_L(k, fs, pv, casadi))
        log = _lib(casadi, "log")
        sm = _lib(casadi, "sum")
        if self.objective == "max_low_freq_gain":
            terms = []
            for lname in self.objective_loops:
                fs = self.plans[lname].low_band
                L = L_on(lname, fs)
                terms.append(-sm(log(abs2(L))) / (2.0 * fs.f_hz.size))
            return sum(terms) / len(terms)
        total: Any = 0.0
        for axis, d in self.pointing.items():
            psd = self.pointing_asd2(axis, pv, casadi, L_on)
            if self.objective == "min_ttl":
                psd = psd * d.ttl_weight2
            total = total + sm(psd * (d.weights if not casadi else _dm(d.weights)))
        return 0.5 * log(total)

    def objective_display(self, j: float) -> float:
        """The objective in its physical form: geometric-mean |L| (gain) or rms (rad, m)."""
        return float(np.exp(-j)) if self.objective == "max_low_freq_gain" else float(np.exp(j))

    @property
    def objective_sense(self) -> str:
        """``"max"`` for loop gain, ``"min"`` for rms objectives."""
        return "max" if self.objective == "max_low_freq_gain" else "min"


def _lib(casadi: bool, name: str) -> Any:
    if casadi:
        import casadi as ca  # deferred: import cost

        return {"log": ca.log, "sum": ca.sum1}[name]
    return {"log": np.log, "sum": np.sum}[name]
