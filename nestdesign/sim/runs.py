"""Running the axes: one axis alone, or both coupled; the closed-loop/noise cache they share."""

from __future__ import annotations

from typing import Mapping

import numpy as np
from numpy.typing import NDArray

from nestdesign.errors import SimulationError
from nestdesign.lti.hold import decimator_response, hold_response
from nestdesign.lti.sos import sos_response
from nestdesign.sim.config import AxisSimConfig
from nestdesign.sim.coupled import AxisCoupling, CoupledAxis, run_events_coupled
from nestdesign.sim.discrete import ClosedDwsLoop, build_closed_dws_loop
from nestdesign.sim.engines import AocsSetup, AxisOutputs, run_events, run_fullrate
from nestdesign.sim.hexapod import HexapodNonlinearity
from nestdesign.sim.jitter import JitterSeries
from nestdesign.sim.noise import NoiseFn, fullrate_noise_outputs, synth_noise_outputs, white_noise_fullrate

__all__ = ["SimCache", "simulate_axis", "simulate_coupled", "hxp2_angles", "aocs_loop_response", "predicted_aocs_ugf"]

def aocs_loop_response(cfg: AxisSimConfig, f_hz: NDArray, loop: ClosedDwsLoop | None = None) -> NDArray[np.complex128]:
    """Predicted AOCS open loop at ``f_hz`` (below the AOCS Nyquist, aliasing neglected).

    ``L = C_aocs(e^{j w Ts}) g_meas H_cic(f) (1 - S_dws(f)) ZOH_Ts(f) e^{-j w d_h / fs} / (1 + j w tau_m)``
    (CIC and ZOH from :mod:`nestdesign.lti.hold`, their one home).

    Parameters
    ----------
    cfg : AxisSimConfig
        The axis.
    f_hz : ndarray
        Frequencies in Hz (below the AOCS Nyquist).
    loop : ClosedDwsLoop, optional
        The closed DWS loop of ``cfg`` if already built.

    Returns
    -------
    ndarray of complex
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


def predicted_aocs_ugf(cfg: AxisSimConfig, loop: ClosedDwsLoop) -> float:
    """First unity-gain crossing of :func:`aocs_loop_response` below the AOCS Nyquist (Hz).

    Parameters
    ----------
    cfg : AxisSimConfig
        The axis.
    loop : ClosedDwsLoop
        Its closed DWS loop.
    """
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

    Parameters
    ----------
    cfg : AxisSimConfig
        The axis.
    jitter : JitterSeries
        Jitter commands (through HXP2's nonlinearity when ``cfg.jitter_hexapod`` has one).
    duration_s : float
        Length in seconds.
    nested : bool
        AOCS loop closed (False: FSM-only).
    engine : {"events", "fullrate"}
        Exact superposition, or every inner sample.
    noise : {"synth", "fullrate", "off"}
        Noise mode.
    rng : numpy.random.Generator, optional
        Draws the noise: two generators in the same state give the same noise sample path in
        every noise mode (so both configurations of a run see identical noise).
    cache : SimCache, optional
        Shares closed loops and synthesised noise between calls (default: a fresh one).

    Returns
    -------
    AxisOutputs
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
