"""|S| and |T| of one loop with its sensitivity goals.

Artists carry a ``gid``: ``"ugf"``, ``"s-bound-<i>"`` (one per ``s_bounds`` goal).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from nestdesign.report.plots.style import COLORS, LABEL_BOX, figure_axes, format_hz
from nestdesign.units import mag_to_db

__all__ = ["plot_sensitivity"]



def _goal_limit(loop, name: str) -> Any:
    for g in loop.goals:
        if g.goal == name:
            return g
    return None


def plot_sensitivity(loop, *, goals=None, ax=None, title: str | None = None):
    """|S| and |T| of one loop with their goals.

    Parameters
    ----------
    loop : nestdesign.analysis.LoopAnalysis
        The loop.
    goals : nestdesign.spec.Goals, optional
        The loop's goals from the spec; needed to place ``s_bounds`` at their frequencies.
        Without it, only the peak and modulus-margin limits (known from the goal checks) are drawn.
    ax : Axes, optional
        Axes to draw into.
    title : str, optional
        Title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = figure_axes(ax, figsize=(6.8, 5.6))
    f = np.asarray(loop.f_hz)
    L = np.asarray(loop.L)
    S = 1.0 / (1.0 + L)
    T = L / (1.0 + L)
    m = loop.margins
    ax.semilogx(f, mag_to_db(S), color=COLORS["S"], lw=1.4, label="|S| = |1/(1+L)|")
    ax.semilogx(f, mag_to_db(T), color=COLORS["T"], lw=1.2, label="|T| = |L/(1+L)|")
    if loop.raw_L is not None and loop.view != "raw":
        Lr = np.asarray(loop.raw_L)
        ax.semilogx(
            loop.raw_f_hz,
            mag_to_db(1.0 / (1.0 + Lr)),
            ".",
            ms=3,
            color=COLORS["raw"],
            alpha=0.45,
            zorder=1,
            label="|S| on raw data",
        )
    ax.plot([m.s_peak_hz], [m.s_peak_db], "v", color=COLORS["S"], ms=6)
    ax.annotate(
        f"max|S| {m.s_peak_db:.2f} dB @ {format_hz(m.s_peak_hz)}",
        xy=(m.s_peak_hz, m.s_peak_db),
        xytext=(6, 6),
        textcoords="offset points",
        fontsize=8.5,
        color=COLORS["S"],
        bbox=LABEL_BOX,
        zorder=5,
    )
    limits: list[tuple[str, float, bool]] = []
    g_mm = _goal_limit(loop, "modulus_margin_min")
    if g_mm is not None:
        limits.append((f"modulus margin ≥ {g_mm.limit:g}", -20 * math.log10(g_mm.limit), g_mm.met))
    g_sp = _goal_limit(loop, "s_peak_max_db")
    if g_sp is not None:
        limits.append((f"max|S| ≤ {g_sp.limit:g} dB", float(g_sp.limit), g_sp.met))
    for label, level, met in limits:
        ax.axhline(
            level, color=COLORS["goal"] if met else COLORS["violated"], ls="--", lw=1.0, label=label
        )
    if goals is not None:
        for i, b in enumerate(goals.s_bounds):
            chk = _goal_limit(loop, f"s_bounds[{i}]")
            met = True if chk is None else chk.met
            color = COLORS["goal"] if met else COLORS["violated"]
            fn = b.function
            lab = f"|{fn}| ≤ {b.max_db:g} dB" + (
                "" if chk is None else f" ({'met' if met else 'VIOLATED'})"
            )
            if b.f_hz is not None:
                ax.plot(
                    [b.f_hz],
                    [b.max_db],
                    marker="v",
                    ls="none",
                    color=color,
                    ms=9,
                    mec="k",
                    mew=0.5,
                    gid=f"s-bound-{i}",
                    label=lab + f" at {format_hz(b.f_hz)}",
                )
            else:
                ax.plot(
                    list(b.band_hz),
                    [b.max_db, b.max_db],
                    color=color,
                    lw=3.0,
                    gid=f"s-bound-{i}",
                    solid_capstyle="butt",
                    label=lab + f" on {format_hz(b.band_hz[0])}-{format_hz(b.band_hz[1])}",
                )
    if m.ugf_hz is not None:
        ax.axvline(m.ugf_hz, color="0.25", lw=0.8, ls="--", gid="ugf")
    db = mag_to_db(S)
    finite = db[np.isfinite(db)]
    lo = max(float(np.min(finite)) if finite.size else -100.0, -140.0)
    if goals is not None and goals.s_bounds:
        lo = min(lo, min(b.max_db for b in goals.s_bounds) - 10)
    ax.set_ylim(lo - 5, max(float(np.nanmax(mag_to_db(T))), m.s_peak_db, 0.0) + 10)
    ax.set_xlim(f[0], f[-1])
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("magnitude [dB]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(title or f"{loop.name}: sensitivity S and complementary sensitivity T")
    fig.tight_layout()
    return fig
