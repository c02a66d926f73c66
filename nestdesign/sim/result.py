"""Results of a simulation: time series per configuration and axis, metrics, seed statistics."""

from __future__ import annotations

import math
import multiprocessing
import os
import pickle
import re
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from nestdesign.errors import SimulationError
from nestdesign.lti.spectra import Spectrum

__all__ = ["AxisRun", "AxisMetrics", "SimulationResult", "parse_duration", "run_seeds", "with_seed_stats",
           "SCHEMA", "SCHEMA_VERSION", "CONFIGS"]

SCHEMA = "nestdesign-simulation"  # schema ids are nestdesign-<thing> (issue 11.5)
#: ``config=`` choices: single runs, ``both`` (FSM-only + nested), ``all`` (+ zero-jitter: HXP2 static).
CONFIGS = ("nested", "fsm-only", "zero-jitter", "both", "all")
SCHEMA_VERSION = 1


@dataclass(frozen=True)
class AxisRun:
    """Time series of one axis in one configuration (AOCS-rate, CIC-decimated)."""

    t_s: NDArray[np.float64]
    fs_hz: float
    pointing_rad: NDArray[np.float64]
    fsm_rad: NDArray[np.float64]
    saa_rad: NDArray[np.float64]
    hexapod_rad: NDArray[np.float64]
    jitter_rad: NDArray[np.float64]
    lps_part_m: NDArray[np.float64]
    qpr2_rad: NDArray[np.float64] | None = None
    """Out-of-loop pointing reading (QPR2: conversion error, read-out noise, offset); the
    pointing metrics and spectra use it (it equals ``pointing_rad`` without a read-out model)."""
    attitude_meas_rad: NDArray[np.float64] | None = None
    """The paper's measured attitude: Matrix2 x the ASS-read FSM angles (what its TTL estimate
    multiplies by the TTL factors; ``saa_rad`` is the true bench attitude)."""


@dataclass(frozen=True)
class AxisMetrics:
    """The comparison figures of one axis (issue 7 / paper)."""

    band_hz: tuple[float, float]
    pointing_std_fsm_only_rad: float | None
    pointing_std_nested_rad: float | None
    pointing_improvement_db: float | None
    ttl_suppression_below_6mhz: float | None
    ttl_suppression_below_0p45mhz: float | None
    saa_peak_rad: float


@dataclass
class SimulationResult:
    """Result of :func:`simulate`.

    ``runs[config][axis]`` are :class:`AxisRun`; ``lps_m[config]`` the total LPS when both TTL axes
    ran; ``metrics[axis]`` the comparison; ``spectra`` the LPSD estimates used for it.
    """

    seed: int
    duration_s: float
    configs: tuple[str, ...]
    runs: dict[str, dict[str, AxisRun]]
    lps_m: dict[str, NDArray[np.float64]]
    metrics: dict[str, AxisMetrics]
    spectra: dict[str, dict[str, Spectrum]] = field(default_factory=dict)
    ttl_total: dict[str, float | None] = field(default_factory=dict)
    provenance: dict[str, Any] = field(default_factory=dict)
    seed_stats: dict[str, Any] = field(default_factory=dict)
    spectra_bands: dict[str, dict[str, tuple[NDArray, NDArray, NDArray]]] = field(default_factory=dict)

    def to_json_dict(self) -> dict[str, Any]:
        """The ``simulation.json`` content."""
        axes = {}
        for ax, m in self.metrics.items():
            axes[ax] = {
                "pointing_std_fsm_only_rad": m.pointing_std_fsm_only_rad,
                "pointing_std_nested_rad": m.pointing_std_nested_rad,
                "pointing_improvement_db": m.pointing_improvement_db,
                "ttl_suppression_below_6mhz": m.ttl_suppression_below_6mhz,
                "ttl_suppression_below_0p45mhz": m.ttl_suppression_below_0p45mhz,
                "saa_peak_rad": m.saa_peak_rad,
                "band_hz": list(m.band_hz),
            }
        return {
            "schema": SCHEMA,
            "schema_version": SCHEMA_VERSION,
            "axes": axes,
            "ttl_total": self.ttl_total,
            "seed": self.seed,
            "duration_s": self.duration_s,
            "configs": list(self.configs),
            "seeds": self.seed_stats or None,
            "provenance": self.provenance,
        }


def _stats(values: list[float | None]) -> dict[str, Any] | None:
    v = np.array([x for x in values if x is not None], float)
    if v.size == 0:
        return None
    p16, med, p84 = np.percentile(v, [16, 50, 84])
    return {"median": float(med), "p16": float(p16), "p84": float(p84), "n": int(v.size)}


def with_seed_stats(results: list[SimulationResult]) -> SimulationResult:
    """The first result, with median and 16-84 % ranges over all of ``results``.

    Parameters
    ----------
    results : list of SimulationResult
        Runs of the same set-up with different seeds (the first is returned, annotated).

    Returns
    -------
    SimulationResult
    """
    first = results[0]
    axes: dict[str, Any] = {}
    for ax in first.metrics:
        per = [r.to_json_dict()["axes"][ax] for r in results]
        axes[ax] = {k: _stats([p[k] for p in per]) for k, v in per[0].items() if k != "band_hz"}
    ttl = {k: _stats([r.ttl_total.get(k) for r in results]) for k in first.ttl_total}
    first.seed_stats = {"n": len(results), "seeds": [r.seed for r in results], "axes": axes, "ttl_total": ttl,
                        "statistic": "median and 16-84 % percentiles over the realisations"}
    bands: dict[str, dict[str, tuple[NDArray, NDArray, NDArray]]] = {}
    for c in first.configs:
        bands[c] = {}
        for key, s in first.spectra[c].items():
            stack = [r.spectra[c][key].asd for r in results if r.spectra[c][key].asd.shape == s.asd.shape]
            p16, med, p84 = np.percentile(np.array(stack), [16, 50, 84], axis=0)
            bands[c][key] = (med, p16, p84)
    first.spectra_bands = bands
    first.provenance["seeds"] = first.seed_stats["seeds"]
    return first


def run_seeds(fn: Callable[..., SimulationResult], what: Any, seeds: list[int], kw: dict[str, Any],
              workers: int | None) -> tuple[list[SimulationResult], int]:
    """Run ``fn(what, seed=s, **kw)`` for every seed, in parallel processes where cores allow.

    Parameters
    ----------
    fn : callable
        A module-level function (``simulate``), so that worker processes can import it.
    what : Any
        Its first argument (spec path, Spec, configurations).
    seeds : list of int
        One realisation per seed; results come back in this order.
    kw : dict
        Further keyword arguments of ``fn``.
    workers : int or None
        Processes; None: ``min(len(seeds), os.cpu_count())``.  Arguments that cannot be pickled
        (e.g. a jitter model built on a lambda) fall back to one process.

    Returns
    -------
    (results, workers_used)
    """
    n = min(len(seeds), os.cpu_count() or 1) if workers is None else min(int(workers), len(seeds))
    if n > 1:
        try:
            pickle.dumps((fn, what, kw))
        except (pickle.PicklingError, AttributeError, TypeError):
            n = 1
    if n <= 1:
        return [fn(what, seed=s, **kw) for s in seeds], 1
    # fork where available: no re-import and no ``if __name__ == "__main__"`` guard needed in callers
    ctx = multiprocessing.get_context("fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn")
    with ProcessPoolExecutor(max_workers=n, mp_context=ctx) as ex:
        futures = [ex.submit(fn, what, seed=s, **kw) for s in seeds]
        return [f.result() for f in futures], n


def parse_duration(text: str | float) -> float:
    """``"24h"``, ``"90min"``, ``"600s"``, ``"2d"`` or a number of seconds -> seconds.

    Parameters
    ----------
    text : str or float
        The duration.

    Returns
    -------
    float
        Seconds (> 0).
    """
    if isinstance(text, (int, float)):
        v = float(text)
    else:
        m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(d|h|min|m|s|)\s*", str(text))
        if not m:
            raise SimulationError(f"duration {text!r}: expected a number with unit d, h, min or s (e.g. 24h)")
        v = float(m.group(1)) * {"d": 86400.0, "h": 3600.0, "min": 60.0, "m": 60.0, "s": 1.0, "": 1.0}[m.group(2)]
    if not (v > 0 and math.isfinite(v)):
        raise SimulationError(f"duration {text!r}: expected > 0")
    return v
