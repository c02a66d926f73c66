"""Configuration of one simulated axis (:class:`AxisSimConfig`) and the paper's lab set-up as one.

The paper's numbers live in :mod:`nestdesign.models.lab` (their one home); this module only
assembles them into an :class:`AxisSimConfig`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from nestdesign.errors import SimulationError
from nestdesign.lti.c2d import discretize
from nestdesign.lti.zpk import Zpk
from nestdesign.models import lab
from nestdesign.sim.noise import NoiseFn
from nestdesign.sim.hexapod import HexapodModel

__all__ = ["AxisSimConfig", "paper_axis_config", "dws_noise_default", "ass_noise_default"]

AOCS_RATE_HZ = 1.0 / lab.AOCS_TS_S  # 2.384186 Hz (physics sheet §0)


def _discrete_integrator(k: float, fs_hz: float) -> NDArray[np.float64]:
    """Tustin-discretised ``k / s`` as SOS (via nestdesign.discretize)."""

    return discretize(Zpk([], [0.0], k), fs_hz, "tustin").sos


@dataclass(frozen=True)
class AxisSimConfig:
    """Explicit parameters of one axis of the simulation.

    Attributes
    ----------
    name : str
        Axis name (``"h"`` or ``"v"``).
    fs_dws_hz : float
        DWS controller rate (inner simulation rate).
    ass_closed_loop : Zpk
        Continuous inner ASS-FSM closed loop (FSM angle per setpoint, unit DC gain), with delay;
        any extra DWS-path delay (phasemeter) belongs in its ``delay_s``.
    dws_controller_sos : ndarray
        DWS controller at ``fs_dws_hz`` (FSM setpoint per DWS error, both in beam-angle units).
    decimation : int
        CIC decimation ratio ``R`` to the AOCS rate ``fs_dws_hz / R``.
    aocs_controller_sos : ndarray
        AOCS controller at the AOCS rate (hexapod command per SAA estimate).
    m_fsm_from_hex : float
        Matrix2 element: FSM rotation per bench rotation (about -0.5).
    hexapod, jitter_hexapod : HexapodModel
        AOCS hexapod (with nonlinearity) and jitter simulator (linear part used).
    computation_delay_samples : int
        DWS controller computation delay.
    cic_order : int
        CIC order ``N``.
    dws_noise_asd : callable or None
        DWS sensor noise, beam-angle rad/sqrt(Hz).
    ass_noise_asd : callable or None
        ASS sensor noise, FSM-angle rad/sqrt(Hz).
    aocs_gain : float or None
        The AOCS-side inverse Matrix2 element (default ``1 / m_fsm_from_hex``).
    aocs_ugf_hz : float or None
        Upper band edge of the pointing-rms comparison (default: computed from the loop).
    jitter_update_s : float
        Jitter simulator update interval.
    dws_offset_coupling : float
        DWS offset per rad of SAA (the paper's SAA-dependent DWS offset, seen as pointing error).
    environment_asd : callable or None
        Lab-environment (air, thermal) angle noise seen by the in-loop DWS sensor, beam-angle
        rad/sqrt(Hz); it adds to the DWS noise (the loop writes both onto the pointing).
    qpr2_noise_asd : callable or None
        Read-out noise of the out-of-loop pointing sensor (QPR2), rad/sqrt(Hz) at the output rate.
    qpr2_gain_error, qpr2_offset_rad : float
        QPR2 conversion error (relative) and static offset: ``qpr2 = (1 + g) eps + n + offset``.
    """

    name: str
    fs_dws_hz: float
    ass_closed_loop: Zpk
    dws_controller_sos: NDArray[np.float64]
    decimation: int
    aocs_controller_sos: NDArray[np.float64]
    m_fsm_from_hex: float
    hexapod: HexapodModel
    jitter_hexapod: HexapodModel
    computation_delay_samples: int = 1
    cic_order: int = 4
    dws_noise_asd: NoiseFn | None = None
    ass_noise_asd: NoiseFn | None = None
    aocs_gain: float | None = None
    aocs_ugf_hz: float | None = None
    jitter_update_s: float = 1.0
    dws_offset_coupling: float = 0.0
    environment_asd: NoiseFn | None = None
    qpr2_noise_asd: NoiseFn | None = None
    qpr2_gain_error: float = 0.0
    qpr2_offset_rad: float = 0.0

    def __post_init__(self) -> None:
        if not (self.fs_dws_hz > 0 and math.isfinite(self.fs_dws_hz)):
            raise SimulationError(f"axis {self.name}: fs_dws_hz={self.fs_dws_hz!r}: expected > 0")
        if int(self.decimation) != self.decimation or self.decimation < 2:
            raise SimulationError(f"axis {self.name}: decimation={self.decimation!r}: expected an integer >= 2")
        if self.m_fsm_from_hex == 0:
            raise SimulationError(f"axis {self.name}: m_fsm_from_hex must be non-zero")
        if self.computation_delay_samples < 0:
            raise SimulationError(f"axis {self.name}: computation_delay_samples must be >= 0")

    @property
    def fs_aocs_hz(self) -> float:
        """AOCS (and output) rate."""
        return self.fs_dws_hz / self.decimation

    @property
    def g_meas(self) -> float:
        """AOCS measurement gain ``aocs_gain * m`` (1 when Matrix2 is inverted exactly)."""
        g = 1.0 / self.m_fsm_from_hex if self.aocs_gain is None else self.aocs_gain
        return g * self.m_fsm_from_hex

    def linear(self) -> "AxisSimConfig":
        """The same axis with the hexapod nonlinearity off."""
        return replace(self, hexapod=self.hexapod.linear())

    def dws_path_asd(self) -> NoiseFn | None:
        """DWS sensor noise and lab environment together (independent, PSDs add)."""
        d, e = self.dws_noise_asd, self.environment_asd
        if e is None:
            return d
        if d is None:
            return e
        return lambda f: np.sqrt(np.asarray(d(f), float) ** 2 + np.asarray(e(f), float) ** 2)

    def with_noise(self, dws: NoiseFn | None, ass: NoiseFn | None) -> "AxisSimConfig":
        """The same axis with other noise ASDs (None: off)."""
        return replace(self, dws_noise_asd=dws, ass_noise_asd=ass)

    def describe(self) -> dict[str, Any]:
        """JSON-friendly summary (for provenance)."""
        return {
            "fs_dws_hz": self.fs_dws_hz,
            "decimation": int(self.decimation),
            "fs_aocs_hz": self.fs_aocs_hz,
            "cic_order": self.cic_order,
            "computation_delay_samples": self.computation_delay_samples,
            "m_fsm_from_hex": self.m_fsm_from_hex,
            "dws_offset_coupling": self.dws_offset_coupling,
            "environment": self.environment_asd is not None,
            "qpr2_noise": self.qpr2_noise_asd is not None,
            "qpr2_gain_error": self.qpr2_gain_error,
            "qpr2_offset_rad": self.qpr2_offset_rad,
            "g_meas": self.g_meas,
            "ass_closed_loop": self.ass_closed_loop.to_dict(),
            "dws_controller_sos": np.asarray(self.dws_controller_sos).tolist(),
            "aocs_controller_sos": np.asarray(self.aocs_controller_sos).tolist(),
            "hexapod": vars(self.hexapod).copy(),
            "jitter_hexapod": vars(self.jitter_hexapod).copy(),
        }


def _paper_ass(axis: str) -> Zpk:
    poles, k, delay = lab.ass_compact_zpk_parts(axis)
    return Zpk([], poles, k, delay)


#: The sheet's DWS noise (beam angle), the one definition in :mod:`nestdesign.models.lab`.
dws_noise_default = lab.dws_noise_asd
#: The sheet's ASS noise (FSM angle).
ass_noise_default = lab.ass_noise_asd


def paper_axis_config(
    axis: str,
    *,
    fs_dws_hz: float = 80e6 / 2**12,
    nonlinear: bool = True,
    noise: bool = True,
    dws_offset_coupling: float = 0.0,
) -> AxisSimConfig:
    """The paper's loops with the physics-sheet plants (C_dws = K_o/s, C_aocs = K_i/s, Tustin).

    The DWS-path delay of the sheet's open loop (125 us on top of the inner loop) is split into the
    one-sample computation delay, the half-sample hold and the remainder added to the inner loop's
    delay.

    Parameters
    ----------
    axis : {"h", "v"}
        Horizontal (yaw) or vertical (pitch) axis.
    fs_dws_hz : float
        DWS-FSM controller rate in Hz.
    nonlinear : bool
        Hexapod quantiser, backlash and rate limit on.
    noise : bool
        DWS and ASS sensor noise from the sheet on.
    dws_offset_coupling : float
        Coupling of the FSM offset into the DWS signal.

    Returns
    -------
    AxisSimConfig
    """
    if axis not in ("h", "v"):
        raise SimulationError(f"axis={axis!r}: expected 'h' or 'v'")
    i = 0 if axis == "h" else 1
    R = int(round(fs_dws_hz / AOCS_RATE_HZ))
    ass = _paper_ass(axis)
    extra = max(0.0, lab.TAU_PM_DWS - 1.5 / fs_dws_hz)
    ass = Zpk(ass.zeros, ass.poles, ass.k, ass.delay_s + extra)
    nl = lab.HEXAPOD_NONLINEARITY
    tau_m = lab.TAU_M_HEX[axis]
    hexa = (HexapodModel(tau_m, lab.TAU_HEX_S, nl["quantum_rad"], nl["backlash_rad"], nl["rate_limit_rad_s"])
            if nonlinear else HexapodModel(tau_m, lab.TAU_HEX_S))
    return AxisSimConfig(
        name=axis,
        fs_dws_hz=fs_dws_hz,
        ass_closed_loop=ass,
        dws_controller_sos=_discrete_integrator(lab.K_O_DWS[axis], fs_dws_hz),
        decimation=R,
        aocs_controller_sos=_discrete_integrator(lab.K_I_AOCS[axis], fs_dws_hz / R),
        m_fsm_from_hex=float(lab.M_FSM_FROM_HEX[i, i]),
        hexapod=hexa,
        jitter_hexapod=HexapodModel(lab.TAU_M_HEX["h"], lab.TAU_HEX_S),
        dws_noise_asd=dws_noise_default if noise else None,
        ass_noise_asd=ass_noise_default if noise else None,
        aocs_ugf_hz=lab.AOCS_UGF_HZ[axis],
        dws_offset_coupling=dws_offset_coupling,
    )
