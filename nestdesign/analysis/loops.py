"""Loop algebra: assemble the nested loops of a spec and evaluate their responses on grids.

Conventions (DESIGN.md): negative feedback, ``L = C * P``, ``S = 1/(1+L)``, ``T = L/(1+L)``.

Views of a loop's open-loop response at frequency ``f``:

``continuous``
    ``C(s) * H(s) * P(s)`` with ``H = ZOH(fs) * exp(-s * n_c / fs)``: the continuous design model,
    including the hold and computation delay of the real-time controller (smooth, used by the tuner);
``sampled``
    ``C_d(exp(j w / fs)) * H(s) * P(s)``: the discrete controller actually run at ``fs_hz`` (its
    exact frequency response), the same hold and delay, and the continuous plant.  This is the
    standard frequency-response view of a sampled-data loop below the Nyquist frequency (it neglects
    the aliased images of ``P``, which are small where ``P`` rolls off before ``fs/2``).  Goals are
    checked on this view, on a grid reaching the Nyquist frequency.

The plant chain is evaluated block by block in signal order; an outer loop's plant includes the
inner loops closed exactly (``closed_loop`` blocks).  Matrices couple the axes: a stage (the same
loop name on every axis) whose chains hold non-diagonal matrices is assembled as a 2x2 (NxN)
frequency-response matrix, and each axis's loop is opened at its break point with the other axes'
loops closed (``L_eff,i = 1/(((I + L)^-1)_ii) - 1`` evaluated exactly).  When all matrices are
diagonal this reduces to the per-axis SISO product.

Two sources of plant data: ``model`` (fitted plant files, analytic blocks) and ``raw`` (measured
files used as FRD directly, on the measurement grid; fitted blocks with a ``measurement`` are
replaced by it).  A loop whose chain has a measurement-only block exists only in the raw view.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Mapping

import numpy as np
from numpy.typing import NDArray

from nestdesign.analysis.chain_env import ChainEnv
from nestdesign.analysis.controllers import LoopControllers
from nestdesign.analysis.coupling import coupled_open_loop
from nestdesign.analysis.open_loop_poles import rational_open_loop
from nestdesign.analysis.params import tunable_parameters
from nestdesign.errors import AnalysisError, NestDesignError, SpecError, error_context
from nestdesign.io import read_response
from nestdesign.lti.discrete import DiscreteController
from nestdesign.lti.grid import loop_grid, refine_crossings
from nestdesign.lti.interp import interp_response
from nestdesign.lti.zpk import Zpk
from nestdesign.plant import load_coupling_matrix, load_plant
from nestdesign.spec.schema import LOOP_ORDER, PlantBlock, Spec
from nestdesign.units import TWO_PI

__all__ = ["NestedSystem", "LoopResponse", "loops_of_axis"]


@dataclass
class LoopResponse:
    """Responses of one loop on one grid (all complex arrays on ``f_hz``)."""

    name: str
    f_hz: NDArray
    L: NDArray
    plant: NDArray
    controller: NDArray
    view: str
    source: str
    fs_hz: float | None

    @property
    def S(self) -> NDArray:
        """Sensitivity 1/(1+L)."""
        return 1.0 / (1.0 + self.L)

    @property
    def T(self) -> NDArray:
        """Complementary sensitivity L/(1+L)."""
        return self.L / (1.0 + self.L)


@dataclass
class NestedSystem:
    """The nested loops of a spec, evaluable at any frequencies, views and parameter values.

    Parameters
    ----------
    spec : Spec
        The validated spec.
    params : mapping, optional
        Values of compensator parameters by dotted key (``h.dws.gain.k``); overrides the spec's
        start values.
    plants : mapping, optional
        Plant models by the ``path`` a ``model`` block names (as written in the spec), used
        instead of loading that file: a drawn plant set of a Monte-Carlo run.
    matrices : mapping, optional
        Physical values of named matrices (ndarray).  They replace the matrix where a chain uses
        it as is; ``inverse: true`` uses (the implemented decoupling) keep the spec's nominal
        matrix, since the controller inverts the matrix it was given, not the true one.
    """

    spec: Spec
    params: Mapping[str, float] = field(default_factory=dict)
    plants: Mapping[str, Any] = field(default_factory=dict)
    matrices: Mapping[str, Any] = field(default_factory=dict)
    coupling_tol: float = 1e-12
    _plants: dict = field(default_factory=dict, init=False, repr=False)
    _meas: dict = field(default_factory=dict, init=False, repr=False)
    _mats: dict = field(default_factory=dict, init=False, repr=False)
    _coupled: dict = field(default_factory=dict, init=False, repr=False)
    _matinv: dict = field(default_factory=dict, init=False, repr=False)
    #: closed-loop unstable pole counts of analysed loops, by (loop, view): see analysis.core
    closed_loop_unstable: dict = field(default_factory=dict, init=False, repr=False)
    #: generalised-Nyquist verdicts of coupled stages, by (stage, view): see analysis.stage_stability
    stage_verdicts: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        known = {p.key for p in tunable_parameters(self.spec)}
        unknown = set(self.params) - known
        if unknown:
            raise SpecError(f"unknown parameter(s) {sorted(unknown)}; tunable: {sorted(known)}")
        self._plants.update(self.plants)
        unknown = set(self.matrices) - set(self.spec.matrices)
        if unknown:
            raise SpecError(f"unknown matrix name(s) {sorted(unknown)}; the spec has {sorted(self.spec.matrices)}")

    def sibling(self, plants: Mapping[str, Any] | None = None, matrices: Mapping[str, Any] | None = None,
                coupling_tol: float | None = None, measurements: Mapping[str, Any] | None = None
                ) -> "NestedSystem":
        """The same design on other plants: a Monte-Carlo draw of this (nominal) system.

        The new system shares this one's controllers (compensators, prewarp frequencies, discrete
        controllers: the implemented controller does not change with the true plant) and starts
        from its loaded files (plant models, measurements, the spec's nominal matrices, their
        inverses), so only what ``plants`` and ``matrices`` replace is evaluated anew.

        Parameters
        ----------
        plants, matrices : mapping, optional
            As the constructor's (drawn plant models by spec path, physical matrix values by name).
        coupling_tol : float, optional
            Default this system's.
        measurements : mapping, optional
            Raw responses (:class:`~nestdesign.response.FrequencyResponse`) by the spec path of the
            measurement file they replace in the raw-data view (an alternative sweep).

        Returns
        -------
        NestedSystem
        """
        for name in self.spec.matrices:
            self.matrix(name)
        s = NestedSystem(self.spec, self.params, plants=dict(plants or {}), matrices=dict(matrices or {}),
                         coupling_tol=self.coupling_tol if coupling_tol is None else coupling_tol)
        s.adopt_files(self)
        s._meas.update({str(self.spec.resolve_path(k)): v for k, v in (measurements or {}).items()})
        s.__dict__["controllers"] = self.controllers
        return s

    def adopt_files(self, other: "NestedSystem") -> None:
        """Start from the files ``other`` (a system of the same spec) has read -- plant models,
        measurements, the spec's nominal matrices and their inverses: they depend neither on the
        compensator parameters nor on this system's overrides, which keep precedence."""
        self._plants = {**other._plants, **self._plants}
        self._meas = {**other._meas, **self._meas}
        self._mats = {**other._mats, **self._mats}
        self._matinv = {**other._matinv, **self._matinv}

    # ---------------------------------------------------------------- data loading (cached)
    def _where(self, lname: str, i: int) -> str:
        a, _, n = lname.partition(".")
        return f"{self.spec.source_path or 'spec'}: axes.{a}.{n}.plant.{i}"

    def plant_model(self, path: str):
        """Fitted plant (cached) from a spec path."""

        if path not in self._plants:
            full = str(self.spec.resolve_path(path))
            try:
                self._plants[path] = load_plant(full)
            except NestDesignError as exc:  # name the plant file (a spec may use it in several blocks)
                msg = str(exc.args[0]) if exc.args else ""
                if full not in msg and str(path) not in msg:
                    exc.args = (f"plant file {full}: {msg}", *exc.args[1:])
                raise
        return self._plants[path]

    def measurement(self, path: str):
        """Raw measurement (cached) from a spec path."""

        p = str(self.spec.resolve_path(path))
        if p not in self._meas:
            self._meas[p] = read_response(p)
        return self._meas[p]

    def matrix(self, name: str) -> NDArray:
        """A top-level matrix as an ndarray."""
        if name not in self._mats:
            m = self.spec.matrices[name]
            if m.value is not None:
                self._mats[name] = np.array(m.value, dtype=float)
            else:
                self._mats[name] = np.asarray(
                    load_coupling_matrix(str(self.spec.resolve_path(m.path))).matrix, dtype=float
                )
        return self._mats[name]

    @cached_property
    def axis_names(self) -> list[str]:
        """Axes in spec order (their index is the matrix row/column)."""
        return list(self.spec.axes)

    # ---------------------------------------------------------------- compensators
    @cached_property
    def controllers(self) -> LoopControllers:
        """The loops' controllers at this system's parameter values (:mod:`.controllers`)."""
        return LoopControllers(self.spec, self.params, self._continuous_ugf)

    def compensator_values(self, lname: str) -> list[tuple[str, str, dict[str, Any]]]:
        """See :meth:`LoopControllers.compensator_values <.controllers.LoopControllers.compensator_values>`."""
        return self.controllers.compensator_values(lname)

    def compensator(self, lname: str) -> Zpk:
        """See :meth:`LoopControllers.compensator <.controllers.LoopControllers.compensator>`."""
        return self.controllers.compensator(lname)

    def ugf_goal_centre_hz(self, lname: str) -> float | None:
        """See :meth:`LoopControllers.ugf_goal_centre_hz <.controllers.LoopControllers.ugf_goal_centre_hz>`."""
        return self.controllers.ugf_goal_centre_hz(lname)

    def prewarp_hz(self, lname: str) -> float | None:
        """See :meth:`LoopControllers.prewarp_hz <.controllers.LoopControllers.prewarp_hz>`."""
        return self.controllers.prewarp_hz(lname)

    def discretization(self, lname: str) -> tuple[str, float | None]:
        """See :meth:`LoopControllers.discretization <.controllers.LoopControllers.discretization>`."""
        return self.controllers.discretization(lname)

    def discrete_compensator(self, lname: str) -> DiscreteController:
        """See :meth:`LoopControllers.discrete_compensator <.controllers.LoopControllers.discrete_compensator>`."""
        return self.controllers.discrete_compensator(lname)

    def controller_response(self, lname: str, f_hz: NDArray, view: str = "sampled") -> NDArray:
        """See :meth:`LoopControllers.controller_response <.controllers.LoopControllers.controller_response>`."""
        return self.controllers.controller_response(lname, f_hz, view)

    def _continuous_ugf(self, lname: str) -> float | None:
        """Gain crossover of the continuous view nearest the UGF goal (highest one without a goal)."""
        if not self.has_model_view(lname):
            return self.ugf_goal_centre_hz(lname)
        f_min, f_max = self.loop_band(lname)
        f = loop_grid(f_min, f_max, points_per_decade=40)

        def log_mag(ff: NDArray) -> NDArray:
            return np.log(np.abs(self.loop_response(lname, np.asarray(ff, dtype=float), view="continuous").L))

        with np.errstate(divide="ignore"):
            v = np.log(np.abs(self.loop_response(lname, f, view="continuous").L))
        v = np.where(np.isfinite(v), v, -700.0)
        crossings = refine_crossings(log_mag, f, v, xtol=1e-10, vectorized=True)
        fs = self.spec.loop(lname).fs_hz
        crossings = [c for c in crossings if fs is None or c < fs / 2]
        if not crossings:
            return self.ugf_goal_centre_hz(lname)
        goal = self.ugf_goal_centre_hz(lname)
        if goal is None:
            return float(crossings[-1])
        return float(min(crossings, key=lambda c: abs(np.log(c / goal))))

    # ---------------------------------------------------------------- plant chains
    def _scalar_block(self, lname: str, i: int, b: PlantBlock, f: NDArray, view: str, source: str) -> NDArray | None:
        """Response of a non-matrix block (from the plant-block registry); None for matrices."""
        if b.role == "matrix":
            return None
        if b.role == "data" and source != "raw":
            raise AnalysisError(
                f"{self._where(lname, i)}: a measurement-only block has no model view; "
                "add a fitted model (type: model, path: ..., measurement: ...) or analyse the raw view"
            )
        a, _, n = lname.partition(".")
        with error_context(self.spec.source_path, f"axes.{a}.{n}.plant.{i}"):
            return b.block_type.evaluate(b, f, ChainEnv(self, lname, i, view, source))

    def _raw_on(self, path: str, f: NDArray, lname: str, i: int) -> NDArray:
        m = self.measurement(path)
        if m.f_hz.shape == f.shape and np.allclose(m.f_hz, f, rtol=1e-12, atol=0):
            return m.h
        lo, hi = m.f_hz[0] * (1 - 1e-9), m.f_hz[-1] * (1 + 1e-9)
        if f[0] < lo or f[-1] > hi:
            raise AnalysisError(
                f"{self._where(lname, i)}: measurement {path} covers {m.f_hz[0]:.6g}-{m.f_hz[-1]:.6g} Hz, "
                f"the raw view needs {f[0]:.6g}-{f[-1]:.6g} Hz"
            )
        return interp_response(m.f_hz, m.h, f)

    def has_model_view(self, lname: str) -> bool:
        """False when the loop (or an inner loop it closes) needs a measurement-only block."""
        loop = self.spec.loop(lname)
        a = lname.partition(".")[0]
        for b in loop.plant:
            if b.role == "data":
                return False
            if b.role == "inner_loop" and not self.has_model_view(f"{a}.{b.loop}"):
                return False
        return True

    def raw_paths(self, lname: str) -> list[str]:
        """Measurement files that the raw view of a loop (and its inner loops) uses."""
        loop = self.spec.loop(lname)
        a = lname.partition(".")[0]
        out: list[str] = []
        for b in loop.plant:
            if b.block_type.raw_path(b):
                out.append(b.block_type.raw_path(b))
            elif b.role == "inner_loop" and not self.has_model_view(f"{a}.{b.loop}"):
                out.extend(self.raw_paths(f"{a}.{b.loop}"))
        return out

    def raw_grid(self, lname: str) -> NDArray | None:
        """Frequencies of the raw view: the overlap of the loop's measurement grids (None if none)."""
        paths = self.raw_paths(lname)
        if not paths:
            return None
        grids = [self.measurement(p).f_hz for p in paths]
        base = grids[0]
        lo = max(g[0] for g in grids)
        hi = min(g[-1] for g in grids)
        if lo > hi:
            raise AnalysisError(f"loop {lname}: its measurements do not overlap in frequency")
        return base[(base >= lo) & (base <= hi)]

    def _merged_matrices(self, lname: str) -> list[NDArray]:
        """The loop's matrices with runs of adjacent matrix blocks multiplied out (signal order)."""
        out: list[NDArray] = []
        prev_matrix = False
        for b in self.spec.loop(lname).plant:
            if b.role == "matrix":
                M = self.block_matrix(b.name, b.inverse)
                if prev_matrix:
                    out[-1] = M @ out[-1]
                else:
                    out.append(M)
            prev_matrix = b.role == "matrix"
        return out

    def _stage_is_coupled(self, loop_name: str) -> bool:
        """True when a product of adjacent matrices in some axis's chain is not diagonal.

        Adjacent matrices are multiplied first, so an optical coupling followed by its decoupling
        inverse (``M`` then ``M^-1``) leaves the stage SISO per axis, exactly.
        """
        if loop_name not in self._coupled:
            self._coupled[loop_name] = False
            for a in self.axis_names:
                if getattr(self.spec.axes[a], loop_name) is None:
                    continue
                for M in self._merged_matrices(f"{a}.{loop_name}"):
                    off = M - np.diag(np.diag(M))
                    if np.any(np.abs(off) > self.coupling_tol * max(np.abs(M).max(), 1e-300)):
                        self._coupled[loop_name] = True
        return self._coupled[loop_name]

    def _chain(self, lname: str, f: NDArray, view: str, source: str, *, closed_loops: bool = True) -> list:
        """Block responses in signal order; runs of adjacent matrices become one ``("matrix", M)``."""
        loop = self.spec.loop(lname)
        out: list = []
        for i, b in enumerate(loop.plant):
            if b.role == "inner_loop" and not closed_loops:
                continue
            if b.role == "matrix":
                M = self.block_matrix(b.name, b.inverse)
                if out and isinstance(out[-1], tuple):
                    out[-1] = ("matrix", M @ out[-1][1])
                else:
                    out.append(("matrix", M))
                continue
            out.append(self._scalar_block(lname, i, b, f, view, source))
        return out

    def block_matrix(self, name: str, inverse: bool) -> NDArray:
        """The matrix a ``matrix`` block applies: the physical value (``matrices`` override or the
        spec's), or the inverse of the spec's nominal matrix for an ``inverse: true`` block."""
        if not inverse:
            return np.asarray(self.matrices[name], dtype=float) if name in self.matrices else self.matrix(name)
        if name not in self._matinv:
            self._matinv[name] = np.linalg.inv(self.matrix(name))
        return self._matinv[name]

    def plant_response(
        self, lname: str, f_hz: NDArray, *, view: str = "sampled", source: str = "model", closed_loops: bool = True
    ) -> NDArray:
        """SISO plant of a loop: the product of its chain, (merged) matrices reduced to their own-axis element.

        For coupled stages use :meth:`loop_response`, which assembles the MIMO stage; this is the plant
        "seen by" the compensator when the matrices are diagonal.  ``closed_loops=False`` leaves out
        the inner closed loops (for callers that close them themselves).
        """
        f = np.asarray(f_hz, dtype=float)
        a = lname.partition(".")[0]
        i = self.axis_names.index(a)
        p = np.ones(f.shape, complex)
        for item in self._chain(lname, f, view, source, closed_loops=closed_loops):
            p = p * (item[1][i, i] if isinstance(item, tuple) else item)
        return p

    def _stage_open_loop(self, loop_name: str, f: NDArray, view: str, source: str) -> NDArray:
        """(n_f, n, n) open-loop matrix of a coupled stage (:func:`~.coupling.coupled_open_loop`)."""
        chains = []
        for a in self.axis_names:
            lp = getattr(self.spec.axes[a], loop_name)
            if lp is None:
                raise AnalysisError(f"stage {loop_name!r} is coupled by matrices but axis {a!r} has no such loop")
            chains.append(self._chain(f"{a}.{loop_name}", f, view, source))
        mats = [[x[1] for x in c if isinstance(x, tuple)] for c in chains]
        for m in mats[1:]:
            if len(m) != len(mats[0]) or any(not np.array_equal(x, y) for x, y in zip(m, mats[0], strict=True)):
                raise AnalysisError(f"stage {loop_name!r}: the axes' plant chains use different matrices")
        controllers = [self.controller_response(f"{a}.{loop_name}", f, view) for a in self.axis_names]
        return coupled_open_loop(chains, controllers, loop_name)

    def loop_response(
        self, lname: str, f_hz: NDArray, *, view: str = "sampled", source: str = "model"
    ) -> LoopResponse:
        """Open-loop response of ``axis.loop`` broken at its own channel (other axes closed).

        Parameters
        ----------
        lname : str
            Dotted loop name, e.g. ``h.dws``.
        f_hz : ndarray
            Frequencies in Hz.
        view : {"sampled", "continuous"}
            Controller view (see module docstring).
        source : {"model", "raw"}
            Plant data source.
        """
        if view not in ("sampled", "continuous") or source not in ("model", "raw"):
            raise ValueError(f"view must be sampled|continuous and source model|raw, got {view!r}, {source!r}")
        f = np.asarray(f_hz, dtype=float)
        a, _, loop_name = lname.partition(".")
        loop = self.spec.loop(lname)
        c = self.controller_response(lname, f, view)
        if self._stage_is_coupled(loop_name):
            Lm = self._stage_open_loop(loop_name, f, view, source)
            k = self.axis_names.index(a)
            n = len(self.axis_names)
            S = np.linalg.inv(np.eye(n)[None] + Lm)
            L = 1.0 / S[:, k, k] - 1.0
            plant = L / c
        else:
            plant = self.plant_response(lname, f, view=view, source=source)
            L = c * plant
        return LoopResponse(lname, f, L, plant, c, view, source, loop.fs_hz)

    def stage_matrix(self, loop_name: str, f_hz: NDArray, *, view: str = "sampled", source: str = "model") -> NDArray:
        """The (n_f, n, n) open-loop matrix of a stage (diagonal when uncoupled)."""
        f = np.asarray(f_hz, dtype=float)
        if self._stage_is_coupled(loop_name):
            return self._stage_open_loop(loop_name, f, view, source)
        n = len(self.axis_names)
        L = np.zeros((f.size, n, n), complex)
        for k, a in enumerate(self.axis_names):
            if getattr(self.spec.axes[a], loop_name) is not None:
                L[:, k, k] = self.loop_response(f"{a}.{loop_name}", f, view=view, source=source).L
        return L

    def closed_loop_factor(self, axis: str, factor: str, f_hz: NDArray, *, view: str = "sampled",
                           source: str = "model") -> NDArray:
        """``S.<loop>`` or ``T.<loop>`` of an axis (S = 1, T = 0 when the axis has no such loop)."""
        fn, _, loop_name = factor.partition(".")
        f = np.asarray(f_hz, dtype=float)
        if getattr(self.spec.axes[axis], loop_name) is None:
            return np.ones(f.shape, complex) if fn == "S" else np.zeros(f.shape, complex)
        r = self.loop_response(f"{axis}.{loop_name}", f, view=view, source=source)
        return r.S if fn == "S" else r.T

    def rational_open_loop(self, lname: str) -> Zpk | None:
        """See :func:`nestdesign.analysis.open_loop_poles.rational_open_loop`."""
        return rational_open_loop(self, lname)

    def loop_band(self, lname: str) -> tuple[float, float]:
        """Default analysis band of a loop: ``[f_min_hz, f_max_hz]`` or up to Nyquist."""
        loop = self.spec.loop(lname)
        if loop.fs_hz is not None:
            f_max = loop.f_max_hz or loop.fs_hz / 2.0
            if f_max > loop.fs_hz / 2.0:
                raise SpecError(
                    f"{self.spec.source_path or 'spec'}: {lname}.f_max_hz {f_max} is above the Nyquist "
                    f"frequency {loop.fs_hz / 2} Hz"
                )
            f_min = loop.f_min_hz or f_max * 1e-5
        else:
            f_max = loop.f_max_hz or 1e5
            f_min = loop.f_min_hz or 1e-4
        return f_min, f_max

    def resonance_features(self, lname: str) -> list[float]:
        """Natural frequencies (Hz) of lightly damped compensator and model roots: grid refinement hints."""
        feats = []
        zs = [self.compensator(lname)]
        loop = self.spec.loop(lname)
        for b in loop.plant:
            zb = b.block_type.rational(b, self) if b.role == "lti" else None
            if zb is not None:
                zs.append(zb)
        for z in zs:
            for r in np.concatenate([z.zeros, z.poles]):
                if abs(r) > 0 and abs(r.imag) > 0.2 * abs(r.real):
                    feats.append(abs(r) / TWO_PI)
        return feats


def loops_of_axis(spec: Spec, axis: str) -> list[str]:
    """Dotted loop names of one axis, innermost first."""
    return [f"{axis}.{n}" for n in LOOP_ORDER if getattr(spec.axes[axis], n) is not None]
