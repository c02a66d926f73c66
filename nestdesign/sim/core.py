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
from datetime import datetime, timezone
from typing import Any, Mapping

import numpy as np
from numpy.typing import NDArray

from nestdesign._version import __version__
from nestdesign.errors import SimulationError
from nestdesign.lti.spectra import Spectrum, band_limited_rms, gaussian_noise_from_psd, lpsd
from nestdesign.models import lab
from nestdesign.sim.config import AxisSimConfig, paper_axis_config
from nestdesign.sim.coupled import AxisCoupling
from nestdesign.sim.engines import AxisOutputs
from nestdesign.sim.result import (
    CONFIGS,
    SCHEMA,
    SCHEMA_VERSION,
    AxisMetrics,
    AxisRun,
    SimulationResult,
    parse_duration,
    run_seeds,
    with_seed_stats,
)
from nestdesign.sim.runs import SimCache, predicted_aocs_ugf, aocs_loop_response, hxp2_angles, simulate_axis, simulate_coupled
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
    "measured_attitude",
    "ttl_crossover_hz",
    "SCHEMA",
    "SCHEMA_VERSION",
    "CONFIGS",
]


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


def measured_attitude(cfgs: Mapping[str, AxisSimConfig], outs: Mapping[str, AxisOutputs],
                      coupling: AxisCoupling | None) -> dict[str, NDArray[np.float64]]:
    """The paper's "measured attitude angles": Matrix2 x the ASS-read FSM angles (AOCS rate).

    The FSM reading of axis ``j`` is ``gamma_j = M_jj phi_m,j`` (ASS noise included, CIC-decimated
    as the AOCS reads it).  With a coupling (coupled run) the attitude is ``B gamma`` with ``B`` the
    AOCS-side matrix (Matrix2 of the paper, FSM -> hexapod frame); without one, the diagonal:
    ``gamma_j / M_jj = phi_m,j``.

    Parameters
    ----------
    cfgs : mapping
        Axis -> :class:`AxisSimConfig` (its ``m_fsm_from_hex`` is ``M_jj``).
    outs : mapping
        Axis -> :class:`~nestdesign.sim.engines.AxisOutputs` of one configuration.
    coupling : AxisCoupling or None
        The run's couplings (None or without ``B``: the diagonal).

    Returns
    -------
    dict
        Axis -> measured attitude (rad) per AOCS-rate sample.
    """
    res = {ax: np.asarray(o.phi_m, float) for ax, o in outs.items()}
    if coupling is not None and coupling.B is not None and set(coupling.axes) <= set(outs):
        a, b = coupling.axes
        g = np.vstack([outs[a].phi_m * cfgs[a].m_fsm_from_hex, outs[b].phi_m * cfgs[b].m_fsm_from_hex])
        res[a], res[b] = coupling.B @ g
    return res


def ttl_crossover_hz(fsm_only: Spectrum, nested: Spectrum, f_min_hz: float = 6e-3) -> float | None:
    """Lowest frequency above ``f_min_hz`` where the nested TTL ASD rises above the FSM-only one.

    The paper's "increase in TTL coupling above 30 mHz": nesting suppresses the attitude below the
    AOCS bandwidth and amplifies it above; the crossover is where the two ASDs meet (log-log
    interpolation between the bracketing bins).

    Parameters
    ----------
    fsm_only, nested : Spectrum
        LPS spectra of the two configurations on the same bins.
    f_min_hz : float
        Crossings at or below this frequency are ignored (the low-frequency suppression region).

    Returns
    -------
    float or None
        The crossover frequency (Hz), None when the ASDs do not cross above ``f_min_hz``.
    """
    f = np.asarray(fsm_only.f_hz, float)
    with np.errstate(divide="ignore"):
        r = np.log(np.asarray(fsm_only.asd, float) / np.asarray(nested.asd, float))
    for i in range(1, f.size):
        if f[i] > f_min_hz and r[i - 1] > 0 >= r[i]:
            w = r[i - 1] / (r[i - 1] - r[i])
            return float(np.exp(np.log(f[i - 1]) + w * (np.log(f[i]) - np.log(f[i - 1]))))
    return None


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
    workers: int | None = None,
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
        returned runs and spectra are those of ``seed``.
    workers : int, optional
        Processes for the realisations (``seeds > 1``): default as many as there are cores (at most
        ``seeds``); 1 runs them one after the other.  Results do not depend on it (each realisation
        is seeded on its own); the number used is in ``provenance["seed_workers"]``.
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
    if workers is not None and (int(workers) != workers or workers < 1):
        raise SimulationError(f"workers={workers!r}: expected an integer >= 1 or None (as many as cores allow)")
    if seeds > 1:
        kw = dict(duration_s=duration_s, config=config, engine=engine, noise=noise, jitter=jitter, ttl=ttl,
                  inner_rate_hz=inner_rate_hz, nonlinear=nonlinear, coefficients=coefficients,
                  decoupled=decoupled, coupling=coupling)
        results, used = run_seeds(simulate, spec_or_config, [seed + i for i in range(int(seeds))], kw, workers)
        out = with_seed_stats(results)
        out.provenance["seed_workers"] = used
        return out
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
    axis_seeds = dict(zip(sorted(cfgs), ss.spawn(len(cfgs)), strict=True))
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
        att = measured_attitude(cfgs, outs, coupling if use_coupled else None)
        for ax, out in outs.items():
            t = np.arange(out.pointing.size) / out.fs_hz
            q = _qpr2(cfgs[ax], out, qseeds[ax])
            ttl_angle = att[ax] if ttl.attitude == "measured" else out.saa
            runs[c][ax] = AxisRun(t, out.fs_hz, out.pointing, out.phi_m * cfgs[ax].m_fsm_from_hex, out.saa,
                                  out.hexapod, out.jitter, ttl.part(ax, ttl_angle), q, att[ax])
            spectra[c][f"pointing.{ax}"] = _spectrum(q, out.fs_hz)
            spectra[c][f"lps.{ax}"] = _spectrum(runs[c][ax].lps_part_m, out.fs_hz)
    for ax in sorted(cfgs):
        cfg = cfgs[ax]
        loop = cache.loop(cfg)
        ugf = cfg.aocs_ugf_hz if cfg.aocs_ugf_hz is not None else predicted_aocs_ugf(cfg, loop)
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
            fo, ne = spectra["fsm-only"]["lps"], spectra["nested"]["lps"]
            ttl_total = {
                "ttl_suppression_below_6mhz": _min_ratio(fo, ne, 6e-3),
                "ttl_suppression_below_0p45mhz": _min_ratio(fo, ne, 0.45e-3),
                "ttl_crossover_hz": ttl_crossover_hz(fo, ne),
                "ttl_nested_max_m_rthz": float(np.max(ne.asd)),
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


