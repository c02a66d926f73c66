"""Monte-Carlo analysis of a spec over its plant uncertainty: :func:`montecarlo`.

``N`` plant sets are drawn (:mod:`nestdesign.robust.uncertainty`), each is analysed (every
loop's margins, stability, goals, the pointing budget) and optionally simulated, on the engine
of :mod:`nestdesign.robust.engine`.  The result (:class:`MonteCarloResult`) summarises each
metric (nominal, median, quantiles, the worst draw with its parameters), the yield (fraction of
draws meeting every hard goal) with its binomial interval, and envelopes of each loop's open
loop and each axis's pointing-error ASD.  Draw ``i`` depends on ``(seed, i)`` only, so the
document is the same for any number of workers and any engine (the ``run`` block, which says
where and how fast it ran, aside).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from typing import Any, Mapping

import numpy as np
from numpy.typing import NDArray

from nestdesign._version import __version__
from nestdesign.analysis.core import pointing_budget
from nestdesign.analysis.loops import NestedSystem
from nestdesign.errors import NestDesignError
from nestdesign.fit.weights import data_weights
from nestdesign.robust.engine import EngineInfo, run_draws
from nestdesign.robust.evaluate import DrawOutcome, Job, evaluate
from nestdesign.robust.stats import summarize, yield_interval
from nestdesign.robust.uncertainty import Uncertainty, build_uncertainty
from nestdesign.sim.core import parse_duration
from nestdesign.spec.schema import Spec

__all__ = ["MonteCarloResult", "montecarlo", "MONTECARLO_SCHEMA", "envelope_grids"]

MONTECARLO_SCHEMA = "nestdesign-montecarlo"
MONTECARLO_SCHEMA_VERSION = 1
#: envelope quantiles of |L| and phase
ENVELOPE_Q = {"q01": 0.01, "q05": 0.05, "q50": 0.5, "q95": 0.95, "q99": 0.99}
#: draws whose open loops are kept in full (Nyquist figure)
N_SAMPLE_CURVES = 24


def envelope_grids(spec: Spec, params: Mapping[str, float] | None = None, *,
                   points: int = 160) -> tuple[dict[str, NDArray], dict[str, NDArray]]:
    """Per loop a log grid over its analysis band, and the raw-data grid where it has measurements."""
    system = NestedSystem(spec, dict(params or {}))
    grid, raw = {}, {}
    for lname in spec.loop_names():
        lo, hi = system.loop_band(lname)
        fs = spec.loop(lname).fs_hz
        grid[lname] = np.geomspace(lo, hi * (1 - 1e-9) if fs else hi, points)
        if system.raw_paths(lname) and system.has_model_view(lname):
            f = system.raw_grid(lname)
            raw[lname] = f[f <= fs / 2.0] if fs else f
    return grid, raw


@dataclass
class MonteCarloResult:
    """A Monte-Carlo run (see module docstring); :meth:`to_dict` is ``montecarlo.json``."""

    spec: Spec
    n: int
    seed: int
    params: dict[str, float]
    nominal: DrawOutcome
    outcomes: list[DrawOutcome]
    envelope_hz: dict[str, NDArray]
    raw: dict[str, tuple[NDArray, NDArray]]
    raw_sigma: dict[str, NDArray]
    fits_good: dict[str, bool]
    fit_band: dict[str, tuple[float, float] | None]
    budget_hz: dict[str, NDArray]
    mask: dict[str, NDArray]
    uncertainty: dict[str, Any]
    engine: EngineInfo
    simulate_s: float | None
    elapsed_s: float
    date: str = field(default_factory=lambda: datetime.now(timezone.utc).isoformat(timespec="seconds"))

    @property
    def yield_(self) -> dict[str, Any]:
        """Fraction of draws meeting every hard goal, with its 95 % Clopper-Pearson interval."""
        k = sum(o.hard_goals_met for o in self.outcomes)
        return yield_interval(k, len(self.outcomes))

    def _metric_table(self) -> dict[str, dict[str, Any]]:
        idx = [o.index for o in self.outcomes]
        pars = {o.index: o.parameters for o in self.outcomes}
        out: dict[str, dict[str, Any]] = {}
        for group, nom in self.nominal.metrics.items():
            out[group] = {}
            for metric, nv in nom.items():
                vals = np.array([o.metrics.get(group, {}).get(metric, np.nan) for o in self.outcomes])
                out[group][metric] = summarize(vals, idx, nv, metric, pars)
        return out

    def _envelopes(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        good = [o for o in self.outcomes if o.error is None]
        for key, f in self.envelope_hz.items():
            nom = self.nominal.L[key].astype(complex)
            Ls = np.array([o.L[key] for o in good], dtype=complex)
            ratio = Ls / nom[None, :]
            mag = np.abs(Ls)
            nom_phase = np.degrees(np.unwrap(np.angle(nom)))
            ph = nom_phase[None, :] + np.degrees(np.angle(ratio))
            e: dict[str, Any] = {"f_hz": f, "nominal_mag": np.abs(nom), "nominal_phase_deg": nom_phase}
            for name, q in ENVELOPE_Q.items():
                e[f"mag_{name}"] = np.quantile(mag, q, axis=0, method="inverted_cdf")
                e[f"phase_deg_{name}"] = np.quantile(ph, q, axis=0, method="inverted_cdf")
            e["mag_min"], e["mag_max"] = mag.min(axis=0), mag.max(axis=0)
            e["phase_deg_min"], e["phase_deg_max"] = ph.min(axis=0), ph.max(axis=0)
            e["samples"] = [{"index": o.index, "re": o.L[key].real, "im": o.L[key].imag}
                            for o in good[:N_SAMPLE_CURVES]]
            if key.endswith("@raw"):
                e["raw"] = self._raw_check(key[:-4], e, Ls, nom, nom_phase)
            out[key] = e
        return out

    def _raw_check(self, loop: str, e: dict[str, Any], Ls: NDArray, nom: NDArray, nom_phase: NDArray) -> dict:
        """Raw data against the draws, on the fit band: inside the model envelope, and inside the
        posterior predictive band (each draw plus a measurement-noise realisation with the data's
        own per-point sigma), which holds ~98 % of the points when the fit covariance is honest."""
        raw_f, raw_L = self.raw[loop]
        r_mag, r_ph = np.abs(raw_L), nom_phase + np.degrees(np.angle(raw_L / nom))
        sig = self.raw_sigma[loop]
        rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(2**31 - 1,)))
        noise = sig[None, :] * (rng.standard_normal(Ls.shape) + 1j * rng.standard_normal(Ls.shape))
        Lp = Ls * np.exp(noise)
        p_mag = np.abs(Lp)
        p_ph = nom_phase[None, :] + np.degrees(np.angle(Lp / nom[None, :]))
        lo_m, hi_m = np.quantile(p_mag, [0.01, 0.99], axis=0, method="inverted_cdf")
        lo_p, hi_p = np.quantile(p_ph, [0.01, 0.99], axis=0, method="inverted_cdf")

        band = self.fit_band.get(loop)
        sel = np.ones(raw_f.shape, bool) if band is None else (raw_f >= band[0]) & (raw_f <= band[1])

        def frac(x: NDArray, lo: NDArray, hi: NDArray) -> float:
            return float(np.mean(((x >= lo) & (x <= hi))[sel])) if sel.any() else float("nan")

        return {"f_hz": raw_f, "mag": r_mag, "phase_deg": r_ph, "n_points": int(sel.sum()),
                "fit_band_hz": None if band is None else list(band),
                "fits_good": self.fits_good.get(loop, False),
                "inside_envelope_minmax": {"mag": frac(r_mag, e["mag_min"], e["mag_max"]),
                                           "phase": frac(r_ph, e["phase_deg_min"], e["phase_deg_max"])},
                "inside_predictive_q01_q99": {"mag": frac(r_mag, lo_m, hi_m), "phase": frac(r_ph, lo_p, hi_p)},
                "predictive_mag_q01": lo_m, "predictive_mag_q99": hi_m,
                "predictive_phase_deg_q01": lo_p, "predictive_phase_deg_q99": hi_p}

    def _pointing_bands(self) -> dict[str, Any]:
        out = {}
        good = [o for o in self.outcomes if o.error is None]
        for axis, f in self.budget_hz.items():
            A = np.array([o.asd[axis] for o in good], dtype=float)
            d = {"f_hz": f, "nominal": self.nominal.asd[axis], "mask": self.mask[axis]}
            for name, q in ENVELOPE_Q.items():
                d[name] = np.quantile(A, q, axis=0, method="inverted_cdf")
            d["max"] = A.max(axis=0)
            out[axis] = d
        return out

    def to_dict(self) -> dict[str, Any]:
        """The ``montecarlo.json`` document (schema ``nestdesign-montecarlo``)."""
        table = self._metric_table()
        loops = {k: v for k, v in table.items() if "." in k and not k.startswith(("pointing.", "simulation."))}
        errors = [{"index": o.index, "error": o.error} for o in self.outcomes if o.error]
        fails: dict[str, int] = {}
        for o in self.outcomes:
            for g in o.failed:
                fails[g] = fails.get(g, 0) + 1
        return {
            "schema": MONTECARLO_SCHEMA,
            "schema_version": MONTECARLO_SCHEMA_VERSION,
            "nestdesign_version": __version__,
            "date": self.date,
            "spec": {"name": self.spec.name, "path": self.spec.source_path, "sha256": self.spec.resolved_sha256},
            "n": self.n,
            "seed": self.seed,
            "workers": self.engine.workers,
            "scheduler": self.engine.scheduler,
            "engine": self.engine.engine,
            "run": {"batch_size": self.engine.batch_size, "batches": self.engine.batches,
                    "elapsed_s": self.elapsed_s,
                    "draw_seconds_mean": float(np.mean([o.seconds for o in self.outcomes])) if self.outcomes else None},
            "simulate_s": self.simulate_s,
            "params": dict(self.params),
            "uncertainty": self.uncertainty,
            "yield": self.yield_,
            "nominal_hard_goals_met": self.nominal.hard_goals_met,
            "failed_goals": dict(sorted(fails.items())),
            "loops": loops,
            "pointing": {k.partition(".")[2]: v for k, v in table.items() if k.startswith("pointing.")},
            "simulation": {k.partition(".")[2]: v for k, v in table.items() if k.startswith("simulation.")},
            "values": {g: {m: [o.metrics.get(g, {}).get(m) for o in self.outcomes] for m in ms}
                       for g, ms in self.nominal.metrics.items()},
            "hard_goals_met": [bool(o.hard_goals_met) for o in self.outcomes],
            "envelopes": self._envelopes(),
            "pointing_bands": self._pointing_bands(),
            "errors": errors,
        }


def montecarlo(spec: Spec, n: int, *, seed: int = 0, params: Mapping[str, float] | None = None,
               simulate: float | str | None = None, engine: str = "dask", workers: int | None = None,
               scheduler: str | None = None, batch_size: int | None = None, memory_limit: str = "auto",
               progress: bool = False, uncertainty: Uncertainty | None = None) -> MonteCarloResult:
    """Draw ``n`` plant sets of ``spec`` and analyse (and optionally simulate) each.

    Parameters
    ----------
    spec : Spec
        A spec with ``uncertainty`` / ``measurements`` keys on some plant blocks or matrices.
    n : int
        Number of draws (indices ``0 .. n-1``).
    seed : int
        Seed of the run; draw ``i`` depends on ``(seed, i)`` only.
    params : mapping, optional
        Compensator parameter values (a tuned design) by dotted key.
    simulate : float or str, optional
        Length of a time-domain simulation per draw (``"6h"``); None: analysis only.
    engine, workers, scheduler, batch_size, memory_limit, progress :
        See :func:`nestdesign.robust.engine.run_draws`.
    uncertainty : Uncertainty, optional
        Prebuilt (default: :func:`build_uncertainty` of the spec).

    Returns
    -------
    MonteCarloResult

    Raises
    ------
    NestDesignError
        ``n < 1``, or the spec declares no uncertainty (nothing to draw).
    """
    if int(n) < 1:
        raise NestDesignError(f"montecarlo: n must be >= 1, found {n}")
    t0 = time.perf_counter()
    unc = uncertainty if uncertainty is not None else build_uncertainty(spec)
    if unc.empty:
        raise NestDesignError(
            f"{spec.source_path or 'spec'}: no plant block or matrix declares an uncertainty "
            "(add `uncertainty: fit`, ranges or `measurements: [...]` to a model block; see docs/usage/montecarlo.md)")
    params = dict(params or {})
    grid, raw_grid = envelope_grids(spec, params)
    env = dict(grid)
    env.update({f"{k}@raw": f for k, f in raw_grid.items()})
    sim_s = None if simulate is None else parse_duration(simulate)
    job = Job(spec, unc, int(seed), params, env, sim_s)
    nominal = evaluate(job, unc.nominal())
    if nominal.error:
        raise NestDesignError(f"{spec.source_path or 'spec'}: the nominal design cannot be analysed: {nominal.error}")
    system = NestedSystem(spec, params)
    raw = {k: (f, system.loop_response(k, f, view="sampled" if spec.loop(k).fs_hz else "continuous",
                                       source="raw").L) for k, f in raw_grid.items()}
    raw_sigma = {k: _raw_sigma(system, k, f) for k, f in raw_grid.items()}
    fits_good = {k: _fits_good(system, k) for k in raw_grid}
    fit_band = {k: _fit_band(system, k) for k in raw_grid}
    budget_hz, mask = _budget_grids(spec, params)
    results, info = run_draws(job, range(int(n)), engine=engine, workers=workers, scheduler=scheduler,
                              batch_size=batch_size, memory_limit=memory_limit, progress=progress)
    outcomes = [results[i] for i in range(int(n))]
    return MonteCarloResult(spec, int(n), int(seed), params, nominal, outcomes, env, raw, raw_sigma, fits_good,
                            fit_band, budget_hz, mask,
                            unc.describe(), info, sim_s, time.perf_counter() - t0)


def _raw_sigma(system: NestedSystem, lname: str, f: NDArray) -> NDArray:
    """Per-point relative 1-sigma of a loop's raw view (its measurements' noise, in quadrature)."""
    var = np.zeros(f.shape)
    for path in system.raw_paths(lname):
        m = system.measurement(path)
        w = data_weights(m, "auto")
        var += np.interp(np.log(f), np.log(m.f_hz), w.sigma) ** 2
    return np.sqrt(var)


def _fitted_plants(system: NestedSystem, lname: str) -> list:
    """The fitted plant models (``PlantModel``) of the loop's blocks, in chain order."""
    paths = [b.block_type.model_path(b) for b in system.spec.loop(lname).plant]
    return [system.plant_model(p) for p in paths if p is not None]


def _fits_good(system: NestedSystem, lname: str) -> bool:
    """Every fitted plant of the loop reached the noise floor (FitStats)."""
    ms = _fitted_plants(system, lname)
    return bool(ms) and all(m.stats is not None and m.stats.reached_noise_floor for m in ms)


def _fit_band(system: NestedSystem, lname: str) -> tuple[float, float] | None:
    """The band where every fitted plant of the loop was fitted (the containment check's band)."""
    bands = [m.band_hz for m in _fitted_plants(system, lname) if m.band_hz is not None]
    if not bands:
        return None
    return max(b[0] for b in bands), min(b[1] for b in bands)


def _budget_grids(spec: Spec, params: Mapping[str, float]) -> tuple[dict[str, NDArray], dict[str, NDArray]]:
    system = NestedSystem(spec, dict(params))
    f, m = {}, {}
    for axis in spec.axes:
        pb = pointing_budget(system, axis)
        if pb is not None:
            f[axis], m[axis] = pb.f_hz, pb.mask
    return f, m
