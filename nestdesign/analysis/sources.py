"""Expected spectra of the simulation's sources, for the pointing budget (issue 15.7).

The time-domain simulation draws sources the plain ASD models cannot describe: thruster events
(a Poisson impulse train through the AOCS damping), orbital lines (sinusoids) and the lab read-out
(environment, QPR2 noise, QPR2 gain error), plus the SAA-dependent DWS offset.  A pointing source
``asd: {model: simulation, part: ...}`` takes the numbers from the spec's ``simulation`` section,
and the path factors ``dws_offset`` / ``qpr2_gain`` read theirs from it too, so the budget and the
simulation share one set of numbers.

* Thrusters: events at Poisson rate ``lambda`` (1/s), each ``theta(t) = r t exp(-t/tau)`` for
  ``t >= 0`` with ``|r|`` uniform in ``[r_lo, r_hi]`` and a random sign.  Campbell's theorem gives
  the one-sided PSD ``2 lambda E[r^2] |X(f)|^2`` with ``X(f) = 1 / (1/tau + 2 pi i f)^2``, i.e.
  ``2 lambda E[r^2] tau^4 / (1 + (2 pi f tau)^2)^2`` and ``E[r^2] = (r_lo^2 + r_lo r_hi + r_hi^2)/3``.
* Orbital lines: ``A/n sin(2 pi n f_orb t + phi_n)``, a line of power ``(A/n)^2 / 2`` at ``n f_orb``
  (discrete: the budget adds ``|H(f_n)|^2 (A/n)^2/2`` to its band-limited mean square when
  ``f_n`` lies in the band, and the lines have no ASD on the frequency grid).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.analysis.requirements import asd_function
from nestdesign.errors import SpecError

__all__ = ["thruster_psd", "orbital_lines", "LineSet", "source_spectrum", "path_factor_value"]


def thruster_psd(f_hz: ArrayLike, rate_per_day: float, rate_step_rad_s: tuple[float, float],
                 damping_s: float) -> NDArray[np.float64]:
    """One-sided PSD (rad^2/Hz) of the thruster-event jitter (module docstring).

    Parameters
    ----------
    f_hz : array_like
        Frequencies.
    rate_per_day : float
        Poisson rate of events.
    rate_step_rad_s : (float, float)
        Range of the rate-step magnitude (uniform).
    damping_s : float
        Critical damping time constant ``tau``.
    """
    f = np.asarray(f_hz, float)
    lam = rate_per_day / 86400.0
    lo, hi = rate_step_rad_s
    er2 = (lo * lo + lo * hi + hi * hi) / 3.0
    tau = damping_s
    return 2.0 * lam * er2 * tau**4 / (1.0 + (2 * np.pi * f * tau) ** 2) ** 2


@dataclass(frozen=True)
class LineSet:
    """Discrete lines: frequencies and amplitudes (peak, rad)."""

    f_hz: NDArray[np.float64]
    amplitude: NDArray[np.float64]

    def power_in(self, lo: float, hi: float, gain: NDArray | None = None) -> float:
        """Mean square of the lines in ``[lo, hi]`` (``gain``: |path| at each line)."""
        g = np.ones_like(self.f_hz) if gain is None else np.abs(np.asarray(gain))
        sel = (self.f_hz >= lo) & (self.f_hz <= hi)
        return float(np.sum((g[sel] * self.amplitude[sel]) ** 2 / 2.0))


def orbital_lines(amplitude_rad: float, f_orb_hz: float, n_lines: int, scale: float = 1.0) -> LineSet:
    """The orbital harmonics ``A/n`` at ``n f_orb``, ``n = 1..n_lines``."""
    n = np.arange(1, int(n_lines) + 1, dtype=float)
    return LineSet(n * f_orb_hz, scale * amplitude_rad / n if n.size else n)


def source_spectrum(asd: Any, simulation: Any, base_dir: Path | None = None) -> Callable[[NDArray], NDArray] | LineSet:
    """ASD function (rad/sqrt(Hz)) of a pointing source, or a :class:`LineSet` for orbital lines.

    Parameters
    ----------
    asd : AsdSpec
        The source's ``asd``; plain models go to :func:`asd_function`.
    simulation : Simulation or None
        The spec's ``simulation`` section (``model: simulation`` parts read it).
    base_dir : Path, optional
        For ``file`` models.
    """
    if asd.model != "simulation":
        return asd_function(asd, base_dir)
    if simulation is None:
        raise SpecError(f"ASD model 'simulation' (part {asd.part!r}) needs the spec's simulation section")
    sc = asd.scale
    part = asd.part
    if part in ("thrusters", "orbital_lines"):
        j = simulation.jitter
        if j.file:
            raise SpecError(f"ASD part {part!r}: simulation.jitter is read from {j.file!r}, which has no "
                            "thruster/line model; give the budget an ASD file instead")
        if part == "orbital_lines":
            return orbital_lines(j.orbital_line_amplitude_rad, j.orbital_frequency_hz, j.n_lines, sc * j.scale)
        rate, step, tau, js = j.thruster_rate_per_day, tuple(j.thruster_rate_step_rad_s), j.thruster_damping_s, j.scale
        return lambda f: sc * js * np.sqrt(thruster_psd(f, rate, step, tau))
    ro = simulation.readout
    inner = ro.environment if part == "environment" else ro.qpr2_noise
    if inner is None:
        return lambda f: np.zeros_like(np.asarray(f, float))
    fn = asd_function(inner, base_dir)
    return lambda f: sc * fn(f)


def path_factor_value(token: str, axis: str, simulation: Any) -> float:
    """Value of a simulation path factor (``dws_offset``, ``qpr2_gain``) on ``axis``."""
    if simulation is None:
        raise SpecError(f"path factor {token!r} needs the spec's simulation section")
    if token == "dws_offset":
        return simulation.dws_offset(axis)
    if token == "qpr2_gain":
        return 1.0 + float(simulation.readout.qpr2_gain_error)
    raise SpecError(f"unknown path factor {token!r}")  # pragma: no cover (the schema refuses it)
