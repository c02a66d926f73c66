"""Pointing-error ASD budget figures: one axis, and nested beside FSM-only.

Artists carry a ``gid``: ``"total"``, ``"mask"``, ``"worst-margin"``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from nestdesign.report.plots.style import COLORS, figure_axes, format_hz

__all__ = ["plot_pointing_budget", "plot_pointing_comparison"]



def _budget_ylim(budget) -> tuple[float, float]:
    """ASD limits: mask and total fully visible, contributions down to 1e-3 of the total's minimum."""
    hi = max(float(np.max(budget.total)), float(np.max(budget.mask)))
    tot = np.asarray(budget.total)
    floor = (float(np.min(tot[tot > 0])) if np.any(tot > 0) else hi * 1e-6) * 1e-3
    curves = [np.asarray(c) for c in budget.contributions.values()] + [tot]
    lo = min(float(np.min(c[c > 0])) for c in curves if np.any(c > 0)) if curves else floor
    return max(lo, floor) / 2.0, hi * 3.0


def plot_pointing_budget(budget, *, ax=None, title: str | None = None):
    """Pointing-error ASD budget of one axis: each contribution, the total and the mask.

    Parameters
    ----------
    budget : nestdesign.analysis.PointingBudget
        The budget.
    ax : Axes, optional
        Axes to draw into.
    title : str, optional
        Title (default: the axis name).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = figure_axes(ax, figsize=(8.0, 5.0))
    f = np.asarray(budget.f_hz)
    rms = (
        ""
        if budget.rms_rad is None
        else (
            f", rms {budget.rms_rad:.3g} rad on {format_hz(budget.rms_band_hz[0])}-{format_hz(budget.rms_band_hz[1])}"
        )
    )
    # the total underneath, half transparent, so a dominant contribution stays visible on top of it
    ax.loglog(
        f,
        budget.total,
        color=COLORS["total"],
        lw=3.0,
        alpha=0.45,
        zorder=2,
        gid="total",
        label="total" + rms,
    )
    for name, asd in budget.contributions.items():
        if np.any(np.asarray(asd) > 0):
            ax.loglog(f, asd, lw=1.2, zorder=3, label=name)
        else:
            ax.plot([], [], lw=1.2, label=f"{name} (zero: its path is open)")
    sel = (f >= budget.band_hz[0]) & (f <= budget.band_hz[1])
    ax.loglog(
        f[sel],
        np.asarray(budget.mask)[sel],
        color=COLORS["mask"],
        ls="--",
        lw=1.6,
        gid="mask",
        label="mask level × NSF(f)",
    )
    ax.axvspan(f[0], budget.band_hz[0], color="0.9", zorder=0)
    if budget.band_hz[1] < f[-1]:
        ax.axvspan(budget.band_hz[1], f[-1], color="0.9", zorder=0)
    wf = budget.worst_margin_hz
    wt = float(np.exp(np.interp(np.log(wf), np.log(f), np.log(np.maximum(budget.total, 1e-300)))))
    ok = budget.worst_margin_db >= 0
    ax.plot(
        [wf],
        [wt],
        "o",
        color=COLORS["goal"] if ok else COLORS["violated"],
        ms=6,
        gid="worst-margin",
    )
    ax.annotate(
        f"worst margin {budget.worst_margin_db:+.1f} dB\n@ {format_hz(wf)}",
        xy=(wf, wt),
        xytext=(8, -22),
        textcoords="offset points",
        fontsize=8.5,
        color=COLORS["goal"] if ok else COLORS["violated"],
    )
    ax.set_xlim(f[0], f[-1])
    ax.set_ylim(*_budget_ylim(budget))
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("pointing error ASD [rad/√Hz]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    ax.set_title(title or f"axis {budget.axis}: pointing-error budget")
    fig.tight_layout()
    return fig


def plot_pointing_comparison(nested, fsm_only=None, *, axes: Sequence | None = None):
    """The nested budget and the FSM-only budget (AOCS open) side by side on a shared ASD axis.

    Parameters
    ----------
    nested : nestdesign.analysis.PointingBudget
        Budget of the nested design.
    fsm_only : nestdesign.analysis.PointingBudget, optional
        Budget with the outer (AOCS) loop open; when omitted only the nested budget is drawn.
    axes : (Axes, Axes) or (Axes,), optional
        Axes to draw into.

    Returns
    -------
    matplotlib.figure.Figure
    """
    n = 1 if fsm_only is None else 2
    if axes is None:
        axes = list(figure_axes(None, 1, n, sharey=True, figsize=(7.5 * n, 5.0), squeeze=False)[1][0])
    fig = axes[0].figure
    plot_pointing_budget(nested, ax=axes[0], title=f"axis {nested.axis}: nested design")
    if fsm_only is not None:
        plot_pointing_budget(
            fsm_only, ax=axes[1], title=f"axis {fsm_only.axis}: FSM only (AOCS open)"
        )
        axes[1].set_ylabel("")
        lims = [_budget_ylim(b) for b in (nested, fsm_only)]
        axes[0].set_ylim(min(x[0] for x in lims), max(x[1] for x in lims))
    fig.tight_layout()
    return fig
