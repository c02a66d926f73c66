#!/usr/bin/env python
"""Write the synthetic SR785 example measurements of the GRACE-FO-like lab set-up into plants/.

Usage::

    python plants/make_examples.py [--seed N] [--out DIR]

Every file is an SR785 "SRmeasure" swept-sine export (``# SR785 Measurement`` header, latin-1,
dB/deg columns, numbers like ``+1.0000000e+001``) whose header says SYNTHETIC, names the
generating model of :mod:`nestdesign.models.lab` and the seed.  Same seed, same bytes.

Noise law (stated in each header).  Each point is ``h_meas = h * (1 + sigma * (a + i b))`` with
``a, b ~ N(0, 1)`` independent, i.e. a relative magnitude error and a phase error (rad) of
standard deviation ``sigma`` each, where ``sigma = sqrt((1 - g2) / (2 n g2))`` is Bendat &
Piersol's normalised random error of a frequency-response estimate from ``n`` averages at
coherence ``g2`` (``n`` = the header's Integration cycles).  The coherence follows from a
signal-to-noise ratio that scales with the response, as with a fixed sensor noise floor and a
constant excitation: ``g2 = r^2 / (1 + r^2)``, ``r = SNR0 * |h| / h_ref``.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from nestdesign import __version__
from nestdesign.models import lab as lm
from nestdesign.atomic import atomic_write_bytes
from nestdesign.io.sr785 import format_srmeasure

DEFAULT_SEED = 20261214
HERE = Path(__file__).resolve().parent
TIMESTAMP = "Dec 14 2026 - 00:00:00"  # fixed, so regeneration is byte-identical


@dataclass(frozen=True)
class Example:
    """One example file: its model, sweep and noise parameters."""

    name: str
    model: str  # how the header names the generating model
    h: Callable[[np.ndarray], np.ndarray]
    f_start_hz: float
    f_stop_hz: float
    points: int
    averages: int
    snr0: float
    h_ref: float


def _const(value: float) -> Callable[[np.ndarray], np.ndarray]:
    return lambda f: np.full(np.shape(f), complex(value))


def examples() -> list[Example]:
    """The example set (order fixes each file's random stream)."""
    out = []
    for ax in "hv":
        out.append(Example(f"dws_fsm_{ax}.txt", f"nestdesign.models.lab.dws_plant(axis='{ax}')",
                           lambda f, a=ax: lm.dws_plant(a, f), 1.0, 1e4, 200, 20, 1000.0, 1.0))
    for ax in "hv":
        out.append(Example(f"hexapod_{ax}.txt", f"nestdesign.models.lab.hexapod_plant(axis='{ax}')",
                           lambda f, a=ax: lm.hexapod_plant(a, f), 1e-3, 1.0, 100, 10, 100.0, 1.0))
    axes = "hv"
    m_ref = float(np.max(np.abs(lm.M_DWS)))
    for i in range(2):
        for j in range(2):
            out.append(Example(
                f"dws_coupling_{axes[i]}{axes[j]}.txt",
                f"nestdesign.models.lab.M_DWS[{i},{j}] * fsm_ass_closed_loop(axis='{axes[j]}')",
                lambda f, i=i, j=j: lm.M_DWS[i, j] * lm.fsm_ass_closed_loop(axes[j], f),
                1.0, 100.0, 50, 20, 300.0, m_ref))
    h_ref = float(np.max(np.abs(lm.M_FSM_FROM_HEX)))
    for i in range(2):
        for j in range(2):
            out.append(Example(
                f"fsm_from_hex_{axes[i]}{axes[j]}.txt",
                f"nestdesign.models.lab.M_FSM_FROM_HEX[{i},{j}] (flat)",
                _const(lm.M_FSM_FROM_HEX[i, j]), 1e-3, 0.3, 50, 10, 300.0, h_ref))
    return out


def sigma(h: np.ndarray, ex: Example) -> np.ndarray:
    """Per-point relative 1-sigma error of the noise law in the module docstring."""
    r = ex.snr0 * np.abs(h) / ex.h_ref
    g2 = r**2 / (1 + r**2)
    return np.sqrt((1 - g2) / (2 * ex.averages * g2))


def render(ex: Example, index: int, seed: int) -> bytes:
    """The file's bytes for ``ex`` (random stream ``(seed, index)``)."""
    rng = np.random.default_rng([seed, index])
    f = np.geomspace(ex.f_start_hz, ex.f_stop_hz, ex.points)
    h = ex.h(f)
    sg = sigma(h, ex)
    noisy = h * (1 + sg * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)))
    comments = [
        "SYNTHETIC measurement -- not instrument data; written by plants/make_examples.py "
        f"(nestdesign {__version__})",
        f"Model: {ex.model}; seed {seed}, stream {index}",
        "Noise: h*(1 + sigma*(a + i b)), a,b ~ N(0,1); sigma = sqrt((1-g2)/(2 n g2)) (Bendat & "
        f"Piersol), g2 = r^2/(1+r^2), r = SNR0*|h|/h_ref; SNR0 = {ex.snr0:g}, h_ref = {ex.h_ref:.6g}, "
        f"n = {ex.averages}",
    ]
    text = format_srmeasure(f, noisy, integration_cycles=ex.averages, timestamp=TIMESTAMP, comments=comments)
    return text.encode("latin-1")


def build(seed: int = DEFAULT_SEED) -> dict[str, bytes]:
    """All example files: name -> bytes."""
    return {ex.name: render(ex, k, seed) for k, ex in enumerate(examples())}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seed", type=int, default=DEFAULT_SEED, help=f"random seed (default {DEFAULT_SEED})")
    p.add_argument("--out", type=Path, default=HERE, help="output folder (default: plants/)")
    args = p.parse_args(argv)
    for name, data in build(args.seed).items():
        atomic_write_bytes(args.out / name, data)
        print(args.out / name)
    return 0


if __name__ == "__main__":
    sys.exit(main())
