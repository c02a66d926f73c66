"""Gaussian noise with a given one-sided PSD (or PSD matrix), synthesised by FFT."""

from __future__ import annotations

from typing import Callable

import numpy as np
from numpy.typing import NDArray

__all__ = ["gaussian_noise_from_psd"]


def gaussian_noise_from_psd(
    psd: Callable[[NDArray[np.float64]], NDArray],
    n: int,
    fs_hz: float,
    rng: np.random.Generator,
) -> NDArray[np.float64]:
    """Synthesise Gaussian series with a given one-sided PSD (matrix) by FFT (frequency-domain method).

    Parameters
    ----------
    psd : callable
        ``psd(f_hz)`` for the rfft frequencies ``f_hz[1:]`` (DC excluded, set to zero) returning
        either an array ``(n_f,)`` (one series) or ``(n_f, p, p)`` Hermitian one-sided PSD matrices
        (p jointly Gaussian series).
    n : int
        Number of samples.
    fs_hz : float
        Sampling rate.
    rng : numpy.random.Generator
        Random source (seeded by the caller).

    Returns
    -------
    ndarray
        ``(n,)`` or ``(p, n)``.  The process is periodic with period ``n / fs``; its periodogram
        expectation equals the PSD on the DFT grid, and its variance is
        ``sum_k P(f_k) df`` with the Nyquist bin (even ``n``) counted with half a bin, as a
        one-sided PSD must be.
    """
    nf = n // 2 + 1
    f = np.arange(1, nf) * fs_hz / n
    p = np.asarray(psd(f))
    scale = np.sqrt(n * fs_hz / 2.0)
    if p.ndim == 1:
        z = (rng.standard_normal(nf - 1) + 1j * rng.standard_normal(nf - 1)) / np.sqrt(2.0)
        spec = np.zeros(nf, complex)
        spec[1:] = z * np.sqrt(np.clip(p, 0.0, None)) * scale
        if n % 2 == 0:  # the Nyquist bin is real with variance P scale^2 (half a bin of band)
            spec[-1] = spec[-1].real * np.sqrt(2.0)
        return np.fft.irfft(spec, n)
    dim = p.shape[1]
    lam, vec = np.linalg.eigh(p)  # robust matrix square root (PSD matrices may be singular)
    lchol = vec * np.sqrt(np.clip(lam, 0.0, None))[:, None, :]
    z = (rng.standard_normal((nf - 1, dim)) + 1j * rng.standard_normal((nf - 1, dim))) / np.sqrt(2.0)
    spec = np.zeros((dim, nf), complex)
    spec[:, 1:] = np.einsum("fij,fj->if", lchol, z) * scale
    if n % 2 == 0:
        spec[:, -1] = spec[:, -1].real * np.sqrt(2.0)
    return np.fft.irfft(spec, n, axis=1)
