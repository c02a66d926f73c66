"""Nyquist figure of one loop around -1 with the modulus-margin circle.

Artists carry a ``gid``: ``"modulus-circle"``, ``"critical-point"``.
"""

from __future__ import annotations

import math

import numpy as np

from nestdesign.report.plots.style import COLORS, figure_axes, format_hz, view_label

__all__ = ["plot_nyquist"]



def plot_nyquist(loop, *, ax=None, title: str | None = None, radius: float = 2.5):
    """Nyquist plot of one loop around -1 with the modulus-margin circle.

    Parameters
    ----------
    loop : nestdesign.analysis.LoopAnalysis
        The loop.
    ax : Axes, optional
        Axes to draw into.
    title : str, optional
        Title (default: loop name).
    radius : float
        Half-width of the view around -1 (the curve is clipped, not rescaled).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = figure_axes(ax, figsize=(6.4, 6.0))
    m = loop.margins
    L = np.asarray(loop.L)
    f = np.asarray(loop.f_hz)
    ax.plot(L.real, L.imag, color=COLORS["model"], lw=1.4, label=f"L, 0 to {format_hz(f[-1])}")
    ax.plot(L.real, -L.imag, color=COLORS["model"], lw=0.8, ls=":", label="L, negative frequencies")
    if loop.raw_L is not None and loop.view != "raw":
        Lr = np.asarray(loop.raw_L)
        ax.plot(
            Lr.real,
            Lr.imag,
            ".",
            ms=3,
            color=COLORS["raw"],
            alpha=0.45,
            zorder=1,
            label="raw measured data",
        )
    # direction arrow at the modulus-margin frequency (where the eye looks)
    t = np.linspace(0, 2 * np.pi, 361)
    ax.plot(np.cos(t), np.sin(t), color="0.6", lw=0.7, ls="--", label="unit circle")
    mm = m.modulus_margin
    ax.plot(
        -1 + mm * np.cos(t),
        mm * np.sin(t),
        color=COLORS["T"],
        lw=1.2,
        gid="modulus-circle",
        label=f"modulus margin {mm:.3g}",
    )
    ax.plot([-1], [0], "+", color="k", ms=12, mew=1.6, gid="critical-point")
    if (
        m.modulus_margin_hz is not None
        and math.isfinite(m.modulus_margin_hz)
        and f[0] <= m.modulus_margin_hz <= f[-1]
    ):
        lf = np.log(f)
        x = np.log(m.modulus_margin_hz)
        p = complex(np.interp(x, lf, L.real), np.interp(x, lf, L.imag))
        ax.plot([-1, p.real], [0, p.imag], color=COLORS["T"], lw=0.9)
        ax.plot([p.real], [p.imag], "o", color=COLORS["T"], ms=4)
        ax.annotate(
            f"closest to -1\n@ {format_hz(m.modulus_margin_hz)}",
            xy=(p.real, p.imag),
            xytext=(8, -14),
            textcoords="offset points",
            fontsize=8.5,
            color=COLORS["T"],
        )
    # an arrow showing increasing frequency, at the UGF
    if m.ugf_hz is not None and f[0] < m.ugf_hz < f[-1]:
        k = int(np.searchsorted(f, m.ugf_hz))
        k = min(max(k, 1), len(f) - 1)
        ax.annotate(
            "",
            xy=(L[k].real, L[k].imag),
            xytext=(L[k - 1].real, L[k - 1].imag),
            arrowprops={
                "arrowstyle": "-|>",
                "color": COLORS["model"],
                "lw": 1.2,
                "mutation_scale": 14,
            },
        )
    ax.set_xlim(-1 - radius, -1 + radius)
    ax.set_ylim(-radius, radius)
    ax.set_aspect("equal")
    ax.axhline(0, color="k", lw=0.5)
    ax.axvline(0, color="k", lw=0.5)
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("Re L")
    ax.set_ylabel("Im L")
    enc = "" if m.encirclements is None else f", {m.encirclements} encirclement(s) of -1"
    ax.set_title(title or f"{loop.name}: Nyquist ({view_label(loop)}{enc})")
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    return fig
