"""Top-level requirements (pointing-error mask, sources, TTL) and time-domain simulation settings."""

from __future__ import annotations

import math
from typing import Any, Literal

from pydantic import Field, field_validator, model_validator

from nestdesign.spec.base import LOOP_ORDER, Band, Duration, Factor, Hz, Positive, Seconds, Seed, SpecModel, per_axis, spec_error

__all__ = ["AsdSpec", "Source", "Mask", "Pointing", "TTL", "Requirements", "Hexapod", "Jitter", "Simulation"]


AsdModel = Literal["white", "power_law", "grace_fo_jitter", "dws_noise", "ass_noise", "file", "simulation"]
#: ``model: simulation`` parts: the expected spectrum of a source the time-domain simulation draws
#: from the ``simulation`` section (thruster events and orbital lines of ``simulation.jitter``, the
#: environment and QPR2 noise of ``simulation.readout``), so that the budget and the simulation
#: share one set of numbers.
SimulationPart = Literal["thrusters", "orbital_lines", "environment", "qpr2_noise"]
#: Path factors read from the ``simulation`` section: ``dws_offset`` (the axis'
#: ``dws_offset_coupling``) and ``qpr2_gain`` (``1 + readout.qpr2_gain_error``).
SIMULATION_FACTORS = ("dws_offset", "qpr2_gain")


class AsdSpec(SpecModel):
    """An amplitude spectral density model (rad/sqrt(Hz)).

    ``white``: ``level``; ``power_law``: ``level * sqrt(1 + (f_corner/f)^alpha)``;
    ``grace_fo_jitter``: ``a0 * f0 / sqrt(f^2 + f_lo^2) / sqrt(1 + (f/f2)^2)`` (physics sheet §4.2);
    ``dws_noise``: ``level * sqrt(1 + (f_corner/f)^2)``; ``ass_noise``: ``level * sqrt(1 + f_corner/f)``;
    ``file``: CSV ``f_hz, asd`` interpolated in log-log; ``simulation``: the expected spectrum of the
    simulation's ``part`` (see :data:`SimulationPart`; orbital lines are discrete lines, which the
    budget adds to its rms as powers).
    """

    model: AsdModel
    level: Positive | None = None
    f_corner_hz: Hz | None = None
    alpha: float = Field(default=2.0, ge=-20, le=20)
    a0: Positive | None = None
    f0_hz: Hz = 1e-3
    f_lo_hz: Hz = 5e-5
    f2_hz: Hz = 2e-2
    path: str | None = None
    part: SimulationPart | None = None
    scale: Factor = 1.0

    @model_validator(mode="after")
    def _need(self) -> "AsdSpec":
        need = {
            "white": ["level"],
            "power_law": ["level", "f_corner_hz"],
            "dws_noise": ["level", "f_corner_hz"],
            "ass_noise": ["level", "f_corner_hz"],
            "grace_fo_jitter": ["a0"],
            "file": ["path"],
            "simulation": ["part"],
        }[self.model]
        missing = [n for n in need if getattr(self, n) is None]
        if missing:
            raise spec_error(f"missing {missing}, which ASD model {self.model!r} needs")
        return self


class Source(SpecModel):
    """A disturbance or noise source and the closed-loop path it takes to the pointing error.

    ``through`` lists factors ``S.<loop>`` / ``T.<loop>`` (and numbers) multiplied together, e.g.
    ``[S.dws, S.aocs]`` for attitude jitter, ``[T.dws]`` for DWS sensor noise.  Factors of a loop
    that an axis does not have evaluate to ``S = 1``, ``T = 0`` (the loop is open).
    """

    asd: AsdSpec
    through: tuple[str | float, ...]
    axes: tuple[str, ...] | None = None
    description: str = ""

    @field_validator("through", mode="before")
    @classmethod
    def _through(cls, v: Any) -> Any:
        if not isinstance(v, (list, tuple)):
            raise spec_error(f"found {v!r}, expected a list of factors S.<loop>, T.<loop> or numbers")
        out: list[Any] = []
        for i, given in enumerate(v):
            item = given
            if isinstance(item, str):
                fn, _, loop = item.partition(".")
                if (fn in ("S", "T") and loop in LOOP_ORDER) or item in SIMULATION_FACTORS:
                    out.append(item)
                    continue
                try:
                    item = float(item)
                except ValueError:
                    raise spec_error(f"found {item!r}, expected S.<loop> or T.<loop> with loop in {LOOP_ORDER}, "
                                     f"one of {SIMULATION_FACTORS}, or a number", str(i)) from None
            if isinstance(item, bool) or not isinstance(item, (int, float)) or not math.isfinite(item) \
                    or (item != 0 and not 1e-30 <= abs(item) <= 1e30):
                raise spec_error(f"found {item!r}, expected S.<loop>, T.<loop> or a finite number", str(i))
            out.append(float(item))
        return tuple(out)


class Mask(SpecModel):
    """Pointing-error mask ``level * NSF(f)``, ``NSF = sqrt(1 + (f_c/f)^4)``, on ``band_hz``."""

    level_rad_rthz: Positive
    f_c_hz: Hz = 3e-3
    band_hz: Band


class Pointing(SpecModel):
    """Pointing-error requirement: mask, sources and the rms band of the paper's eq. (3).

    ``rms_band_hz`` is one band for every axis or one per axis (``{h: [3e-3, 0.067], v: [3e-3,
    0.062]}``: the paper integrates each axis from 3 mHz to its own AOCS UGF).
    """

    mask: Mask
    sources: dict[str, Source] = {}
    rms_band_hz: Band | dict[str, Band] | None = None
    goal: bool = False

    def rms_band(self, axis: str) -> tuple[float, float] | None:
        """The rms band of ``axis`` (None: no rms requested)."""
        b = per_axis(self.rms_band_hz, axis, "requirements.pointing.rms_band_hz")
        return None if b is None else (float(b[0]), float(b[1]))


class TTL(SpecModel):
    """Tilt-to-length coefficients: LPS = a1 alpha + a2 alpha^2 + b1 beta + b2 beta^2 (paper eq. 4)."""

    a1_m_per_rad: Factor = 50e-6
    a2_m_per_rad2: Factor = 0.3
    b1_m_per_rad: Factor = -30e-6
    b2_m_per_rad2: Factor = 0.2
    alpha_axis: str = "h"
    beta_axis: str = "v"
    #: ``measured``: the paper's estimate, from the measured attitude (Matrix2 x the ASS-read FSM
    #: angles); ``bench``: from the simulated (true) bench attitude itself.  (Not ``true``: YAML
    #: would read it as a boolean.)
    attitude: Literal["measured", "bench"] = "measured"

    def part(self, axis: str, saa: Any) -> Any:
        """One axis' contribution to the LPS (m) for its attitude angle ``saa`` (rad)."""
        if axis == self.alpha_axis:
            return self.a1_m_per_rad * saa + self.a2_m_per_rad2 * saa**2
        if axis == self.beta_axis:
            return self.b1_m_per_rad * saa + self.b2_m_per_rad2 * saa**2
        return 0.0 * saa


class Requirements(SpecModel):
    """Top-level requirements."""

    pointing: Pointing | None = None
    ttl: TTL | None = None


class Hexapod(SpecModel):
    """Hexapod nonlinearity for the time-domain simulation."""

    quantum_rad: float = Field(default=2.5e-6, ge=0, le=1)
    backlash_rad: float = Field(default=10e-6, ge=0, le=1)
    rate_limit_rad_s: Positive | None = 10e-3
    enabled: bool = True


class Jitter(SpecModel):
    """Jitter injection for the time-domain simulation (physics sheet §4.2)."""

    asd: AsdSpec | None = None
    orbital_line_amplitude_rad: float = Field(default=100e-6, ge=0, le=1)
    orbital_frequency_hz: Hz = 0.1765e-3
    n_lines: int = Field(default=10, ge=0, le=1000)
    thruster_rate_per_day: float = Field(default=300.0, ge=0, le=1e6)
    thruster_rate_step_rad_s: tuple[float, float] = (1e-6, 5e-6)
    thruster_damping_s: Positive = 100.0
    update_s: Positive = 1.0
    file: str | None = None
    scale: Factor = 1.0

    @field_validator("thruster_rate_step_rad_s")
    @classmethod
    def _steps(cls, v: tuple[float, float]) -> tuple[float, float]:
        if not 0 <= v[0] <= v[1] <= 1:
            raise spec_error(f"found {list(v)}, expected [low, high] with 0 <= low <= high <= 1 rad/s")
        return v


class Readout(SpecModel):
    """The paper's measurement chain: an out-of-loop pointing sensor (QPR2) and the lab environment.

    ``environment``: angle noise of the in-air, thermally uncontrolled bench as seen by the
    in-loop DWS sensor (QPR1 path); the DWS loop writes it onto the real pointing (through
    ``T.dws``), so it appears in the out-of-loop reading of every configuration.  ``qpr2_noise``:
    the QPR2 read-out noise (read-out only).  ``qpr2_gain_error``: relative error of QPR2's
    conversion matrix element; ``qpr2_offset_rad``: its static offset.
    """

    environment: AsdSpec | None = None
    qpr2_noise: AsdSpec | None = None
    qpr2_gain_error: float = Field(default=0.0, ge=-0.5, le=0.5)
    qpr2_offset_rad: float = Field(default=0.0, ge=-1.0, le=1.0)


class Simulation(SpecModel):
    """Time-domain simulation settings."""

    inner_rate_hz: Hz | None = None
    duration_s: Duration = 86400.0
    seed: Seed = 0
    jitter: Jitter = Jitter()
    hexapod: Hexapod = Hexapod()
    jitter_hexapod_tau_s: Seconds = 0.774
    jitter_hexapod_delay_s: Seconds = 0.1
    jitter_hexapod: Hexapod = Hexapod(enabled=False)
    """Nonlinearity of the jitter simulator (HXP2), same options as the AOCS hexapod; off by default."""
    readout: Readout = Readout()
    dws_offset_coupling: float | dict[str, float] = 0.0
    """Pointing error (rad) per rad of spacecraft attitude from the SAA-dependent DWS offset
    (the paper: "the DWS offset ... varies with the SAA"); one value, or one per axis
    (``{h: ..., v: ...}``); 0 disables it."""

    @field_validator("dws_offset_coupling")
    @classmethod
    def _coupling(cls, v: float | dict[str, float]) -> float | dict[str, float]:
        vals = v.values() if isinstance(v, dict) else [v]
        if not all(0 <= float(x) <= 1e6 for x in vals):
            raise spec_error(f"found {v!r}, expected a number in [0, 1e6] or a mapping axis -> such a number")
        return v

    def dws_offset(self, axis: str) -> float:
        """``dws_offset_coupling`` of ``axis`` (the one value, or the axis' entry of the mapping)."""
        return float(per_axis(self.dws_offset_coupling, axis, "simulation.dws_offset_coupling"))


