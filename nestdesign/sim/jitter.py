"""GRACE-FO-like attitude jitter for the jitter simulator (physics sheet §4.2), or read from a file.

The synthetic series (one per axis, sampled at the simulator's update interval, 1 s by default)
is the sum of

* a Gaussian broadband part with the one-sided ASD ``asd(f)`` (default
  :func:`grace_fo_jitter_asd`: ``A0 f0 / sqrt(f^2 + f_lo^2) / sqrt(1 + (f/f2)^2)``), synthesised in
  the frequency domain on a record twice as long as needed (the first half is used, so the
  periodicity of FFT synthesis does not show);
* orbital harmonics ``A / n sin(2 pi n f_orb t + phi_n)``, ``n = 1..n_lines``, random phases;
* thruster events: a Poisson process (``thruster_rate_per_day``); each event starts an angular rate
  ``r`` (uniform magnitude in ``thruster_rate_step_rad_s``, random sign) that the AOCS damps
  critically with time constant ``tau``: ``theta(t) = r (t - t0) exp(-(t - t0) / tau)``.

Everything is drawn from the ``numpy.random.Generator`` passed in (seeded by the caller), and the
series is referenced to its first sample (starts at 0), so a simulation can start at rest.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.errors import SimulationError
from nestdesign.lti.spectra import gaussian_noise_from_psd

__all__ = ["JitterModel", "JitterSeries", "grace_fo_jitter_asd", "synthesize_jitter", "read_jitter_file"]


def grace_fo_jitter_asd(
    f_hz: ArrayLike, a0: float = 50e-6, f0_hz: float = 1e-3, f_lo_hz: float = 5e-5, f2_hz: float = 2e-2
) -> NDArray[np.float64]:
    """Broadband GRACE-FO-like jitter ASD (rad/sqrt(Hz)), physics sheet §4.2."""
    f = np.asarray(f_hz, dtype=float)
    return a0 * f0_hz / np.sqrt(f * f + f_lo_hz**2) / np.sqrt(1.0 + (f / f2_hz) ** 2)


@dataclass(frozen=True)
class JitterModel:
    """Parameters of the synthetic jitter (defaults: physics sheet §4.2).

    Attributes
    ----------
    asd : callable or None
        Broadband one-sided ASD ``asd(f_hz)`` in rad/sqrt(Hz); None: no broadband part.
    orbital_line_amplitude_rad, orbital_frequency_hz, n_lines
        Orbital harmonics ``A / n`` at ``n f_orb``.
    thruster_rate_per_day, thruster_rate_step_rad_s, thruster_damping_s
        Thruster events (rate, range of the rate step magnitude, damping time).
    update_s : float
        Sample interval of the series (the simulator's update interval).
    scale : float
        Overall scale factor (e.g. to fit the hexapod's working range).
    """

    asd: Callable[[NDArray[np.float64]], NDArray[np.float64]] | None = grace_fo_jitter_asd
    orbital_line_amplitude_rad: float = 100e-6
    orbital_frequency_hz: float = 0.1765e-3
    n_lines: int = 10
    thruster_rate_per_day: float = 300.0
    thruster_rate_step_rad_s: tuple[float, float] = (1e-6, 5e-6)
    thruster_damping_s: float = 100.0
    update_s: float = 1.0
    scale: float = 1.0

    def __post_init__(self) -> None:
        if not self.update_s > 0:
            raise SimulationError(f"jitter update_s={self.update_s!r}: expected > 0")
        if self.n_lines < 0 or self.thruster_rate_per_day < 0 or self.thruster_damping_s <= 0:
            raise SimulationError("jitter: n_lines and thruster_rate_per_day must be >= 0, thruster_damping_s > 0")

    def without_events(self) -> "JitterModel":
        """Broadband part only (no lines, no thrusters): a stationary Gaussian process."""
        return JitterModel(self.asd, 0.0, self.orbital_frequency_hz, 0, 0.0, self.thruster_rate_step_rad_s,
                           self.thruster_damping_s, self.update_s, self.scale)


@dataclass(frozen=True)
class JitterSeries:
    """Jitter angle samples ``angle_rad[i]`` at ``t_s[i] = i * update_s``."""

    t_s: NDArray[np.float64]
    angle_rad: NDArray[np.float64]
    update_s: float
    source: str


def synthesize_jitter(model: JitterModel, duration_s: float, rng: np.random.Generator) -> JitterSeries:
    """Synthesise one axis of jitter covering ``duration_s`` (see module docstring).

    Parameters
    ----------
    model : JitterModel
        Parameters.
    duration_s : float
        Length to cover (the series has ``ceil(duration / update) + 1`` samples).
    rng : numpy.random.Generator
        Seeded random source.
    """
    if not duration_s > 0:
        raise SimulationError(f"duration_s={duration_s!r}: expected > 0")
    dt = model.update_s
    n = int(np.ceil(duration_s / dt)) + 1
    t = np.arange(n) * dt
    x = np.zeros(n)
    if model.asd is not None:
        asd = model.asd
        x += gaussian_noise_from_psd(lambda f: asd(f) ** 2, 2 * n, 1.0 / dt, rng)[:n]
    if model.n_lines:
        ph = rng.uniform(0.0, 2.0 * np.pi, model.n_lines)
        for k in range(1, model.n_lines + 1):
            x += model.orbital_line_amplitude_rad / k * np.sin(2 * np.pi * k * model.orbital_frequency_hz * t + ph[k - 1])
    if model.thruster_rate_per_day > 0:
        n_ev = rng.poisson(model.thruster_rate_per_day * duration_s / 86400.0)
        t0 = np.sort(rng.uniform(0.0, duration_s, n_ev))
        lo, hi = model.thruster_rate_step_rad_s
        r = rng.uniform(lo, hi, n_ev) * rng.choice([-1.0, 1.0], n_ev)
        tau = model.thruster_damping_s
        span = int(np.ceil(40.0 * tau / dt))
        for t_e, r_e in zip(t0, r, strict=True):
            i0 = int(np.ceil(t_e / dt))
            sl = slice(i0, min(n, i0 + span))
            u = t[sl] - t_e
            x[sl] += r_e * u * np.exp(-u / tau)
    x = model.scale * (x - x[0])
    return JitterSeries(t, x, dt, "synthetic")


def read_jitter_file(path: str | Path, column: str, *, update_s: float = 1.0) -> JitterSeries:
    """Read angles vs time from a CSV file (header row; a ``t_s`` column and one column per axis).

    The series is sampled and held at ``update_s`` (the value in force at each update instant) and
    referenced to its first sample.

    Raises
    ------
    SimulationError
        If the file lacks ``t_s`` or ``column``, is not numeric, or time is not increasing.
    """
    p = Path(path)
    with p.open(newline="") as fh:
        rows = list(csv.reader(row for row in fh if row.strip() and not row.lstrip().startswith("#")))
    if not rows:
        raise SimulationError(f"{p}: empty jitter file")
    head = [h.strip() for h in rows[0]]
    if "t_s" not in head or column not in head:
        raise SimulationError(f"{p}: header {head}: expected columns 't_s' and {column!r}")
    try:
        data = np.array([[float(r[head.index("t_s")]), float(r[head.index(column)])] for r in rows[1:]])
    except (ValueError, IndexError) as exc:
        raise SimulationError(f"{p}: non-numeric jitter data ({exc})") from None
    if data.shape[0] < 2 or np.any(np.diff(data[:, 0]) <= 0):
        raise SimulationError(f"{p}: expected at least 2 rows with strictly increasing t_s")
    t = data[:, 0] - data[0, 0]
    tu = np.arange(int(np.floor(t[-1] / update_s)) + 1) * update_s
    idx = np.searchsorted(t, tu + 1e-9 * update_s, side="right") - 1
    x = data[idx, 1]
    return JitterSeries(tu, x - x[0], update_s, str(p))
