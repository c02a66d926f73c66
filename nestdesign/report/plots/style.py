"""What every figure shares: colours, PNG settings, frequency labels, axes creation, phase handling.

The library never selects a matplotlib backend; the CLI does (Agg).  Frequencies are in Hz on
every axis.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from nestdesign.units import rad_to_deg, unwrap_rad

__all__ = [
    "COLORS",
    "DPI",
    "LABEL_BOX",
    "PNG_COLORS",
    "align_phase",
    "figure_axes",
    "format_hz",
    "phase_deg",
    "view_label",
]

#: line colours used consistently across figures
COLORS = {
    "model": "#1f4e9c",
    "continuous": "#e07b00",
    "raw": "#555555",
    "S": "#1f4e9c",
    "T": "#b2182b",
    "goal": "#2ca02c",
    "violated": "#d62728",
    "mask": "#d62728",
    "total": "#000000",
}

#: background box behind annotation text
LABEL_BOX = {"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8}

#: default resolution of written PNG files
DPI = 110
#: palette size of written PNG files (see :func:`nestdesign.report.plots.png.png_bytes`)
PNG_COLORS = 192


def format_hz(f: float | None, digits: int = 4) -> str:
    """Frequency with an engineering prefix: ``67.0 mHz``, ``112.9 Hz``, ``1.6 kHz``.

    Parameters
    ----------
    f : float or None
        Frequency in Hz; None gives ``-``, a non-finite value its ``str``.
    digits : int
        Significant digits.

    Returns
    -------
    str
    """
    if f is None or (isinstance(f, float) and not math.isfinite(f)):
        return "-" if f is None else str(f)
    a = abs(f)
    for scale, prefix in ((1e6, "M"), (1e3, "k"), (1.0, ""), (1e-3, "m"), (1e-6, "µ")):
        if a >= scale or scale == 1e-6:
            return f"{f / scale:.{digits}g} {prefix}Hz"
    return f"{f:.{digits}g} Hz"  # pragma: no cover


def figure_axes(ax: Any = None, nrows: int = 1, ncols: int = 1, **subplots_kw: Any):
    """The figure and axes to draw into: ``ax`` as given, or a new figure's axes.

    Parameters
    ----------
    ax : Axes or sequence of Axes, optional
        Axes to draw into; a new figure with ``nrows x ncols`` axes is made when omitted.
    nrows, ncols : int
        Shape of the new figure's axes grid.
    **subplots_kw
        Passed to :func:`matplotlib.pyplot.subplots` (``figsize``, ``sharex``, ``squeeze``, ...)
        when a figure is made; unknown keywords raise there.

    Returns
    -------
    (Figure, Axes or array of Axes)
        ``ax`` is returned unchanged when given; its figure is that of its first element.
    """
    if ax is None:
        import matplotlib.pyplot as plt  # deferred: matplotlib loads only when a figure is drawn

        return plt.subplots(nrows, ncols, **subplots_kw)
    first = ax[0] if isinstance(ax, (list, tuple, np.ndarray)) else ax
    return first.figure, ax


def phase_deg(h: NDArray) -> NDArray:
    """Unwrapped phase in degrees, starting within (-360, 0] at the lowest frequency.

    Parameters
    ----------
    h : ndarray of complex, shape (n,)
        Response on an increasing frequency grid.

    Returns
    -------
    ndarray, shape (n,)
    """
    ph = rad_to_deg(unwrap_rad(np.angle(h)))
    return ph - 360.0 * math.ceil(ph[0] / 360.0)


def align_phase(ph: NDArray, f: NDArray, ref_ph: NDArray, ref_f: NDArray) -> NDArray:
    """Shift ``ph`` by the multiple of 360 that best matches ``ref_ph`` where the grids overlap.

    Parameters
    ----------
    ph : ndarray, shape (n,)
        Phase in degrees on ``f``.
    f : ndarray, shape (n,)
        Its frequency grid in Hz (increasing).
    ref_ph : ndarray, shape (m,)
        Reference phase in degrees on ``ref_f``.
    ref_f : ndarray, shape (m,)
        The reference grid in Hz (increasing).

    Returns
    -------
    ndarray, shape (n,)
        ``ph`` minus the median offset rounded to whole turns (unchanged without overlap).
    """
    lo, hi = max(f[0], ref_f[0]), min(f[-1], ref_f[-1])
    sel = (f >= lo) & (f <= hi)
    if not np.any(sel):
        return ph
    ref = np.interp(np.log(f[sel]), np.log(ref_f), ref_ph)
    return ph - 360.0 * round(float(np.median(ph[sel] - ref)) / 360.0)


def view_label(loop: Any) -> str:
    """How a loop's designated view is named in titles (``sampled at 19.5312 kHz``, ``raw``, ...).

    Parameters
    ----------
    loop : nestdesign.analysis.LoopAnalysis
        The loop.

    Returns
    -------
    str
    """
    if loop.view == "sampled":
        return f"sampled at {format_hz(loop.fs_hz, 6)}"
    return loop.view
