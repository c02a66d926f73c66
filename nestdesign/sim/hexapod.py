"""Hexapod (AOCS emulator / jitter simulator) model for the time-domain simulation.

A hexapod receives one attitude command per update (AOCS rate, or 1 Hz for the jitter
simulator).  The command passes a static-per-update nonlinearity (physics sheet §3.2):

1. quantiser: rounded to a multiple of ``quantum_rad`` (minimum incremental motion);
2. backlash (play) band of full width ``backlash_rad``: the commanded position moves only when the
   command leaves the band ``[p - b/2, p + b/2]`` around the current position ``p``, and then by
   the excess (classic backlash operator);
3. rate limit: the change of the target per update is clipped to ``rate_limit_rad_s * T_update``;

then, after ``delay_s``, the target is followed by a first-order motion lag ``1/(1 + s tau_m)``
(sampled exactly: a target held between samples gives ``x[n+1] = rho x[n] + (1 - rho) target[n]``,
``rho = exp(-1/(fs tau_m))``).  With every nonlinearity off the hexapod is linear.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from nestdesign.errors import SimulationError

__all__ = ["HexapodModel", "HexapodNonlinearity"]


@dataclass(frozen=True)
class HexapodModel:
    """Dynamics and nonlinearity of one hexapod axis.

    Attributes
    ----------
    tau_m_s : float
        Motion-profile lag time constant (s).
    delay_s : float
        Command-to-motion delay (computation, TCP and trajectory start), s.
    quantum_rad : float
        Quantiser step (0: off).
    backlash_rad : float
        Full width of the backlash band (0: off).
    rate_limit_rad_s : float or None
        Maximum target change rate (None: off).
    """

    tau_m_s: float
    delay_s: float = 0.1
    quantum_rad: float = 0.0
    backlash_rad: float = 0.0
    rate_limit_rad_s: float | None = None

    def __post_init__(self) -> None:
        if not (self.tau_m_s > 0 and math.isfinite(self.tau_m_s)):
            raise SimulationError(f"hexapod tau_m_s={self.tau_m_s!r}: expected > 0")
        if not self.delay_s >= 0:
            raise SimulationError(f"hexapod delay_s={self.delay_s!r}: expected >= 0")
        if self.quantum_rad < 0 or self.backlash_rad < 0:
            raise SimulationError(
                f"hexapod quantum_rad={self.quantum_rad!r}, backlash_rad={self.backlash_rad!r}: expected >= 0"
            )
        if self.rate_limit_rad_s is not None and not self.rate_limit_rad_s > 0:
            raise SimulationError(f"hexapod rate_limit_rad_s={self.rate_limit_rad_s!r}: expected > 0 or None")

    @property
    def is_linear(self) -> bool:
        """True when quantiser, backlash and rate limit are all off."""
        return self.quantum_rad == 0 and self.backlash_rad == 0 and self.rate_limit_rad_s is None

    def linear(self) -> "HexapodModel":
        """The same dynamics with the nonlinearity switched off."""
        return HexapodModel(self.tau_m_s, self.delay_s)

    def pole(self, fs_hz: float) -> float:
        """Sampled lag pole ``rho = exp(-1 / (fs tau_m))``."""
        return math.exp(-1.0 / (fs_hz * self.tau_m_s))


class HexapodNonlinearity:
    """Stateful per-update map command -> target (quantiser, backlash, rate limit).

    Parameters
    ----------
    model : HexapodModel
        Nonlinearity parameters.
    update_s : float
        Time between commands (for the rate limit).
    initial_rad : float
        Initial position.
    """

    def __init__(self, model: HexapodModel, update_s: float, initial_rad: float = 0.0) -> None:
        self.q = float(model.quantum_rad)
        self.half_band = 0.5 * float(model.backlash_rad)
        self.max_step = math.inf if model.rate_limit_rad_s is None else float(model.rate_limit_rad_s) * update_s
        self.play = float(initial_rad)  # backlash output (position inside the play band)
        self.target = float(initial_rad)

    def step(self, command_rad: float) -> float:
        """Return the new target for ``command_rad`` and advance the state."""
        c = command_rad
        if self.q > 0.0:
            c = self.q * math.floor(c / self.q + 0.5)
        if self.half_band > 0.0:
            if c > self.play + self.half_band:
                self.play = c - self.half_band
            elif c < self.play - self.half_band:
                self.play = c + self.half_band
            c = self.play
        d = c - self.target
        if d > self.max_step:
            d = self.max_step
        elif d < -self.max_step:
            d = -self.max_step
        self.target += d
        return self.target
