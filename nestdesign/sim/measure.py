"""Simulated swept-sine (SR785-style) open-loop measurement of a simulated loop.

As the paper measured its loops: a stepped sine is injected at the loop's summing point (the FSM
setpoint for the DWS-FSM loop, the gamma/eta signal for the SAA-AOCS loop), the two channels on
either side of the summing point are recorded in the time-domain simulation, and after
``settle_cycles`` each is demodulated at the drive frequency over ``integration_cycles`` (least
squares on cos, sin and a constant).  The open loop is ``L = -B / A`` with ``A`` the signal after
the summing point and ``B`` the loop's return before it.

* DWS loop: the discrete closed DWS loop the simulator runs (:mod:`nestdesign.sim.discrete`) is
  driven sample by sample at the DWS rate: ``A = S d`` (plant input), ``B = -T d``.
* AOCS loop: the event engine runs the nested loop at the AOCS rate (hexapod linear, jitter and
  noise off) with the injection added to the AOCS reading: ``A = y + d``, ``B = y``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from nestdesign.atomic import atomic_write_bytes
from nestdesign.errors import SimulationError
from nestdesign.io.sr785 import format_srmeasure
from nestdesign.sim.config import AxisSimConfig
from nestdesign.sim.discrete import ClosedDwsLoop, build_closed_dws_loop
from nestdesign.sim.engines import AocsSetup, run_events

__all__ = ["SweptSine", "LoopMeasurement", "measure_loop", "write_measurement"]


@dataclass(frozen=True)
class SweptSine:
    """Stepped-sine settings (as the SR785's swept-sine set-up).

    Attributes
    ----------
    f_start_hz, f_stop_hz : float
        Log sweep limits (below the loop's Nyquist).
    points : int
        Number of frequencies.
    amplitude : float
        Injected amplitude (rad, in the units of the summing point).
    settle_cycles, integration_cycles : int
        Cycles discarded, then demodulated, at each frequency.
    """

    f_start_hz: float
    f_stop_hz: float
    points: int = 60
    amplitude: float = 1e-6
    settle_cycles: int = 15
    integration_cycles: int = 20

    def __post_init__(self) -> None:
        if not (0 < self.f_start_hz < self.f_stop_hz and math.isfinite(self.f_stop_hz)):
            raise SimulationError(
                f"swept sine: f_start_hz={self.f_start_hz!r}, f_stop_hz={self.f_stop_hz!r}: expected 0 < start < stop"
            )
        if self.points < 2 or self.settle_cycles < 0 or self.integration_cycles < 1:
            raise SimulationError(
                f"swept sine: points={self.points}, settle_cycles={self.settle_cycles}, integration_cycles="
                f"{self.integration_cycles}: expected points >= 2, settle >= 0, integration >= 1"
            )
        if not self.amplitude > 0:
            raise SimulationError(f"swept sine: amplitude={self.amplitude!r}: expected > 0")

    @property
    def f_hz(self) -> NDArray[np.float64]:
        """The frequency list."""
        return np.geomspace(self.f_start_hz, self.f_stop_hz, self.points)


@dataclass(frozen=True)
class LoopMeasurement:
    """A simulated open-loop measurement: frequencies, ``L = -B/A``, and how it was taken."""

    loop: str
    f_hz: NDArray[np.float64]
    h: NDArray[np.complex128]
    sweep: SweptSine
    fs_hz: float


def _demod(x: NDArray, w: float, n0: int) -> complex:
    """Complex amplitude of ``x[n0:]`` at ``w`` rad/sample (least squares on cos, sin, 1)."""
    n = np.arange(n0, x.size)
    M = np.stack([np.cos(w * n), np.sin(w * n), np.ones(n.size)], axis=1)
    c, *_ = np.linalg.lstsq(M, x[n0:], rcond=None)
    return complex(c[0], -c[1])


def _cycles(sweep: SweptSine, f: float, fs: float) -> tuple[int, int]:
    n_settle = int(math.ceil(sweep.settle_cycles * fs / f))
    n_int = int(math.ceil(sweep.integration_cycles * fs / f))
    return n_settle, n_int


def _measure_dws(cfg: AxisSimConfig, loop: ClosedDwsLoop, sweep: SweptSine) -> NDArray[np.complex128]:
    fs = cfg.fs_dws_hz
    n_tr = loop.settle_samples(1e-12)
    out = []
    for f in sweep.f_hz:
        n_settle, n_int = _cycles(sweep, f, fs)
        n_settle = max(n_settle, n_tr)
        w = 2 * math.pi * f / fs
        d = sweep.amplitude * np.sin(w * np.arange(n_settle + n_int))
        b = signal.sosfilt(loop.Tn, d)  # -T d: the loop's return at the summing point
        a = d + b  # S d: the FSM setpoint after the summing point
        out.append(-_demod(b, w, n_settle) / _demod(a, w, n_settle))
    return np.array(out)


def _measure_aocs(cfg: AxisSimConfig, loop: ClosedDwsLoop, sweep: SweptSine) -> NDArray[np.complex128]:
    fs_a = cfg.fs_aocs_hz
    R = int(cfg.decimation)
    dh = max(1, int(round(cfg.hexapod.delay_s * cfg.fs_dws_hz)))
    aocs = AocsSetup(np.atleast_2d(cfg.aocs_controller_sos), cfg.hexapod.linear(), cfg.g_meas, dh)
    jhex = cfg.jitter_hexapod.linear()
    out = []
    for f in sweep.f_hz:
        n_settle, n_int = _cycles(sweep, f, fs_a)
        n_settle = max(n_settle, int(math.ceil(20 * cfg.hexapod.tau_m_s * fs_a)) + 64)
        K = n_settle + n_int
        w = 2 * math.pi * f / fs_a
        d = sweep.amplitude * np.sin(w * np.arange(K))
        jit = np.zeros(int(K * R / cfg.fs_dws_hz / cfg.jitter_update_s) + 3)
        o = run_events(loop, R, cfg.cic_order, K, jit, cfg.jitter_update_s, jhex, aocs, None, None,
                       aocs_injection=d)
        y = o.aocs_reading
        out.append(-_demod(y, w, n_settle) / _demod(y + d, w, n_settle))
    return np.array(out)


def measure_loop(cfg: AxisSimConfig, kind: str, sweep: SweptSine, *, loop: ClosedDwsLoop | None = None) -> LoopMeasurement:
    """Simulated swept-sine open-loop measurement of ``cfg``'s ``kind`` loop (``"dws"``/``"aocs"``).

    Parameters
    ----------
    cfg : AxisSimConfig
        The simulated axis.
    kind : {"dws", "aocs"}
        Which loop (injection at its summing point, see the module docstring).
    sweep : SweptSine
        Frequencies, amplitude, settle and integration cycles; must lie below the loop's Nyquist.
    loop : ClosedDwsLoop, optional
        The closed DWS loop of ``cfg`` if already built.

    Returns
    -------
    LoopMeasurement
    """
    if kind not in ("dws", "aocs"):
        raise SimulationError(f"measure: loop kind {kind!r}: expected 'dws' or 'aocs'")
    fs = cfg.fs_dws_hz if kind == "dws" else cfg.fs_aocs_hz
    if sweep.f_stop_hz >= fs / 2:
        raise SimulationError(
            f"measure {cfg.name}.{kind}: f_stop_hz={sweep.f_stop_hz:g} is not below the loop's Nyquist {fs / 2:g} Hz"
        )
    loop = loop or build_closed_dws_loop(cfg.ass_closed_loop, cfg.dws_controller_sos, cfg.fs_dws_hz,
                                         cfg.computation_delay_samples, cfg.dws_offset_coupling)
    h = _measure_dws(cfg, loop, sweep) if kind == "dws" else _measure_aocs(cfg, loop, sweep)
    return LoopMeasurement(f"{cfg.name}.{kind}", sweep.f_hz, h, sweep, fs)


def write_measurement(m: LoopMeasurement, path: str | Path, *, timestamp: str = "Jan 01 2026 - 00:00:00") -> Path:
    """Write ``m`` as an SR785 SRmeasure file (readable by ``nestdesign inspect`` / ``fit``).

    Parameters
    ----------
    m : LoopMeasurement
        The measurement.
    path : str or Path
        Output file (written atomically).
    timestamp : str
        The header's timestamp (fixed default: same input, same bytes).

    Returns
    -------
    Path
    """
    comments = [
        f"SIMULATED measurement -- not instrument data; nestdesign simulate --measure {m.loop}",
        f"Injection amplitude {m.sweep.amplitude:g} rad at the {m.loop} summing point; loop rate {m.fs_hz:.9g} Hz; "
        "open loop L = -B/A (A after, B before the summing point)",
    ]
    text = format_srmeasure(m.f_hz, m.h, integration_cycles=m.sweep.integration_cycles,
                            settling_cycles=m.sweep.settle_cycles, timestamp=timestamp, comments=comments)
    p = Path(path)
    atomic_write_bytes(p, text.encode("latin-1"))
    return p
