"""Write the reader test fixtures in this folder (each SR785 layout and its quirks, plus others).

Every fixture samples one analytic model, :func:`model`, so tests compare what the readers return
against exact values.  Run ``python tests/data/make_fixtures.py`` to regenerate; the files are
committed.  These are hand-made imitations of the layouts, not copies of real exports.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from nestdesign.io.sr785 import format_sr785_number as num

HERE = Path(__file__).resolve().parent
F_START, F_STOP, N = 10.0, 1000.0, 21


def grid(n: int = N) -> np.ndarray:
    """The log sweep of the fixtures (``n`` points from 10 Hz to 1 kHz)."""
    return np.geomspace(F_START, F_STOP, n)


def model(f_hz) -> np.ndarray:
    """10 / (1 + s/(2 pi 100)) * exp(-s 1 ms): a lag with a delay (phase wraps in band)."""
    s = 2j * np.pi * np.asarray(f_hz, dtype=float)
    return 10.0 / (1.0 + s / (2 * np.pi * 100.0)) * np.exp(-s * 1e-3)


def _srmeasure(views, units, cols, extra_header=(), group='"Swept Sine" "Swept Sine"',
               meas='"Frequency Response" "Frequency Response"', rows=None, n=N) -> bytes:
    head = [
        "# SR785 Measurement - Timestamp: Mar 02 2026 - 10:11:12",
        "#---------- Measurement Setup ------------",
        f"# Start frequency (Hz) = {F_START:.6f}",
        f"# Stop frequency (Hz) = {F_STOP:.6f}",
        f"# Number of frequency points = {n}",
        "# Excitation amplitude (mV) = 10.000000",
        "# Settling cycles = 15",
        "# Integration cycles = 12",
        "#---------- Measurement Parameters ----------",
        f"# Measurement Group:  {group}",
        f"# Measurements:  {meas}",
        f"# View:  {views}",
        f"# Unit:  {units}",
        "#---------- Input Parameters ----------",
        "# Input Source: Analog",
        "# Input Range: -36.0dBVpk, -40.0dBVpk",
        *extra_header,
        "# Source On: 1",
        "",
        "# Source Amplitude: 1.0mV",
        "#---------- Measurement Data ----------",
        f"# [Freq(Hz) Display 0({cols[0]}) Display 1({cols[1]}) ]",
    ]
    body = rows if rows is not None else []
    text = "\n".join(head + body) + "\n"
    return text.encode("latin-1")


def _rows(f, a, b, sep="    "):
    return [f"{num(x)}{sep}{num(y)}{sep}{num(z)}" for x, y, z in zip(f, a, b)]


def build() -> dict[str, bytes]:
    """All fixture files: name -> bytes."""
    f = grid()
    h = model(f)
    db, deg = 20 * np.log10(np.abs(h)), np.rad2deg(np.angle(h))
    out: dict[str, bytes] = {}
    # SRmeasure dB/deg, 0xFB in the header, plus the N+1 wrap row (one log step past stop).
    step = f[-1] * (f[1] / f[0])
    wrap = _rows(np.r_[f, step], np.r_[db, db[0]], np.r_[deg, deg[0]])
    out["srm_dbdeg.txt"] = _srmeasure(
        '"Log Magnitude" "Phase"', '"dB" "deg"', ("dB", "deg"),
        extra_header=["# Input Noise: 10 nV/\xfbHz"], rows=wrap,
    )
    # linear magnitude + phase in radians
    out["srm_linmag_rad.txt"] = _srmeasure(
        '"Linear Magnitude" "Phase"', '"V/V" "rad"', ("V/V", "rad"),
        rows=_rows(f, np.abs(h), np.angle(h)),
    )
    # real / imaginary
    out["srm_reim.txt"] = _srmeasure(
        '"Real Part" "Imaginary Part"', '"V/V" "V/V"', ("V/V", "V/V"), rows=_rows(f, h.real, h.imag)
    )
    # unwrapped phase (deg), displays swapped: phase first
    out["srm_unwrapped.txt"] = _srmeasure(
        '"Unwrapped Phase" "Log Magnitude"', '"deg" "dB"', ("deg", "dB"),
        rows=_rows(f, np.rad2deg(np.unwrap(np.angle(h))), db),
    )
    # stacked displays (shared axis) after "# Channel 2 Data"
    stacked = [f"{num(a)}    {num(b)}" for a, b in zip(f, db)] + ["# Channel 2 Data"]
    stacked += [f"{num(a)}    {num(b)}" for a, b in zip(f, deg)]
    out["srm_stacked.txt"] = _srmeasure('"Log Magnitude" "Phase"', '"dB" "deg"', ("dB", "deg"), rows=stacked)
    # FFT group spectrum: must be refused
    lin = np.linspace(0, 800, 9)
    out["srm_fft.txt"] = _srmeasure(
        '"Log Magnitude" "Log Magnitude"', '"Vrms/\xfbHz" "Vrms/\xfbHz"', ("Vrms/\xfbHz", "Vrms/\xfbHz"),
        group='"FFT" "FFT"', meas='"Power Spectrum 1" "Power Spectrum 2"',
        rows=_rows(lin, np.full(9, -120.0), np.full(9, -121.0)),
    )
    # TFSR785 3 columns with the wrap row, one-space separated, .par without start/stop lines
    par3 = "\n".join([
        "Title: tf3", "Memo: ", "#SR785 parameter file",
        "#This file contains measurement parameters for the data saved in tf3.dat",
        "##################### Measurement Parameters #############################",
        'Measurement Group:  "Swept Sine" "Swept Sine"',
        'Measurements:  "Frequency Response" "Frequency Response"',
        'View:  "Log Magnitude" "Phase"', 'Unit:  "dB" "deg"', "",
        "##################### Source Parameters #############################",
        "Source Type: Sine", "Source Amplitude: 30.0mVpk", "",
    ])
    out["tf3.par"] = par3.encode("latin-1")
    out["tf3.dat"] = ("\n".join(_rows(np.r_[f, step], np.r_[db, db[0]], np.r_[deg, deg[0]], sep=" ")) + "\n").encode()
    # TFSR785 5 columns: Column format wins over stale NV/Linear-Magnitude display lines
    nv1 = np.linspace(0.999, 0.990, N)
    nv2 = np.linspace(0.998, 0.980, N)
    par5 = "\n".join([
        "#SR785 Transfer function measurement",
        "#Column format = [Freq  Mag(dB) Phase(deg) NormVar1  NormVar2]",
        "Title: tf5", "Memo: ", "#---------- Measurement Setup ------------",
        "Start frequency = 10Hz", "Stop frequency = 1kHz", f"Number of frequency points = {N}",
        "Excitation amplitude = 1mV", "Settling cycles = 10", "Integration cycles = 20", "",
        "#SR785 parameter file",
        "##################### Measurement Parameters #############################",
        'Measurement Group:  "Swept Sine" "Swept Sine"',
        'Measurements:  "Normalized Variance 1" "Normalized Variance 2"',
        'View:  "Linear Magnitude" "Linear Magnitude"', 'Unit:  " " " "', "",
        "Input Range: -50.0dBVpk, -32.0dBVpk (\xfb)", "",
    ])
    out["tf5.par"] = par5.encode("latin-1")
    out["tf5.dat"] = ("\n".join(
        f"{num(a)} {num(b)} {num(c)} {num(d)} {num(e)}" for a, b, c, d, e in zip(f, db, deg, nv1, nv2)
    ) + "\n").encode()
    # TFSR785 unfinished sweep: 5 sentinel rows, a held run of 4, then data, then a sentinel wrap row
    n_s, n_h = 5, 4
    dbs, degs = db.copy(), deg.copy()
    dbs[:n_s], degs[:n_s] = -2.5252232e7, 0.0
    dbs[n_s:n_s + n_h], degs[n_s:n_s + n_h] = db[n_s], deg[n_s]
    out["tfsent.par"] = par3.replace("tf3", "tfsent").encode("latin-1")
    out["tfsent.dat"] = ("\n".join(_rows(np.r_[f, step], np.r_[dbs, dbs[0]], np.r_[degs, degs[0]], sep=" ")) + "\n").encode()
    # Agilent 4395A pair: must be refused by name
    out["ag.par"] = (
        "Agilent 4395A parameter file\nData format: Freq, Real Part(), Imaginary Part()\n"
        "Measurement type: Network Analyzer\n"
    ).encode()
    out["ag.dat"] = ("\n".join(f"{num(a)} {num(b)} {num(c)}" for a, b, c in zip(f, h.real, h.imag)) + "\n").encode()
    # generic: comma with coherence and averages; tab with dB/deg; whitespace with rad; tagged
    coh = np.linspace(0.99, 0.9, N)
    out["gen_reim.csv"] = ("# averages: 12\n# name: lag\n# operator: test\nfreq_hz,re,im,coherence\n" + "\n".join(
        f"{a:.17g},{b:.17g},{c:.17g},{d:.17g}" for a, b, c, d in zip(f, h.real, h.imag, coh)) + "\n").encode()
    out["gen_dbdeg.tsv"] = ("Frequency\tmag_db\tphase_deg\textra\n" + "\n".join(
        f"{a:.17g}\t{b:.17g}\t{c:.17g}\t0" for a, b, c in zip(f, db, deg)) + "\n").encode()
    out["gen_rad.txt"] = ("# averages: 3\nfreq   mag   phase_rad\n" + "\n".join(
        f"{a:.17g}   {b:.17g}   {c:.17g}" for a, b, c in zip(f[::-1], np.abs(h)[::-1], np.angle(h)[::-1])) + "\n").encode()
    out["gen_tagged.csv"] = ("freq_hz,re:a,im:a,re:b,im:b\n" + "\n".join(
        f"{a:.17g},{b.real:.17g},{b.imag:.17g},{2 * b.real:.17g},{2 * b.imag:.17g}" for a, b in zip(f, h)) + "\n").encode()
    return out


def main() -> None:
    for name, data in build().items():
        (HERE / name).write_bytes(data)


if __name__ == "__main__":
    main()
