"""Spectra: LPSD on a logarithmic axis (:mod:`~.lpsd`), Welch (:mod:`~.welch`), band-limited rms and
the NSF mask (:mod:`~.bands`), Gaussian noise from a PSD (:mod:`~.synthesis`); the result type
:class:`Spectrum` and the shared checks live in :mod:`~.spectrum`.
"""

from __future__ import annotations

from nestdesign.lti.spectra.bands import band_limited_rms, nsf
from nestdesign.lti.spectra.lpsd import lpsd
from nestdesign.lti.spectra.spectrum import Spectrum
from nestdesign.lti.spectra.synthesis import gaussian_noise_from_psd
from nestdesign.lti.spectra.welch import welch_asd

__all__ = [
    "Spectrum",
    "lpsd",
    "welch_asd",
    "band_limited_rms",
    "nsf",
    "gaussian_noise_from_psd",
]
