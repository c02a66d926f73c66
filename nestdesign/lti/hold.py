"""Sample-and-hold and decimator responses: the one home of the ZOH and CIC formulas."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.errors import ExportError
from nestdesign.units import TWO_PI

__all__ = ["hold_response", "hold_and_delay", "decimator_response"]


def hold_response(f_hz: ArrayLike, fs_hz: float, hold: str = "zoh") -> NDArray[np.complex128]:
    """Response of the output hold: ``(1 - exp(-jwT)) / (jwT)`` for ``"zoh"``, 1 for ``"none"``."""
    f = np.asarray(f_hz, dtype=float)
    if hold == "none":
        return np.ones(f.shape, complex)
    if hold != "zoh":
        raise ExportError(f"hold={hold!r}: expected 'zoh' or 'none'")
    x = np.pi * f / float(fs_hz)
    return np.sinc(f / float(fs_hz)) * np.exp(-1j * x)


def hold_and_delay(f_hz: NDArray, fs_hz: float | None, delay_samples: float, hold: str) -> NDArray:
    """``hold(f) * exp(-j w n / fs)`` of a sampled controller; ones when ``fs_hz`` is None."""
    f = np.asarray(f_hz, dtype=float)
    if fs_hz is None:
        return np.ones(f.shape, complex)
    return hold_response(f, fs_hz, hold) * np.exp(-1j * TWO_PI * f * delay_samples / fs_hz)


def decimator_response(f_hz: NDArray, fs_hz: float, order: int = 1, input_fs_hz: float | None = None) -> NDArray:
    """CIC / averaging decimator of order N to output rate ``fs_hz``.

    With ``input_fs_hz`` (ratio R = input/output): ``[sin(pi f R Ti) / (R sin(pi f Ti))]^N`` times
    the group delay ``exp(-j pi f Ti N (R-1))``; without it, the large-R limit
    ``sinc(f T)^N exp(-j pi f T N)`` (group delay N T / 2).
    """
    f = np.asarray(f_hz, dtype=float)
    T = 1.0 / fs_hz
    if input_fs_hz is None:
        return np.sinc(f * T) ** order * np.exp(-1j * np.pi * f * T * order)
    Ti = 1.0 / input_fs_hz
    R = input_fs_hz / fs_hz
    num = np.sinc(f * R * Ti) * R
    den = R * np.sinc(f * Ti)
    return (num / den) ** order * np.exp(-1j * np.pi * f * Ti * order * (R - 1))
