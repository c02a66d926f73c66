"""Sensor-noise parts of the simulated outputs: synthesised at the output rate, or full-rate white.

Both modes give the noise contribution to (pointing error, FSM reading) after the closed DWS loop
and the CIC decimator; :mod:`nestdesign.sim.engines` adds it to the deterministic response.
Random streams: every function draws from the generator it is given and nothing else, so two
generators in the same state give the same sample path (both configurations of a run).
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from nestdesign.lti.sos import sos_response
from nestdesign.lti.spectra import gaussian_noise_from_psd
from nestdesign.sim.discrete import ClosedDwsLoop, cic_kernel

__all__ = ["NoiseFn", "synth_noise_outputs", "white_noise_fullrate", "fullrate_noise_outputs", "two_streams"]



NoiseFn = Callable[[NDArray[np.float64]], NDArray[np.float64]]


def synth_noise_outputs(
    loop: ClosedDwsLoop,
    dws_asd: NoiseFn | None,
    ass_beam_asd: NoiseFn | None,
    R: int,
    order: int,
    K: int,
    rng: np.random.Generator,
    l_max: int = 32,
    n_alias_grid: int = 2048,
) -> tuple[NDArray, NDArray]:
    """Noise parts of (eps, phi_m) at the output rate, exact in distribution (folded PSD matrix).

    One-sided output PSD matrix ``sum_l G(f_l) diag(P(|f_l|)) G(f_l)^H |H_cic(f_l)|^2`` over the
    aliases ``f_l = f + l fo``.  ``|H_cic(f_l)|^2 = sin(pi f / fo)^(2N) / (R sin(pi f_l / fs))^(2N)``:
    the numerator is common to all aliases and factored out.  The ``l = 0`` term is evaluated at
    every output bin; the aliased terms (``1 <= |l| <= l_max``, together at most ~1e-4 of the
    total for N = 4, and smooth in f once the common factor is removed) on an ``n_alias_grid``
    grid over ``[0, fo/2]`` and interpolated linearly.
    """

    fs = loop.fs_hz
    fo = fs / R
    l_max = int(min(l_max, math.floor((fs / 2 - fo / 2) / fo)))

    def smooth_terms(fb: NDArray, ls: NDArray) -> NDArray:
        fl = fb[:, None] + ls[None, :] * fo
        fa = np.abs(fl)
        ok = fa > 0
        fa_safe = np.where(ok, fa, fs / 4)
        den = (R * np.sin(np.pi * fa_safe / fs)) ** (2 * order)
        t = sos_response(loop.Tn, fa_safe, fs)
        sp = sos_response(loop.SP, fa_safe, fs)
        neg = fl < 0
        t, sp = np.where(neg, np.conj(t), t), np.where(neg, np.conj(sp), sp)
        pd = dws_asd(fa_safe) ** 2 if dws_asd is not None else np.zeros(fa.shape)
        pa = ass_beam_asd(fa_safe) ** 2 if ass_beam_asd is not None else np.zeros(fa.shape)
        # rows: eps = [Tn, SP] n ; phi_m = [-Tn, 1 - SP] n
        g = np.stack([np.stack([t, sp], -1), np.stack([-t, 1.0 - sp], -1)], -2)
        pdiag = np.stack([pd, pa], -1) * (ok / den)[..., None]
        return np.einsum("flis,fls,fljs->fij", g, pdiag, np.conj(g))

    def psd(f: NDArray) -> NDArray:
        common = np.sin(np.pi * f / fo) ** (2 * order)
        out = smooth_terms(f, np.array([0]))
        if l_max >= 1:
            ls = np.concatenate([np.arange(-l_max, 0), np.arange(1, l_max + 1)])
            fg = np.linspace(0.0, fo / 2, n_alias_grid)
            ag = smooth_terms(fg, ls)
            for i in range(2):
                for j in range(2):
                    out[:, i, j] += np.interp(f, fg, ag[:, i, j].real) + 1j * np.interp(f, fg, ag[:, i, j].imag)
        return out * common[:, None, None]

    y = gaussian_noise_from_psd(psd, K, fo, rng)
    return y[0], y[1]


def two_streams(rng: np.random.Generator) -> tuple[np.random.Generator, np.random.Generator]:
    """Two independent child generators drawn from ``rng``'s own stream.

    Unlike ``rng.spawn`` (which advances a seed sequence that generators built from the same
    ``SeedSequence`` object share), this depends only on ``rng``'s state: equal states give equal
    children, whichever generator was created first.

    Parameters
    ----------
    rng : numpy.random.Generator
        The parent generator (advanced by two draws).
    """
    s = rng.integers(0, 2**63 - 1, size=2, dtype=np.int64)
    return np.random.default_rng(int(s[0])), np.random.default_rng(int(s[1]))


def white_noise_fullrate(
    dws_white: float, ass_beam_white: float, fs: float, n: int, rng: np.random.Generator
) -> tuple[NDArray, NDArray]:
    """Full-rate white noise with one-sided ASDs ``dws_white``, ``ass_beam_white`` (rad/sqrt(Hz)).

    The two series come from the two child streams :func:`two_streams` draws from ``rng``, so
    drawing them in chunks (:func:`fullrate_noise_outputs`) gives the same samples.
    """
    sd = math.sqrt(fs / 2.0)
    g1, g2 = two_streams(rng)
    return g1.standard_normal(n) * (dws_white * sd), g2.standard_normal(n) * (ass_beam_white * sd)


def fullrate_noise_outputs(
    loop: ClosedDwsLoop,
    dws_white: float,
    ass_beam_white: float,
    R: int,
    order: int,
    K: int,
    rng: np.random.Generator,
    chunk_blocks: int = 512,
) -> tuple[NDArray, NDArray]:
    """CIC-decimated noise parts of (eps, phi_m) from full-rate white noise, streamed in chunks.

    The same samples as :func:`white_noise_fullrate` (hence as :func:`run_fullrate` given those
    arrays), filtered with carried ``sosfilt`` state and decimated with the polyphase block form of
    :func:`cic_decimate`; memory is ``O(chunk_blocks * R)`` whatever the duration.
    """
    fs = loop.fs_hz
    sd = math.sqrt(fs / 2.0)
    g1, g2 = two_streams(rng)
    h = cic_kernel(R, order)
    nb = -(-h.size // R)
    hp = np.zeros(nb * R)
    hp[: h.size] = h
    hrev = hp.reshape(nb, R)[:, ::-1].T
    n = (K - 1) * R + 1
    zt = np.zeros((loop.Tn.shape[0], 2))
    zp = np.zeros((loop.SP.shape[0], 2))
    ye, yp = np.zeros(K), np.zeros(K)
    prev_e = np.zeros((nb - 1, nb))
    prev_p = np.zeros((nb - 1, nb))
    done = 0  # noise samples drawn so far
    for q0 in range(0, K, chunk_blocks):
        q1 = min(K, q0 + chunk_blocks)
        lo = max(0, q0 * R - R + 1)
        hi = (q1 - 1) * R + 1  # exclusive
        cnt = hi - lo
        nd = g1.standard_normal(cnt) * (dws_white * sd)
        na = g2.standard_normal(cnt) * (ass_beam_white * sd)
        e1, zt = signal.sosfilt(loop.Tn, nd, zi=zt)
        e2, zp = signal.sosfilt(loop.SP, na, zi=zp)
        e = e1 + e2
        ph = na - e
        pad = (q1 - q0) * R - cnt  # R - 1 leading zeros in the first chunk only
        qe = np.concatenate([np.zeros(pad), e]).reshape(q1 - q0, R) @ hrev
        qp = np.concatenate([np.zeros(pad), ph]).reshape(q1 - q0, R) @ hrev
        ae = np.vstack([prev_e, qe])
        ap = np.vstack([prev_p, qp])
        for b in range(nb):
            ye[q0:q1] += ae[nb - 1 - b : nb - 1 - b + (q1 - q0), b]
            yp[q0:q1] += ap[nb - 1 - b : nb - 1 - b + (q1 - q0), b]
        prev_e, prev_p = ae[-(nb - 1):] if nb > 1 else ae[:0], ap[-(nb - 1):] if nb > 1 else ap[:0]
        done += cnt
    assert done == n
    return ye, yp
