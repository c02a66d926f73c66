"""Writing SRmeasure-style text files (examples, fixtures); split from :mod:`nestdesign.io.sr785`."""

from __future__ import annotations

from typing import Sequence

import numpy as np

__all__ = ["format_sr785_number", "format_srmeasure"]


# ---------------------------------------------------------------------------------- writer
def format_sr785_number(x: float) -> str:
    """Format like the instrument: sign, 8 significant digits, signed 3-digit exponent.

    >>> format_sr785_number(10.0)
    '+1.0000000e+001'
    """
    mant, exp = f"{float(x):+.7e}".split("e")
    e = int(exp)
    return f"{mant}e{'-' if e < 0 else '+'}{abs(e):03d}"


def format_srmeasure(
    f_hz: Sequence[float],
    h: Sequence[complex],
    *,
    integration_cycles: int = 10,
    settling_cycles: int = 15,
    excitation_mv: float = 10.0,
    timestamp: str = "Jan 01 2026 - 00:00:00",
    comments: Sequence[str] = (),
) -> str:
    """Text of an SRmeasure-style file (log sweep, dB + deg displays) for ``h`` on ``f_hz``.

    ``comments`` are extra ``#`` lines placed after the first header line (e.g. a SYNTHETIC
    notice).  Encode the result as latin-1 (the unit line uses the instrument's 0xFB for the
    square-root sign where one appears).
    """
    f = np.asarray(f_hz, dtype=float)
    hh = np.asarray(h, dtype=complex)
    db = 20.0 * np.log10(np.abs(hh))
    deg = np.rad2deg(np.angle(hh))
    lines = [f"# SR785 Measurement - Timestamp: {timestamp}"]
    lines += [f"# {c}" for c in comments]
    lines += [
        "#---------- Measurement Setup ------------",
        f"# Start frequency (Hz) = {f[0]:.6f}",
        f"# Stop frequency (Hz) = {f[-1]:.6f}",
        f"# Number of frequency points = {f.size}",
        f"# Excitation amplitude (mV) = {excitation_mv:.6f}",
        f"# Settling cycles = {settling_cycles}",
        f"# Integration cycles = {integration_cycles}",
        "#---------- Measurement Parameters ----------",
        '# Measurement Group:  "Swept Sine" "Swept Sine"',
        '# Measurements:  "Frequency Response" "Frequency Response"',
        '# View:  "Log Magnitude" "Phase"',
        '# Unit:  "dB" "deg"',
        "#---------- Input Parameters ----------",
        "# Input Source: Analog",
        "# Input Mode: Single ended, Single ended",
        "# Input Grounding: Float, Float",
        "# Input Coupling: DC, DC",
        "# Input Range: -30.0dBVpk, -30.0dBVpk",
        "# Auto Range: On, On",
        "# Auto Range Mode: Up Only, Up Only",
        "# Anti-Aliasing Filter: On, On",
        "# Auto Offset Monitor: On",
        "#---------- Source Parameters ----------",
        "# Source Type: Sine",
        "# Source On: 1",
        "",
        f"# Source Amplitude: {excitation_mv:.1f}mV",
        "#---------- Measurement Data ----------",
        "# [Freq(Hz) Display 0(dB) Display 1(deg) ]",
    ]
    lines += [
        f"{format_sr785_number(a)}    {format_sr785_number(b)}    {format_sr785_number(c)}"
        for a, b, c in zip(f, db, deg, strict=True)
    ]
    return "\n".join(lines) + "\n"
