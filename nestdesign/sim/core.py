"""Time-domain verification of the nested loops: multirate simulation with jitter, noise and TTL.

Per axis the simulation runs the DWS-FSM loop at its controller rate (inner ASS-FSM loop as its
closed-loop model, ZOH-discretised with its exact delay), DWS and ASS sensor noise, the FSM angle
decimated by a CIC filter to the AOCS rate (2.384 Hz), Matrix2, the AOCS compensator and the hexapod
with its nonlinearity; the jitter simulator replays a GRACE-FO-like attitude series through a 1 Hz
zero-order hold and its own hexapod dynamics.  Outputs (CIC-decimated to the AOCS rate, the same
filter the AOCS reads through): the out-of-loop pointing error (as the paper's QPR2), the FSM angle,
the spacecraft attitude angle (SAA) and the path length ``LPS = a1 alpha + a2 alpha^2 + b1 beta +
b2 beta^2`` (paper eq. 4; alpha = horizontal/yaw SAA, beta = vertical/pitch SAA, both axes run on
the same time grid).

The engine and its exactness argument are described in :mod:`nestdesign.sim.engines`: the default
``engine="events"`` is exact superposition (only the slow AOCS/hexapod step runs per update), and
``engine="fullrate"`` pushes every inner sample through ``sosfilt`` with carried state; the tests
check that they agree to 1e-12.  Sensor noise is either synthesised at the output rate from its
exactly folded PSD (``noise="synth"``, exact in distribution, the default), generated as full-rate
white noise (``noise="fullrate"``, sample-path identical between engines; white ASDs only), or
``"off"``.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from datetime import datetime, timezone
from typing import Any, Mapping

import numpy as np
from numpy.typing import NDArray

from nestdesign._version import __version__
from nestdesign.errors import SimulationError
from nestdesign.lti.sos import sos_response
from nestdesign.lti.spectra import Spectrum, band_limited_rms, gaussian_noise_from_psd, lpsd
from nestdesign.sim.config import AxisSimConfig, paper_axis_config
from nestdesign.lti.hold import decimator_response, hold_response
from nestdesign.sim.discrete import ClosedDwsLoop, build_closed_dws_loop
from nestdesign.sim.coupled import AxisCoupling, CoupledAxis, run_events_coupled
from nestdesign.sim.engines import AocsSetup, AxisOutputs, run_events, run_fullrate
from nestdesign.sim.hexapod import HexapodNonlinearity
from nestdesign.sim.noise import NoiseFn, fullrate_noise_outputs, synth_noise_outputs, white_noise_fullrate
from nestdesign.models import lab
from nestdesign.sim.from_spec import (
    configs_from_spec,
    coupling_from_spec,
    jitter_from_spec,
    load_any_spec,
    ttl_from_spec,
    with_coefficients,
)
from nestdesign.sim.jitter import JitterModel, JitterSeries, synthesize_jitter
from nestdesign.spec.schema import (
    TTL as TtlCoefficients,  # LPS coefficients (paper eq. 4), one definition
)

__all__ = [
    "AxisSimConfig",
    "TtlCoefficients",
    "AxisRun",
    "AxisMetrics",
    "SimulationResult",
    "simulate",
    "simulate_axis",
    "simulate_coupled",
    "hxp2_angles",
    "aocs_loop_response",
    "parse_duration",
    "paper_axis_config",
    "SimCache",
    "configs_for",
    "SCHEMA",
    "SCHEMA_VERSION",
]

SCHEMA = "nestdesign.simulation"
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


def _with_seed_stats(results: list[SimulationResult]) -> SimulationResult:
    """The first result, with median and 16-84 % ranges over all of ``results``."""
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


def parse_duration(text: str | float) -> float:
    """``"24h"``, ``"90min"``, ``"600s"``, ``"2d"`` or a number of seconds -> seconds."""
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


def aocs_loop_response(cfg: AxisSimConfig, f_hz: NDArray, loop: ClosedDwsLoop | None = None) -> NDArray[np.complex128]:
    """Predicted AOCS open loop at ``f_hz`` (below the AOCS Nyquist, aliasing neglected).

    ``L = C_aocs(e^{j w Ts}) g_meas H_cic(f) (1 - S_dws(f)) ZOH_Ts(f) e^{-j w d_h / fs} / (1 + j w tau_m)``
    (CIC and ZOH from :mod:`nestdesign.lti.hold`, their one home).
    """
    f = np.asarray(f_hz, float)
    loop = loop or SimCache().loop(cfg)
    fs = cfg.fs_dws_hz
    w = 2 * np.pi * f
    hcic = decimator_response(f, cfg.fs_aocs_hz, cfg.cic_order, fs)
    zoh = hold_response(f, cfg.fs_aocs_hz, "zoh")
    dh = int(round(cfg.hexapod.delay_s * fs))
    hexa = zoh * np.exp(-1j * w * dh / fs) / (1 + 1j * w * cfg.hexapod.tau_m_s)
    c = sos_response(cfg.aocs_controller_sos, f, cfg.fs_aocs_hz)
    t_dws = 1.0 - sos_response(loop.Sa, f, fs)
    return c * cfg.g_meas * hcic * t_dws * hexa


def _ugf(cfg: AxisSimConfig, loop: ClosedDwsLoop) -> float:
    f = np.geomspace(1e-4, 0.45 * cfg.fs_aocs_hz, 2000)
    mag = np.abs(aocs_loop_response(cfg, f, loop))
    idx = np.nonzero((mag[:-1] >= 1) & (mag[1:] < 1))[0]
    if idx.size == 0:
        raise SimulationError(f"axis {cfg.name}: AOCS loop has no unity-gain crossing below Nyquist")
    i = idx[0]
    lf = np.interp(0.0, [np.log(mag[i + 1]), np.log(mag[i])][::-1], [np.log(f[i]), np.log(f[i + 1])][::-1])
    return float(np.exp(lf))


class SimCache:
    """Closed DWS loops and synthesised noise shared between the runs of one :func:`simulate` call.

    Owned by the caller (``simulate`` makes one per call; pass one to :func:`simulate_axis` to
    share work between calls).  Loops are keyed by axis name and checked to belong to the same
    configuration object; noise by (axis, length, generator state), so the same draw is reused
    only when the same generator state would have produced it.
    """

    def __init__(self) -> None:
        self._loops: dict[str, tuple[AxisSimConfig, ClosedDwsLoop]] = {}
        self._noise: dict[tuple, tuple] = {}

    def loop(self, cfg: AxisSimConfig) -> ClosedDwsLoop:
        """The closed DWS loop of ``cfg`` (built once)."""
        hit = self._loops.get(cfg.name)
        if hit is not None and hit[0] is cfg:
            return hit[1]
        loop = build_closed_dws_loop(cfg.ass_closed_loop, cfg.dws_controller_sos, cfg.fs_dws_hz,
                                     cfg.computation_delay_samples, cfg.dws_offset_coupling)
        self._loops[cfg.name] = (cfg, loop)
        return loop

    def synth_noise(self, cfg: AxisSimConfig, loop: ClosedDwsLoop, ass_beam: NoiseFn | None, K: int,
                    rng: np.random.Generator) -> tuple[NDArray, NDArray]:
        """:func:`synth_noise_outputs` for ``cfg``, reused for an equal generator state."""
        key = (cfg.name, K, repr(rng.bit_generator.state))
        hit = self._noise.get(key)
        if hit is not None and hit[0] is cfg:
            _, ne, nphi, after = hit
            rng.bit_generator.state = after
            return ne, nphi
        ne, nphi = synth_noise_outputs(loop, cfg.dws_path_asd(), ass_beam, int(cfg.decimation), cfg.cic_order, K, rng)
        self._noise[key] = (cfg, ne, nphi, rng.bit_generator.state)
        return ne, nphi


def _white_level(fn: NoiseFn | None, what: str) -> float:
    if fn is None:
        return 0.0
    f = np.array([1e-4, 1e-2, 1.0, 100.0])
    v = np.asarray(fn(f), float)
    if np.ptp(v) > 1e-12 * np.max(np.abs(v)):
        raise SimulationError(
            f"noise='fullrate' supports white {what} noise only (its ASD varies from {v.min():.3g} to "
            f"{v.max():.3g}); use noise='synth'"
        )
    return float(v[0])


def _setup(cfg: AxisSimConfig, jitter: JitterSeries, duration_s: float, nested: bool, cache: SimCache):
    """Validated pieces of one axis run: loop, R, K, AOCS set-up, ASS noise in beam units, jitter lag."""
    if abs(jitter.update_s - cfg.jitter_update_s) > 1e-12:
        raise SimulationError(f"jitter series update {jitter.update_s} s != axis jitter_update_s {cfg.jitter_update_s} s")
    loop = cache.loop(cfg)
    R = int(cfg.decimation)
    K = int(round(duration_s * cfg.fs_aocs_hz))
    if K < 8:
        raise SimulationError(f"duration {duration_s} s: shorter than 8 AOCS updates")
    need = (K - 1) * R / cfg.fs_dws_hz
    if jitter.t_s[-1] + jitter.update_s < need:
        raise SimulationError(f"jitter series covers {jitter.t_s[-1]:.6g} s, the run needs {need:.6g} s")
    aocs = None
    if nested:
        dh = int(round(cfg.hexapod.delay_s * cfg.fs_dws_hz))
        aocs = AocsSetup(np.atleast_2d(cfg.aocs_controller_sos), cfg.hexapod, cfg.g_meas, max(1, dh))
    m = cfg.m_fsm_from_hex
    ass_beam = None if cfg.ass_noise_asd is None else (lambda f, fn=cfg.ass_noise_asd: fn(f) / abs(m))
    return loop, R, K, aocs, ass_beam, cfg.jitter_hexapod.linear()


def hxp2_angles(cfg: AxisSimConfig, jitter: JitterSeries) -> NDArray[np.float64]:
    """Jitter-simulator targets: the series through HXP2's nonlinearity (identity when linear).

    Parameters
    ----------
    cfg : AxisSimConfig
        Axis whose ``jitter_hexapod`` sets quantiser, backlash and rate limit.
    jitter : JitterSeries
        The commanded attitude series (one command per ``update_s``).

    Returns
    -------
    ndarray
        The targets HXP2 actually moves to.
    """
    if cfg.jitter_hexapod.is_linear:
        return jitter.angle_rad
    nl = HexapodNonlinearity(cfg.jitter_hexapod, jitter.update_s)
    return np.array([nl.step(float(a)) for a in jitter.angle_rad])


def _event_noise(cfg: AxisSimConfig, loop: ClosedDwsLoop, ass_beam: NoiseFn | None, K: int, noise: str,
                 rng: np.random.Generator, cache: SimCache) -> tuple[NDArray | None, NDArray | None]:
    """Noise parts of (eps, phi_m) at the output rate for the event engine."""
    if noise == "fullrate":
        dw, aw = _white_level(cfg.dws_path_asd(), "DWS"), _white_level(ass_beam, "ASS")
        return fullrate_noise_outputs(loop, dw, aw, int(cfg.decimation), cfg.cic_order, K, rng)
    if noise == "synth" and (cfg.dws_path_asd() is not None or ass_beam is not None):
        return cache.synth_noise(cfg, loop, ass_beam, K, rng)
    return None, None


def _check_modes(engine: str, noise: str) -> None:
    if engine not in ("events", "fullrate"):
        raise SimulationError(f"engine={engine!r}: expected 'events' or 'fullrate'")
    if noise not in ("synth", "fullrate", "off"):
        raise SimulationError(f"noise={noise!r}: expected 'synth', 'fullrate' or 'off'")
    if engine == "fullrate" and noise == "synth":
        raise SimulationError("engine='fullrate' needs noise='fullrate' or 'off'")


def simulate_axis(
    cfg: AxisSimConfig,
    jitter: JitterSeries,
    duration_s: float,
    *,
    nested: bool = True,
    engine: str = "events",
    noise: str = "synth",
    rng: np.random.Generator | None = None,
    cache: SimCache | None = None,
) -> AxisOutputs:
    """Run one axis (decoupled from the other).

    ``rng`` draws the noise: two generators in the same state give the same noise sample path in
    every noise mode (so both configurations of a run see identical noise).  ``cache`` shares
    closed loops and synthesised noise between calls (default: a fresh one).
    """
    _check_modes(engine, noise)
    rng = rng or np.random.default_rng(0)
    cache = cache or SimCache()
    loop, R, K, aocs, ass_beam, jhex = _setup(cfg, jitter, duration_s, nested, cache)
    jit = hxp2_angles(cfg, jitter)
    if engine == "fullrate":
        if noise == "off":
            return run_fullrate(loop, R, cfg.cic_order, K, jit, jitter.update_s, jhex, aocs)
        dw, aw = _white_level(cfg.dws_path_asd(), "DWS"), _white_level(ass_beam, "ASS")
        nd, na = white_noise_fullrate(dw, aw, cfg.fs_dws_hz, (K - 1) * R + 1, rng)
        return run_fullrate(loop, R, cfg.cic_order, K, jit, jitter.update_s, jhex, aocs, nd, na)
    ne, nphi = _event_noise(cfg, loop, ass_beam, K, noise, rng, cache)
    return run_events(loop, R, cfg.cic_order, K, jit, jitter.update_s, jhex, aocs, ne, nphi)


def simulate_coupled(
    cfgs: Mapping[str, AxisSimConfig],
    coupling: AxisCoupling,
    jitter: Mapping[str, JitterSeries],
    duration_s: float,
    *,
    nested: bool = True,
    noise: str = "synth",
    rngs: Mapping[str, np.random.Generator] | None = None,
    cache: SimCache | None = None,
) -> dict[str, AxisOutputs]:
    """Run both axes of ``coupling`` together (event engine; see :mod:`nestdesign.sim.coupled`).

    Parameters
    ----------
    cfgs : mapping
        Axis name -> :class:`AxisSimConfig` (at least the two axes of ``coupling``).
    coupling : AxisCoupling
        The 2x2 couplings.
    jitter : mapping
        Axis name -> :class:`JitterSeries`.
    duration_s : float
        Length in seconds.
    nested : bool
        AOCS loops closed (False: FSM-only).
    noise : {"synth", "fullrate", "off"}
        Noise mode, as :func:`simulate_axis`.
    rngs : mapping, optional
        Axis name -> generator drawing that axis' noise exactly as :func:`simulate_axis` would.
    cache : SimCache, optional
        Shared loops and noise.

    Returns
    -------
    dict
        Axis name -> :class:`AxisOutputs`.
    """
    _check_modes("events", noise)
    cache = cache or SimCache()
    names = coupling.axes
    parts = []
    for ax in names:
        cfg = cfgs[ax]
        rng = (rngs or {}).get(ax) or np.random.default_rng(0)
        loop, R, K, aocs, ass_beam, jhex = _setup(cfg, jitter[ax], duration_s, nested, cache)
        ne, nphi = _event_noise(cfg, loop, ass_beam, K, noise, rng, cache)
        parts.append((cfg, CoupledAxis(loop, hxp2_angles(cfg, jitter[ax]), aocs, ne, nphi), R, K, jhex))
    (c0, a0, R, K, jhex), (c1, a1, R1, K1, _) = parts
    if (R, K, c0.cic_order) != (R1, K1, c1.cic_order) or c0.jitter_update_s != c1.jitter_update_s:
        raise SimulationError(
            f"coupled axes {names}: need the same decimation, length, CIC order and jitter update "
            f"(got R {R}/{R1}, K {K}/{K1}, CIC {c0.cic_order}/{c1.cic_order}); use decoupled=True"
        )
    o0, o1 = run_events_coupled((a0, a1), coupling, R, c0.cic_order, K, c0.jitter_update_s, jhex)
    return {names[0]: o0, names[1]: o1}


def configs_for(spec_or_config: Any, inner_rate_hz: float | None = None) -> dict[str, AxisSimConfig]:
    """Axis configurations of a spec, a path, an AxisSimConfig, a mapping of them, or ``"paper"``.

    Parameters
    ----------
    spec_or_config : Spec, path, AxisSimConfig, mapping or "paper"
        What to simulate.
    inner_rate_hz : float, optional
        Override of the DWS loop rate (controllers re-discretised).

    Returns
    -------
    dict
        Axis name -> :class:`AxisSimConfig`.
    """
    return _as_configs(spec_or_config, inner_rate_hz)


def _as_configs(spec_or_config: Any, inner_rate_hz: float | None) -> dict[str, AxisSimConfig]:
    if isinstance(spec_or_config, AxisSimConfig):
        return {spec_or_config.name: spec_or_config}
    if isinstance(spec_or_config, Mapping) and all(isinstance(v, AxisSimConfig) for v in spec_or_config.values()):
        return dict(spec_or_config)
    if isinstance(spec_or_config, str) and spec_or_config == "paper":
        kw = {} if inner_rate_hz is None else {"fs_dws_hz": inner_rate_hz}
        return {a: paper_axis_config(a, **kw) for a in ("h", "v")}

    return configs_from_spec(spec_or_config, inner_rate_hz=inner_rate_hz)


def _qpr2(cfg: AxisSimConfig, out: AxisOutputs, seed: np.random.SeedSequence) -> NDArray[np.float64]:
    """QPR2 reading ``(1 + g) eps + n_qpr2 + offset`` (the same noise draw in every configuration)."""
    q = (1.0 + cfg.qpr2_gain_error) * out.pointing + cfg.qpr2_offset_rad
    if cfg.qpr2_noise_asd is not None:
        rng = np.random.default_rng(np.random.SeedSequence(seed.entropy, spawn_key=seed.spawn_key))
        fn = cfg.qpr2_noise_asd
        q = q + gaussian_noise_from_psd(lambda f: np.asarray(fn(f), float) ** 2, q.size, out.fs_hz, rng)
    return q


def _spectrum(x: NDArray, fs: float) -> Spectrum:
    return lpsd(x - np.mean(x), fs, n_freq=200)


def _min_ratio(a: Spectrum, b: Spectrum, f_hi: float) -> float | None:
    sel = a.f_hz <= f_hi
    if not np.any(sel):
        return None
    with np.errstate(divide="ignore"):
        return float(np.min(a.asd[sel] / b.asd[sel]))


def simulate(
    spec_or_config: Any,
    *,
    duration_s: float | str,
    config: str = "nested",
    seed: int = 0,
    engine: str = "events",
    noise: str = "synth",
    jitter: JitterModel | Mapping[str, JitterSeries] | None = None,
    ttl: TtlCoefficients | None = None,
    inner_rate_hz: float | None = None,
    nonlinear: bool = True,
    coefficients: Any = None,
    decoupled: bool = False,
    coupling: AxisCoupling | None = None,
    seeds: int = 1,
) -> SimulationResult:
    """Simulate the nested loops of every axis and compare configurations.

    Parameters
    ----------
    spec_or_config : Spec, path, AxisSimConfig, mapping axis -> AxisSimConfig, or ``"paper"``
        What to simulate (``"paper"``: the paper's loops with the physics-sheet plants).
    duration_s : float or str
        Length (``"24h"`` etc. accepted).
    config : {"nested", "fsm-only", "zero-jitter", "both", "all"}
        ``"both"`` runs FSM-only and nested on the same jitter and noise realisation; ``"all"``
        adds ``"zero-jitter"`` (nested with the jitter simulator static, the paper's HXP2 at rest).
    seed : int
        Seed of every random draw (jitter and noise per axis, from ``SeedSequence(seed)``).
    engine, noise : str
        See the module docstring.
    jitter : JitterModel or mapping axis -> JitterSeries, optional
        Jitter model (default: physics sheet §4.2) or recorded series.
    ttl : TtlCoefficients, optional
        TTL coefficients (default: physics sheet §6).
    inner_rate_hz : float, optional
        Override the DWS rate (specs / ``"paper"``).
    nonlinear : bool
        False switches the hexapod nonlinearity off.
    coefficients : path or CoefficientSet, optional
        Exported controllers (``coefficients.json``) to run instead of the configuration's SOS:
        the same coefficients the real-time system runs.
    decoupled : bool
        Simulate each axis alone (Matrix2 by its diagonal), as before the coupled engine.
    seeds : int
        Number of noise/jitter realisations (seeds ``seed, seed + 1, ...``).  With more than one,
        ``seed_stats`` (``simulation.json: seeds``) gives every headline metric as median and
        16-84 % range over them, and ``spectra_bands`` the per-bin median / 16 / 84 % ASDs; the
        returned runs and spectra are those of ``seed``.  Realisations run one after the other.
    coupling : AxisCoupling, optional
        The 2x2 couplings (default: from the spec's matrices, or the lab's for ``"paper"``; none
        for bare configurations).  The coupled engine needs ``engine="events"``; with
        ``engine="fullrate"`` the axes run decoupled (recorded in the provenance).

    Returns
    -------
    SimulationResult
    """
    if config not in CONFIGS:
        raise SimulationError(f"config={config!r}: expected one of {CONFIGS}")
    if int(seeds) != seeds or seeds < 1:
        raise SimulationError(f"seeds={seeds!r}: expected an integer >= 1")
    if seeds > 1:
        kw = dict(duration_s=duration_s, config=config, engine=engine, noise=noise, jitter=jitter, ttl=ttl,
                  inner_rate_hz=inner_rate_hz, nonlinear=nonlinear, coefficients=coefficients,
                  decoupled=decoupled, coupling=coupling)
        results = [simulate(spec_or_config, seed=seed + i, **kw) for i in range(int(seeds))]
        return _with_seed_stats(results)
    dur = parse_duration(duration_s)
    cfgs = _as_configs(spec_or_config, inner_rate_hz)
    spec_info: dict[str, Any] = {}
    if not (isinstance(spec_or_config, (AxisSimConfig, Mapping)) or spec_or_config == "paper"):

        spec_obj = load_any_spec(spec_or_config)
        jitter = jitter if jitter is not None else jitter_from_spec(spec_obj)
        ttl = ttl or ttl_from_spec(spec_obj)
        spec_info = {"spec": spec_obj.source_path, "spec_sha256": spec_obj.resolved_sha256}
        if coupling is None:
            coupling = coupling_from_spec(spec_obj)
    elif spec_or_config == "paper" and coupling is None:
        coupling = AxisCoupling.from_matrices(("h", "v"), lab.M_FSM_FROM_HEX, lab.M_HEX_FROM_FSM)
    if not nonlinear:
        cfgs = {a: c.linear() for a, c in cfgs.items()}
    if coefficients is not None:

        cfgs = with_coefficients(cfgs, coefficients)
    ttl = ttl or TtlCoefficients()
    configs = {"both": ("fsm-only", "nested"), "all": ("fsm-only", "nested", "zero-jitter")}.get(config, (config,))
    cache = SimCache()
    ss = np.random.SeedSequence(seed)
    axis_seeds = dict(zip(sorted(cfgs), ss.spawn(len(cfgs))))
    runs: dict[str, dict[str, AxisRun]] = {c: {} for c in configs}
    spectra: dict[str, dict[str, Spectrum]] = {c: {} for c in configs}
    metrics: dict[str, AxisMetrics] = {}
    jsers: dict[str, JitterSeries] = {}
    nseeds: dict[str, np.random.SeedSequence] = {}
    qseeds: dict[str, np.random.SeedSequence] = {}
    for ax in sorted(cfgs):
        js, nseeds[ax], qseeds[ax] = axis_seeds[ax].spawn(3)
        if isinstance(jitter, Mapping):
            if ax not in jitter:
                raise SimulationError(f"jitter: no series for axis {ax!r}")
            jsers[ax] = jitter[ax]
        else:
            jm = jitter or JitterModel(update_s=cfgs[ax].jitter_update_s)
            jsers[ax] = synthesize_jitter(jm, dur + 2 * jm.update_s, np.random.default_rng(js))
    zero = {ax: JitterSeries(j.t_s, np.zeros_like(j.angle_rad), j.update_s, "zero (jitter simulator static)")
            for ax, j in jsers.items()}
    use_coupled = (coupling is not None and not decoupled and engine == "events"
                   and set(coupling.axes) <= set(cfgs))

    def fresh(ax: str) -> np.random.Generator:
        # a fresh generator from the same seed per configuration: identical noise sample paths
        ns = nseeds[ax]
        return np.random.default_rng(np.random.SeedSequence(ns.entropy, spawn_key=ns.spawn_key))

    for c in configs:
        nested = c != "fsm-only"
        jin = zero if c == "zero-jitter" else jsers
        outs: dict[str, AxisOutputs] = {}
        if use_coupled:
            outs.update(simulate_coupled(cfgs, coupling, jin, dur, nested=nested, noise=noise,
                                         rngs={ax: fresh(ax) for ax in coupling.axes}, cache=cache))
        for ax in sorted(cfgs):
            if ax not in outs:
                outs[ax] = simulate_axis(cfgs[ax], jin[ax], dur, nested=nested, engine=engine, noise=noise,
                                         rng=fresh(ax), cache=cache)
        for ax, out in outs.items():
            t = np.arange(out.pointing.size) / out.fs_hz
            q = _qpr2(cfgs[ax], out, qseeds[ax])
            runs[c][ax] = AxisRun(t, out.fs_hz, out.pointing, out.phi_m * cfgs[ax].m_fsm_from_hex, out.saa,
                                  out.hexapod, out.jitter, ttl.part(ax, out.saa), q)
            spectra[c][f"pointing.{ax}"] = _spectrum(q, out.fs_hz)
            spectra[c][f"lps.{ax}"] = _spectrum(runs[c][ax].lps_part_m, out.fs_hz)
    for ax in sorted(cfgs):
        cfg = cfgs[ax]
        loop = cache.loop(cfg)
        ugf = cfg.aocs_ugf_hz if cfg.aocs_ugf_hz is not None else _ugf(cfg, loop)
        s0 = spectra[configs[0]][f"pointing.{ax}"]
        band = (max(3e-3, float(s0.f_hz[0])), min(float(ugf), float(s0.f_hz[-1])))
        std: dict[str, float | None] = {}
        for c in configs:
            s = spectra[c][f"pointing.{ax}"]
            ok = band[0] < band[1]
            std[c] = band_limited_rms(s.f_hz, s.asd, band[0], band[1], method="powerlaw") if ok else None
        both = "fsm-only" in configs and "nested" in configs
        main = "nested" if "nested" in configs else configs[0]
        metrics[ax] = AxisMetrics(
            band,
            std.get("fsm-only"),
            std.get("nested"),
            20 * math.log10(std["fsm-only"] / std["nested"]) if both and std["nested"] else None,
            _min_ratio(spectra["fsm-only"][f"lps.{ax}"], spectra["nested"][f"lps.{ax}"], 6e-3) if both else None,
            _min_ratio(spectra["fsm-only"][f"lps.{ax}"], spectra["nested"][f"lps.{ax}"], 0.45e-3) if both else None,
            float(np.max(np.abs(runs[main][ax].saa_rad))),
        )
    lps: dict[str, NDArray] = {}
    ttl_total: dict[str, float | None] = {}
    if ttl.alpha_axis in cfgs and ttl.beta_axis in cfgs:
        for c in configs:
            lps[c] = runs[c][ttl.alpha_axis].lps_part_m + runs[c][ttl.beta_axis].lps_part_m
            spectra[c]["lps"] = _spectrum(lps[c], runs[c][ttl.alpha_axis].fs_hz)
        if "fsm-only" in configs and "nested" in configs:
            ttl_total = {
                "ttl_suppression_below_6mhz": _min_ratio(spectra["fsm-only"]["lps"], spectra["nested"]["lps"], 6e-3),
                "ttl_suppression_below_0p45mhz": _min_ratio(spectra["fsm-only"]["lps"], spectra["nested"]["lps"], 0.45e-3),
            }
    desc = {a: c.describe() for a, c in cfgs.items()}
    blob = json.dumps(desc, sort_keys=True, default=str).encode()
    prov = {
        "tool": "nestdesign",
        "version": __version__,
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "inputs_sha256": hashlib.sha256(blob).hexdigest(),
        "engine": engine,
        "noise": noise,
        "nonlinear": bool(nonlinear),
        "coupled": bool(use_coupled),
        "coupling": None if coupling is None else {"axes": list(coupling.axes), "C": coupling.C.tolist(),
                                                   "G": coupling.G.tolist(),
                                                   "dws_offdiag_max": coupling.dws_offdiag_max},
        "ttl": vars(ttl).copy(),
        "axes": desc,
        **spec_info,
    }
    if coefficients is not None:
        prov["coefficients"] = str(coefficients) if not hasattr(coefficients, "loops") else "CoefficientSet"
    return SimulationResult(seed, dur, configs, runs, lps, metrics, spectra, ttl_total, prov)


