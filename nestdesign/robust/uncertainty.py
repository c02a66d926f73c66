"""Uncertain plants and matrices of a spec, and reproducible draws of plant sets.

:func:`build_uncertainty` reads the spec's ``uncertainty`` / ``measurements`` keys (see
:mod:`nestdesign.spec.uncertainty`) once; :meth:`Uncertainty.draw` then turns ``(seed, index)``
alone into a :class:`PlantSet`, so a draw is the same on any worker and for any number of workers.
Every uncertain item has its own random stream ``SeedSequence(seed, spawn_key=(index, item))``
(the same as ``SeedSequence(seed).spawn(...)[index]`` one level down), so adding an uncertain
block does not change the draws of the others.

Draws from a fit happen in the fit's own parametrisation (:class:`~nestdesign.plant.FitCovariance`:
log frequencies and damping of stable poles, root real and log-imaginary parts, log gain,
normalised delay): ``x = x_fit + A z`` with ``A A^T = C`` (eigen-decomposition; a numerically
negative eigenvalue is clipped at 0) and ``z ~ N(0, I)``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from nestdesign.errors import FitQualityWarning, SpecError
from nestdesign.fit import fit_plant
from nestdesign.fit.nls import Structure, roots_from_parameters
from nestdesign.io import read_response
from nestdesign.lti.zpk import root_to_hz_q
from nestdesign.plant import PlantModel, load_coupling_matrix, load_plant
from nestdesign.response import FrequencyResponse
from nestdesign.spec.schema import Spec
from nestdesign.spec.uncertainty import MatrixUncertainty, PlantUncertainty, Range

__all__ = ["PlantSet", "FitSampler", "UncertainPlant", "UncertainMatrix", "Uncertainty", "build_uncertainty",
           "draw_seed", "plant_parameters", "SIM_STREAM"]

#: spawn-key slot of the simulation seed of a draw (after every uncertain item)
SIM_STREAM = 1_000_000


def draw_seed(seed: int, index: int, item: int) -> np.random.SeedSequence:
    """The random stream of one item of draw ``index`` (depends on (seed, index, item) only)."""
    return np.random.SeedSequence(int(seed), spawn_key=(int(index), int(item)))


@dataclass(frozen=True)
class PlantSet:
    """One drawn set of plants and matrices: what :func:`nestdesign.analysis.analyze` takes.

    ``index`` is None for the nominal set; ``plants`` are keyed by the spec path of the model
    block, ``matrices`` (physical values) by matrix name; ``parameters`` holds the drawn values
    readably (gain, delay, roots as f_hz/q; which sweep; matrix elements); ``measurements`` the raw
    sweeps a draw uses in place of a block's ``measurement`` (the loops holding that block are then
    judged on their raw-data view).
    """

    index: int | None
    plants: dict[str, PlantModel]
    matrices: dict[str, NDArray]
    parameters: dict[str, Any] = field(default_factory=dict)
    #: raw sweeps used as measured (``sweeps: raw``), by the ``measurement`` path they replace
    measurements: dict[str, FrequencyResponse] = field(default_factory=dict)


def plant_parameters(m: PlantModel, sweep: int | None = None) -> dict[str, Any]:
    """Readable parameters of a plant: gain, delay, roots as [f_hz, q] (one entry per pair)."""

    def roots(r: NDArray) -> list[list[float]]:
        up = sorted((x for x in r if x.imag >= 0), key=abs)
        return [[round(float(f), 9), round(float(q), 6)] for f, q in map(root_to_hz_q, up)]

    d: dict[str, Any] = {"gain": float(m.k), "delay_s": float(m.delay_s), "poles_hz_q": roots(m.poles),
                         "zeros_hz_q": roots(m.zeros)}
    if sweep is not None:
        d["sweep"] = sweep
    return d


# ------------------------------------------------------------------------------ samplers
@dataclass(frozen=True, eq=False)
class FitSampler:
    """Draws plants from one fit's parameter covariance (see module docstring)."""

    model: PlantModel
    structure: Structure
    factor: NDArray
    gain_scale: float
    sign: float

    @classmethod
    def of(cls, model: PlantModel, where: str) -> "FitSampler":
        """The sampler of a fitted model; SpecError when the model file carries no covariance."""
        fc = model.fit_covariance
        if fc is None:
            raise SpecError(f"{where}: uncertainty: fit needs the fit's covariance, but {model.name or 'the plant'} "
                            "has none (fitted before fit_covariance was stored, or hand-written): refit it with "
                            "`nestdesign fit`, or give explicit ranges")
        c = fc.matrix
        if not np.all(np.isfinite(c)):
            raise SpecError(f"{where}: the fit covariance of {model.name or 'the plant'} is not finite "
                            "(an unidentifiable parameter); give explicit ranges instead")
        w, v = np.linalg.eigh(0.5 * (c + c.T))
        factor = v * np.sqrt(np.clip(w, 0.0, None))[None, :]
        st = Structure(**dict(fc.structure))
        nz = st.n_real_zeros + 2 * st.n_pair_zeros + fc.fixed_zeros_rad_s.size
        np_ = st.n_real_poles + 2 * st.n_pair_poles + fc.fixed_poles_rad_s.size
        return cls(model, st, factor, float(fc.w0_rad_s) ** (np_ - nz), 1.0 if model.k >= 0 else -1.0)

    def from_vector(self, x: NDArray) -> PlantModel:
        """The plant of a parameter vector (normalised units -> rad/s)."""
        fc = self.model.fit_covariance
        w0 = fc.w0_rad_s
        z, p, g, tau = roots_from_parameters(x, self.structure)
        delay = self.model.delay_s if tau is None else max(tau / w0, 0.0)
        return PlantModel(zeros=np.concatenate([z * w0, fc.fixed_zeros_rad_s]),
                          poles=np.concatenate([p * w0, fc.fixed_poles_rad_s]),
                          k=self.sign * float(np.exp(g)) * self.gain_scale, delay_s=delay,
                          band_hz=self.model.band_hz, name=self.model.name)

    def draw(self, rng: np.random.Generator) -> PlantModel:
        """One plant from ``N(x_fit, C)``."""
        x0 = self.model.fit_covariance.x
        return self.from_vector(x0 + self.factor @ rng.standard_normal(x0.size))


def _perturb(nominal: float, r: Range, rng: np.random.Generator) -> float:
    base = nominal if r.value is None else float(r.value)
    u = rng.uniform(-1.0, 1.0) if r.distribution == "uniform" else rng.standard_normal()
    return base + u * r.half_width(base)


def _scale_roots(roots: NDArray, r_f: Range | None, r_q: Range | None, rng: np.random.Generator) -> NDArray:
    """Each real root / conjugate pair moved in natural frequency (Q kept) and, for pairs, in Q."""
    out = []
    for x in roots:
        if x.imag < 0 or x == 0:
            if x == 0:
                out.append(x)
            continue
        wn = abs(x)
        f, q = root_to_hz_q(x)
        wn2 = wn * (_perturb(f, r_f, rng) / f) if r_f is not None else wn
        wn2 = abs(wn2)
        if x.imag == 0:
            out.append(complex(np.sign(x.real) * wn2, 0.0))
            continue
        q2 = q
        if r_q is not None:
            q2 = _perturb(q, r_q, rng)
            q2 = np.sign(q) * max(abs(q2), 0.5 + 1e-6)
        re = -wn2 / (2.0 * q2)
        im = np.sqrt(max(wn2**2 - re**2, 0.0))
        out += [complex(re, im), complex(re, -im)]
    return np.array(out, dtype=complex)


@dataclass(frozen=True, eq=False)
class UncertainPlant:
    """A ``model`` block's plant: its sweeps (nominal file first), their samplers, its ranges."""

    path: str
    where: str
    models: tuple[PlantModel, ...]
    uncertainty: PlantUncertainty | None
    samplers: tuple[FitSampler, ...] = ()
    #: ``sweeps: raw``: the block's ``measurement`` path and the alternative sweeps as read
    measurement: str | None = None
    raw: tuple[FrequencyResponse, ...] = ()

    @property
    def n_sweeps(self) -> int:
        """The nominal sweep and every alternative one."""
        return len(self.models) + len(self.raw)

    def raw_sweep(self, k: int) -> tuple[FrequencyResponse, dict[str, Any]]:
        """Sweep ``k`` (``k >= len(models)``: one of the raw ones) and its readable parameters."""
        resp = self.raw[k - len(self.models)]
        return resp, {"sweep": k, "raw": resp.source.path if resp.source else None}

    def draw(self, rng: np.random.Generator) -> tuple[PlantModel, dict[str, Any], FrequencyResponse | None]:
        """One plant, its readable parameters, and the raw sweep it stands for (or None)."""
        n = self.n_sweeps
        k = int(rng.integers(n)) if n > 1 else 0
        if k >= len(self.models):  # a raw sweep: the loops holding the block see it as measured
            resp, par = self.raw_sweep(k)
            return self.models[0], par, resp
        u = self.uncertainty
        m = self.samplers[k].draw(rng) if u is not None and u.fit else self.models[k]
        if u is not None and (u.gain or u.delay_s or u.f_hz or u.q):
            gain = _perturb(m.k, u.gain, rng) if u.gain else m.k
            delay = max(_perturb(m.delay_s, u.delay_s, rng), 0.0) if u.delay_s else m.delay_s
            zeros, poles = m.zeros, m.poles
            if u.f_hz or u.q:
                zeros = _scale_roots(m.zeros, u.f_hz, u.q, rng)
                poles = _scale_roots(m.poles, u.f_hz, u.q, rng)
            m = PlantModel(zeros=zeros, poles=poles, k=gain, delay_s=delay, band_hz=m.band_hz, name=m.name)
        return m, plant_parameters(m, k if n > 1 else None), None


@dataclass(frozen=True, eq=False)
class UncertainMatrix:
    """A matrix whose physical value is drawn elementwise."""

    name: str
    nominal: NDArray
    sigma: NDArray | None
    uncertainty: MatrixUncertainty
    #: the fit's element covariance (row-major elements), None: independent elements of ``sigma``
    covariance: NDArray | None = None

    @cached_property
    def factor(self) -> NDArray | None:
        """``A`` with ``A A^T = covariance`` (eigen-decomposition, negative eigenvalues clipped at 0)."""
        if self.covariance is None:
            return None
        w, v = np.linalg.eigh(0.5 * (self.covariance + self.covariance.T))
        return v * np.sqrt(np.clip(w, 0.0, None))[None, :]

    def draw(self, rng: np.random.Generator) -> NDArray:
        """One physical matrix."""
        u = self.uncertainty
        shape = self.nominal.shape
        if u.fit:
            if self.covariance is not None:
                return self.nominal + (self.factor @ rng.standard_normal(self.nominal.size)).reshape(shape)
            return self.nominal + self.sigma * rng.standard_normal(shape)
        half = np.full(shape, u.abs) if u.abs is not None else u.rel * np.abs(self.nominal)
        z = rng.uniform(-1.0, 1.0, shape) if u.distribution == "uniform" else rng.standard_normal(shape)
        return self.nominal + half * z


@dataclass(frozen=True, eq=False)
class Uncertainty:
    """Every uncertain item of a spec, in a fixed order (their index is their random stream)."""

    plants: tuple[UncertainPlant, ...]
    matrices: tuple[UncertainMatrix, ...]

    @property
    def empty(self) -> bool:
        """Nothing is uncertain."""
        return not self.plants and not self.matrices

    def describe(self) -> dict[str, Any]:
        """What is drawn, for the output file."""
        return {
            "plants": {p.path: {"uncertainty": None if p.uncertainty is None else
                                p.uncertainty.model_dump(exclude_none=True, exclude_defaults=True),
                                "sweeps": p.n_sweeps} for p in self.plants},
            "matrices": {m.name: m.uncertainty.model_dump(exclude_none=True, exclude_defaults=True)
                         for m in self.matrices},
        }

    def nominal(self) -> PlantSet:
        """The nominal plant set (the spec's own files)."""
        return PlantSet(None, {p.path: p.models[0] for p in self.plants}, {}, {})

    def draw(self, seed: int, index: int) -> PlantSet:
        """Draw ``index`` of the run seeded ``seed``."""
        plants: dict[str, PlantModel] = {}
        mats: dict[str, NDArray] = {}
        par: dict[str, Any] = {}
        meas: dict[str, FrequencyResponse] = {}
        for i, p in enumerate(self.plants):
            rng = np.random.default_rng(draw_seed(seed, index, i))
            plants[p.path], par[p.path], resp = p.draw(rng)
            if resp is not None:
                meas[p.measurement] = resp
        for j, m in enumerate(self.matrices):
            rng = np.random.default_rng(draw_seed(seed, index, len(self.plants) + j))
            mats[m.name] = m.draw(rng)
            par[f"matrices.{m.name}"] = mats[m.name].tolist()
        return PlantSet(index, plants, mats, par, meas)

    def scenarios_over_measurements(self) -> list[PlantSet]:
        """One plant set per listed sweep (sweep k of every plant together; plants with fewer
        sweeps keep their last one): the scenarios of ``tuning.robust.source: measurements``."""
        n = max((p.n_sweeps for p in self.plants), default=1)
        out = []
        for k in range(n):
            plants, par, meas = {}, {}, {}
            for p in self.plants:
                kk = min(k, p.n_sweeps - 1)
                if kk < len(p.models):
                    plants[p.path] = p.models[kk]
                    par[p.path] = plant_parameters(p.models[kk], kk)
                else:
                    resp, par[p.path] = p.raw_sweep(kk)
                    plants[p.path], meas[p.measurement] = p.models[0], resp
            out.append(PlantSet(k, plants, {}, par, meas))
        return out


def _read_sweep(path: str, where: str) -> FrequencyResponse:
    try:
        return read_response(path)
    except FileNotFoundError:
        raise SpecError(f"{where}.measurements: {path}: file not found") from None


def _fit_like(nominal: PlantModel, path: str, where: str) -> PlantModel:
    """Fit an alternative sweep with the nominal fit's settings and order."""
    settings = dict(nominal.provenance.get("settings") or {})
    band = settings.get("band_hz")
    delay = settings.get("delay", "auto")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        resp = _read_sweep(path, where)
        m = fit_plant(resp, band_hz=None if band is None else tuple(band),
                      order=(nominal.zeros.size, nominal.poles.size),
                      delay=tuple(delay) if isinstance(delay, list) else delay,
                      stable=bool(settings.get("stable", True)))
    for w in caught:
        if issubclass(w.category, FitQualityWarning):
            warnings.warn(f"{where}.measurements: {path}: {w.message}", FitQualityWarning, stacklevel=3)
    return replace(m, name=f"{nominal.name or 'plant'}@{path}")


def build_uncertainty(spec: Spec) -> Uncertainty:
    """The uncertain plants (each plant file once) and matrices of a spec, in spec order.

    Parameters
    ----------
    spec : Spec
        The spec; plant blocks with ``uncertainty`` or ``measurements`` and matrices with
        ``uncertainty`` are collected.

    Returns
    -------
    Uncertainty
    """
    plants: dict[str, UncertainPlant] = {}
    src = spec.source_path or "spec"
    for lname in spec.loop_names():
        a, _, n = lname.partition(".")
        for i, b in enumerate(spec.loop(lname).plant):
            path = b.block_type.model_path(b)
            if path is None or (b.uncertainty is None and not b.measurements) or path in plants:
                continue
            where = f"{src}: axes.{a}.{n}.plant.{i}"
            nominal = load_plant(spec.resolve_path(path))
            raw: tuple[FrequencyResponse, ...] = ()
            raw_file = b.block_type.raw_path(b)
            if b.uncertainty is not None and b.uncertainty.sweeps == "raw":
                if not raw_file:
                    raise SpecError(f"{where}: uncertainty.sweeps: raw needs the block's own measurement: "
                                    "(the raw file the alternative sweeps stand in for)")
                if not b.measurements:
                    raise SpecError(f"{where}: uncertainty.sweeps: raw needs measurements: [...] (the sweeps)")
                models = [nominal]
                raw = tuple(_read_sweep(str(spec.resolve_path(p)), where) for p in b.measurements)
            else:
                models = [nominal] + [_fit_like(nominal, str(spec.resolve_path(p)), where)
                                      for p in b.measurements or ()]
            samplers: tuple[FitSampler, ...] = ()
            if b.uncertainty is not None and b.uncertainty.fit:
                samplers = tuple(FitSampler.of(m, where) for m in models)
            plants[path] = UncertainPlant(path, where, tuple(models), b.uncertainty, samplers,
                                          raw_file if raw else None, raw)
    mats = []
    for name, ms in spec.matrices.items():
        if ms.uncertainty is None:
            continue
        if ms.path is not None:
            cm = load_coupling_matrix(spec.resolve_path(ms.path))
            nominal, sigma, cov = np.asarray(cm.matrix, float), np.asarray(cm.sigma, float), cm.covariance
        else:
            nominal, sigma, cov = np.array(ms.value, dtype=float), None, None
        mats.append(UncertainMatrix(name, nominal, sigma, ms.uncertainty, cov))
    return Uncertainty(tuple(plants.values()), tuple(mats))

