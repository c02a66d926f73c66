"""Frequency responses moved onto another grid: log-magnitude and unwrapped phase, linear in log f."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.units import unwrap_rad

__all__ = ["interp_response"]


def interp_response(f_hz: ArrayLike, h: ArrayLike, f_new_hz: ArrayLike) -> NDArray[np.complex128]:
    """A response sampled on ``f_hz`` evaluated on ``f_new_hz`` by interpolation in log frequency.

    Log-magnitude and unwrapped phase are interpolated linearly (what a Bode plot draws between
    points); outside ``f_hz`` the end values are held, so callers check the range first.

    Parameters
    ----------
    f_hz : array_like, shape (n,)
        Increasing frequencies in Hz (> 0).
    h : array_like of complex, shape (n,)
        The response on ``f_hz``.
    f_new_hz : array_like, shape (m,)
        Where it is wanted, in Hz (> 0).

    Returns
    -------
    ndarray of complex, shape (m,)
    """
    x, xn = np.log(np.asarray(f_hz, dtype=float)), np.log(np.asarray(f_new_hz, dtype=float))
    h = np.asarray(h, dtype=complex)
    logmag = np.log(np.maximum(np.abs(h), 1e-300))
    ph = unwrap_rad(np.angle(h))
    return np.exp(np.interp(xn, x, logmag) + 1j * np.interp(xn, x, ph))
