"""The one-sided spectral estimate type and what every estimator shares (windows, input checks)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.errors import AnalysisError

__all__ = ["Spectrum", "check_series", "window_samples"]


@dataclass(frozen=True)
class Spectrum:
    """A one-sided spectral estimate.

    Attributes
    ----------
    f_hz : ndarray
        Bin frequencies in Hz (strictly increasing).
    psd : ndarray
        One-sided power spectral density (unit^2/Hz).
    asd : ndarray
        ``sqrt(psd)`` (unit/sqrt(Hz)).
    enbw_hz : ndarray
        Equivalent noise bandwidth of each bin in Hz.
    n_averages : ndarray of int
        Number of averaged segments per bin.
    resolution_hz : ndarray
        Frequency resolution ``fs / L`` of each bin in Hz.
    method : str
        ``"lpsd"`` or ``"welch"``.
    window : str
        Window name.
    overlap : float
        Segment overlap fraction.
    fs_hz : float
        Sampling rate of the analysed series.
    """

    f_hz: NDArray[np.float64]
    psd: NDArray[np.float64]
    enbw_hz: NDArray[np.float64]
    n_averages: NDArray[np.int64]
    resolution_hz: NDArray[np.float64]
    method: str
    window: str
    overlap: float
    fs_hz: float
    asd: NDArray[np.float64] = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "asd", np.sqrt(self.psd))

    def relative_sigma(self) -> NDArray[np.float64]:
        """Approximate relative standard deviation of the PSD estimate per bin (``1/sqrt(K_eff)``).

        For 50 % overlapped Hann segments the effective number of independent averages is
        ``K / (1 + 2 c^2)`` with ``c^2 = 0.028`` (Welch's overlap correlation); other cases use ``K``.
        """
        k = self.n_averages.astype(float)
        c2 = 0.0278 if (self.window == "hann" and abs(self.overlap - 0.5) < 1e-9) else 0.0
        k_eff = k / (1.0 + 2.0 * c2 * np.clip(1.0 - 1.0 / k, 0.0, None))
        return 1.0 / np.sqrt(k_eff)


def window_samples(name: str, n: int, kaiser_beta: float) -> NDArray[np.float64]:
    """The periodic window ``name`` (``hann``, ``kaiser`` with ``kaiser_beta``, ``boxcar``) of ``n`` samples."""
    from scipy import signal  # deferred: scipy.signal takes ~1.5 s to import, and specs/tuning never need it

    if name == "hann":
        return signal.get_window("hann", n, fftbins=True)
    if name == "kaiser":
        return signal.get_window(("kaiser", kaiser_beta), n, fftbins=True)
    if name in ("boxcar", "rect"):
        return np.ones(n)
    raise AnalysisError(f"window={name!r}: expected 'hann', 'kaiser' or 'boxcar'")


def check_series(x: ArrayLike, fs_hz: float, overlap: float = 0.0) -> NDArray[np.float64]:
    """``x`` as a contiguous float series, checked: 1-D, >= 16 finite samples, ``fs_hz > 0``,
    ``0 <= overlap < 1``; :class:`~nestdesign.errors.AnalysisError` naming the value otherwise."""
    a = np.asarray(x, dtype=float)
    if a.ndim != 1 or a.size < 16:
        raise AnalysisError(f"x: expected a 1-D series of at least 16 samples, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise AnalysisError("x: contains NaN or inf")
    if not (np.isfinite(fs_hz) and fs_hz > 0):
        raise AnalysisError(f"fs_hz={fs_hz!r}: expected a positive sampling rate")
    if not (0.0 <= overlap < 1.0):
        raise AnalysisError(f"overlap={overlap!r}: expected 0 <= overlap < 1")
    return np.ascontiguousarray(a)
