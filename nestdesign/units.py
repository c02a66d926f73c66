"""The only home of unit conversions: Hz <-> rad/s, dB <-> linear, deg <-> rad, phase unwrapping."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

TWO_PI = 2.0 * np.pi

__all__ = [
    "hz_to_rad_s",
    "rad_s_to_hz",
    "db_to_mag",
    "mag_to_db",
    "deg_to_rad",
    "rad_to_deg",
    "unwrap_deg",
    "unwrap_rad",
    "wrap_deg",
]


def hz_to_rad_s(f_hz: ArrayLike) -> NDArray[np.float64] | float:
    """Convert frequency in Hz to angular frequency in rad/s."""
    return TWO_PI * np.asarray(f_hz, dtype=float) if np.ndim(f_hz) else TWO_PI * float(f_hz)


def rad_s_to_hz(w_rad_s: ArrayLike) -> NDArray[np.float64] | float:
    """Convert angular frequency in rad/s to Hz."""
    return np.asarray(w_rad_s, dtype=float) / TWO_PI if np.ndim(w_rad_s) else float(w_rad_s) / TWO_PI


def db_to_mag(db: ArrayLike) -> NDArray[np.float64] | float:
    """Amplitude dB (20 log10) to linear magnitude."""
    return 10.0 ** (np.asarray(db, dtype=float) / 20.0)


def mag_to_db(mag: ArrayLike) -> NDArray[np.float64] | float:
    """Linear magnitude to amplitude dB (20 log10); zero maps to -inf."""
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(np.abs(np.asarray(mag)))


def deg_to_rad(deg: ArrayLike) -> NDArray[np.float64] | float:
    """Degrees to radians."""
    return np.deg2rad(deg)


def rad_to_deg(rad: ArrayLike) -> NDArray[np.float64] | float:
    """Radians to degrees."""
    return np.rad2deg(rad)


def unwrap_rad(phase_rad: ArrayLike) -> NDArray[np.float64]:
    """Unwrap a phase sequence in radians (removes jumps larger than pi)."""
    return np.unwrap(np.asarray(phase_rad, dtype=float))


def unwrap_deg(phase_deg: ArrayLike) -> NDArray[np.float64]:
    """Unwrap a phase sequence in degrees (removes jumps larger than 180 deg)."""
    return np.unwrap(np.asarray(phase_deg, dtype=float), period=360.0)


def wrap_deg(phase_deg: ArrayLike) -> NDArray[np.float64] | float:
    """Wrap phase into (-180, 180] degrees."""
    p = np.asarray(phase_deg, dtype=float)
    w = -((-p + 180.0) % 360.0) + 180.0
    return w if np.ndim(w) else float(w)
