"""Synthetic measurements with known truth for the fitting tests (shared helper, not a test)."""

from __future__ import annotations

import numpy as np

from nestdesign import FrequencyResponse
from nestdesign.lti.zpk import zpk_response

TWO_PI = 2 * np.pi


def pair(f_hz: float, q: float) -> list[complex]:
    """Conjugate pair of natural frequency f_hz and quality factor q (negative q: RHP)."""
    w = TWO_PI * f_hz
    re = -w / (2 * q)
    im = np.sqrt(w**2 - re**2)
    return [complex(re, im), complex(re, -im)]


def synthetic(zeros, poles, k, f_hz, *, delay_s=0.0, coherence=0.999, averages=10, seed=0,
              name="synthetic") -> tuple[FrequencyResponse, np.ndarray]:
    """Noisy response with Bendat-Piersol noise matching the stated coherence; returns (resp, truth)."""
    f_hz = np.asarray(f_hz, float)
    h = zpk_response(zeros, poles, k, f_hz, delay_s)
    g2 = np.broadcast_to(np.asarray(coherence, float), f_hz.shape).copy()
    sig = np.sqrt((1 - g2) / (2 * averages * g2))
    rng = np.random.default_rng(seed)
    noise = sig * (rng.standard_normal(f_hz.size) + 1j * rng.standard_normal(f_hz.size))
    return FrequencyResponse(f_hz, h * np.exp(noise), coherence=g2, averages=averages, name=name), h


def match_roots(found, truth) -> np.ndarray:
    """Indices pairing each true root with its nearest found root (greedy)."""
    found = list(np.asarray(found, complex))
    idx = []
    used: set[int] = set()
    for t in np.asarray(truth, complex):
        d = [abs(f - t) if i not in used else np.inf for i, f in enumerate(found)]
        j = int(np.argmin(d))
        used.add(j)
        idx.append(j)
    return np.array(idx)
