"""Pure-delay handling: the user's choice parsed into bounds, and the joint initial estimate.

The delay is never absorbed into extra poles: for a candidate rational order, the initial
delay is the one (from a grid of 0 and log-spaced values up to a data-derived ceiling) whose
de-delayed data a vector fit of that order matches best; the nonlinear refinement then moves it
jointly with the roots inside the bounds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from nestdesign.errors import FitError

__all__ = ["DelaySpec", "parse_delay", "delay_grid"]


@dataclass(frozen=True)
class DelaySpec:
    """Delay bounds in seconds; ``lo == hi`` means fixed."""

    lo: float
    hi: float
    mode: str  # "auto", "none", "fixed", "bounds"

    @property
    def fixed(self) -> bool:
        """True when the delay is not a free parameter."""
        return self.lo == self.hi


def parse_delay(delay, f_hz: NDArray, phase_span_rad: float) -> DelaySpec:
    """Interpret ``delay``: ``"auto"``, ``None``/``0``/``"none"``, seconds, or ``(lo, hi)`` seconds.

    For ``"auto"`` the ceiling is the delay whose phase at the top of the band equals the data's
    unwrapped phase span plus 2 pi (a larger delay could not hide in the data).
    """
    if delay is None or (isinstance(delay, str) and delay.lower() in ("none", "0")):
        return DelaySpec(0.0, 0.0, "none")
    if isinstance(delay, str):
        if delay != "auto":
            raise FitError(f"delay: expected 'auto', 'none', seconds or (lo, hi), got {delay!r}")
        w_top = 2 * np.pi * float(f_hz[-1])
        return DelaySpec(0.0, (abs(phase_span_rad) + 2 * np.pi) / w_top, "auto")
    if np.ndim(delay) == 0:
        d = float(delay)
        if not np.isfinite(d) or d < 0:
            raise FitError(f"delay: expected a finite value >= 0 s, got {delay!r}")
        return DelaySpec(d, d, "none" if d == 0 else "fixed")
    try:
        lo, hi = (float(v) for v in delay)
    except (TypeError, ValueError):
        raise FitError(f"delay: expected 'auto', 'none', seconds or (lo, hi), got {delay!r}") from None
    if not (0 <= lo <= hi) or not np.isfinite(hi):
        raise FitError(f"delay: bounds must satisfy 0 <= lo <= hi < inf, got ({lo}, {hi})")
    return DelaySpec(lo, hi, "bounds")


def delay_grid(spec: DelaySpec, n: int = 10) -> NDArray[np.float64]:
    """Candidate initial delays (seconds) for the grid search."""
    if spec.fixed:
        return np.array([spec.lo])
    lo = max(spec.lo, spec.hi * 1e-3)
    grid = np.geomspace(lo, spec.hi, n)
    return np.unique(np.concatenate([[spec.lo], grid]))
