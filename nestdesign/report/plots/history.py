"""Tuning-history figure: the objective of every local solve, and per iteration when recorded.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from nestdesign.report.plots.style import COLORS, figure_axes

__all__ = ["plot_tuning_history"]



def _history_records(history: Any) -> list[dict[str, Any]]:
    """Normalise a tuning history to dicts with x (solve index), objective, trace, met and label.

    Accepts the tuner's ``StartRecord`` entries (``group``, ``start``, ``stage``, ``objective``,
    ``verified``) and plain dicts with ``start``/``objective``/``met`` or ``status``/``trace``.
    """
    out = []
    for i, rec in enumerate(history or []):
        d = rec if isinstance(rec, Mapping) else getattr(rec, "__dict__", {})
        trace = d.get("trace") or d.get("objective_trace")
        met = d.get("met", d.get("verified"))
        if met is None and "status" in d:
            met = d["status"] == "met"
        label = " ".join(str(d[k]) for k in ("group", "stage") if d.get(k) not in (None, ""))
        x = d.get("start", i) if not label else i
        out.append(
            {
                "x": x,
                "start": d.get("start", i),
                "objective": d.get("objective"),
                "trace": trace,
                "met": met,
                "label": label,
                "group": str(d.get("group") or ""),
            }
        )
    return out


def plot_tuning_history(
    history: Iterable, *, axes: Sequence | None = None, title: str | None = None
):
    """Tuning history: final objective per start (met / not met) and, when recorded, objective vs iteration.

    Parameters
    ----------
    history : iterable of dict or objects
        One record per local solve with ``objective`` (float), optionally ``start`` (index), ``met`` /
        ``verified`` (bool) or ``status``, ``group`` / ``stage`` (the tuner's ``StartRecord``) and
        ``trace`` (objective per iteration).
    axes : sequence of Axes, optional
        One or two axes (per start; per iteration).
    title : str, optional
        Title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    recs = _history_records(history)
    traces = [r for r in recs if r["trace"] is not None and len(r["trace"])]
    n = 2 if traces else 1
    if axes is None:
        axes = list(figure_axes(None, 1, n, figsize=(5.5 * n, 4.0), squeeze=False)[1][0])
    fig = axes[0].figure
    ax = axes[0]
    pts = [r for r in recs if r["objective"] is not None]
    ys = [float(r["objective"]) for r in pts]
    groups = list(dict.fromkeys(r["group"] for r in pts))
    markers = "osD^v<>"
    best_x, best_y = [], []
    for gi, g in enumerate(groups):
        sel = [r for r in pts if r["group"] == g]
        cols = [
            COLORS["goal"]
            if r["met"]
            else (COLORS["violated"] if r["met"] is False else COLORS["model"])
            for r in sel
        ]
        ax.scatter(
            [r["x"] for r in sel],
            [float(r["objective"]) for r in sel],
            c=cols,
            s=30,
            zorder=3,
            marker=markers[gi % len(markers)],
            label=f"group {g}" if g else None,
        )
        # the design kept: the best verified solve of the group (else the best solve)
        pool = [r for r in sel if r["met"]] or sel
        b = min(pool, key=lambda r: float(r["objective"]))
        best_x.append(b["x"])
        best_y.append(float(b["objective"]))
    if pts:
        ax.scatter(
            best_x,
            best_y,
            s=150,
            facecolors="none",
            edgecolors="k",
            zorder=4,
            label="best verified" if any(r["met"] for r in pts) else "best",
        )
        ax.legend(fontsize=8)
    from matplotlib.ticker import MaxNLocator  # deferred: matplotlib loads only when drawing

    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.ticklabel_format(axis="y", useOffset=False)
    if ys and max(ys) - min(ys) <= 1e-9 * max(1.0, abs(max(ys))):
        pad = 0.05 * max(abs(ys[0]), 1e-12)
        ax.set_ylim(ys[0] - pad, ys[0] + pad)  # every start reached the same optimum
    grouped = any(r["label"] for r in recs)
    ax.set_xlabel("local solve (in run order)" if grouped else "start")
    ax.set_ylabel("objective (as minimised by the solver)")
    ax.grid(True, alpha=0.3)
    ax.set_title(
        title
        or "tuning: objective per local solve\n(green: verified met, red: not met, blue: not checked)",
        fontsize=10,
    )
    if traces and len(axes) > 1:
        for r in traces:
            axes[1].plot(
                np.arange(len(r["trace"])), r["trace"], lw=1.0, label=f"start {r['start']}"
            )
        axes[1].set_xlabel("iteration")
        axes[1].set_ylabel("objective")
        axes[1].grid(True, alpha=0.3)
        axes[1].set_title("objective vs iteration")
        if len(traces) <= 10:
            axes[1].legend(fontsize=7)
    fig.tight_layout()
    return fig
