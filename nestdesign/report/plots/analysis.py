"""Figures from analysis and tuning results: Bode, Nyquist, S/T, pointing budget, tuning history.

Every function takes result objects (and optionally the axes to draw into) and returns the
:class:`matplotlib.figure.Figure`.  The library never selects a matplotlib backend; the CLI does
(Agg).  Frequencies are in Hz on every axis.

Artists that tests (and users post-processing a figure) may want to find carry a ``gid``:
``"ugf"`` (vertical line at the designated UGF), ``"ugf-label"``, ``"pm-arrow"``, ``"gm-arrow"``,
``"margins-box"``, ``"modulus-circle"``, ``"critical-point"``, ``"mask"``, ``"total"``,
``"worst-margin"``, ``"s-bound-<i>"``.

The per-plant data-vs-fit figure lives in :mod:`nestdesign.plot_fit`.
"""

from __future__ import annotations

import io
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from nestdesign.atomic import atomic_write_bytes
from nestdesign.units import mag_to_db, rad_to_deg, unwrap_rad

__all__ = [
    "format_hz",
    "loop_figures",
    "plot_bode",
    "plot_nyquist",
    "plot_pointing_budget",
    "plot_pointing_comparison",
    "plot_sensitivity",
    "plot_tuning_history",
    "png_bytes",
    "save_figure",
    "write_analysis_figures",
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

_LABEL_BOX = {"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8}

#: default resolution of written PNG files
DPI = 110
#: palette size of written PNG files (see :func:`png_bytes`)
PNG_COLORS = 192


def format_hz(f: float | None, digits: int = 4) -> str:
    """Frequency with an engineering prefix: ``67.0 mHz``, ``112.9 Hz``, ``1.6 kHz`` (``-`` for None)."""
    if f is None or (isinstance(f, float) and not math.isfinite(f)):
        return "-" if f is None else str(f)
    a = abs(f)
    for scale, prefix in ((1e6, "M"), (1e3, "k"), (1.0, ""), (1e-3, "m"), (1e-6, "µ")):
        if a >= scale or scale == 1e-6:
            return f"{f / scale:.{digits}g} {prefix}Hz"
    return f"{f:.{digits}g} Hz"  # pragma: no cover


def _subplots(nrows: int = 1, ncols: int = 1, **kw: Any):
    import matplotlib.pyplot as plt

    return plt.subplots(nrows, ncols, **kw)


def _phase_deg(h: NDArray) -> NDArray:
    """Unwrapped phase in degrees, starting within (-360, 0] at the lowest frequency."""
    ph = rad_to_deg(unwrap_rad(np.angle(h)))
    return ph - 360.0 * math.ceil(ph[0] / 360.0)


def _align_phase(ph: NDArray, f: NDArray, ref_ph: NDArray, ref_f: NDArray) -> NDArray:
    """Shift ``ph`` by the multiple of 360 that best matches ``ref_ph`` where the grids overlap."""
    lo, hi = max(f[0], ref_f[0]), min(f[-1], ref_f[-1])
    sel = (f >= lo) & (f <= hi)
    if not np.any(sel):
        return ph
    ref = np.interp(np.log(f[sel]), np.log(ref_f), ref_ph)
    return ph - 360.0 * round(float(np.median(ph[sel] - ref)) / 360.0)


def _designated_gm(m) -> tuple[float | None, float | None]:
    """(GM dB, frequency Hz) of the reported gain margin, None when there is no phase crossover."""
    gm = m.gain_margin_db
    if gm is None or not math.isfinite(gm) or not m.phase_crossovers_hz:
        return None, None
    k = int(np.argmin(np.abs(np.asarray(m.gain_margins_db) - gm)))
    return float(gm), float(m.phase_crossovers_hz[k])


def _view_label(loop) -> str:
    if loop.view == "sampled":
        return f"sampled at {format_hz(loop.fs_hz, 6)}"
    return loop.view


def _bode_limits(ax_m, ax_p, db: NDArray, ph: NDArray, ref: float) -> None:
    """Magnitude: the curve without the hold's notch at Nyquist or hundreds of dB of integrator gain;
    phase: from the top of the curve down to half a turn below the -180 line the PM is measured
    from, so the PM arrow stays readable while delays roll the phase off."""
    finite = db[np.isfinite(db)]
    if finite.size:
        lo = max(float(np.percentile(finite, 2)), -140.0)
        hi = min(float(np.max(finite)), 160.0)
        ax_m.set_ylim(lo - 10, hi + 10)
    lo_p = max(float(np.min(ph)), ref - 180.0)
    hi_p = max(float(np.max(ph)), ref + 90.0)
    ax_p.set_yticks(np.arange(-1800, 1801, 45 if hi_p - lo_p <= 360 else 90))
    ax_p.set_ylim(lo_p - 15, hi_p + 15)


def _pm_reference(m, f: NDArray, ph: NDArray) -> float:
    """The -180 (mod 360) line the phase margin is measured from at the UGF (-180 without a UGF)."""
    if m.ugf_hz is None or m.phase_margin_deg is None:
        return -180.0
    at = float(np.interp(np.log(m.ugf_hz), np.log(f), ph))
    return -180.0 + 360.0 * round((at + 180.0 - m.phase_margin_deg) / 360.0)


def plot_bode(loop, *, axes: Sequence | None = None, title: str | None = None):
    """Open-loop Bode plot of one loop with UGF, PM and GM annotated.

    Draws the designated view (sampled-data when the loop has ``fs_hz``), the continuous view
    dashed when available, and the raw measured open loop as points when present.

    Parameters
    ----------
    loop : nestdesign.analysis.LoopAnalysis
        One loop of an :class:`~nestdesign.analysis.AnalysisResult`.
    axes : (Axes, Axes), optional
        Magnitude and phase axes to draw into; a new figure is made when omitted.
    title : str, optional
        Figure title (default: loop name and view).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if axes is None:
        fig, (ax_m, ax_p) = _subplots(2, 1, sharex=True, figsize=(8.0, 6.4))
    else:
        ax_m, ax_p = axes
        fig = ax_m.figure
    m = loop.margins
    f = np.asarray(loop.f_hz)
    L = np.asarray(loop.L)
    ph = _phase_deg(L)
    ref = _pm_reference(m, f, ph)
    main_label = {
        "sampled": "L sampled-data (discrete C, hold, delay)",
        "continuous": "L continuous",
        "raw": "L on raw data",
    }.get(loop.view, f"L {loop.view}")
    style = (
        {"marker": ".", "ms": 4} if loop.view == "raw" else {}
    )  # measured points are shown as such
    ax_m.semilogx(f, mag_to_db(L), color=COLORS["model"], lw=1.2, label=main_label, **style)
    ax_p.semilogx(f, ph, color=COLORS["model"], lw=1.2, label=main_label, **style)
    if loop.L_continuous is not None:
        Lc = np.asarray(loop.L_continuous)
        phc = _align_phase(_phase_deg(Lc), f, ph, f)
        ax_m.semilogx(
            f,
            mag_to_db(Lc),
            "--",
            color=COLORS["continuous"],
            lw=1.1,
            label="L continuous (design view)",
        )
        ax_p.semilogx(
            f, phc, "--", color=COLORS["continuous"], lw=1.1, label="L continuous (design view)"
        )
    if loop.raw_f_hz is not None and loop.view != "raw":
        fr = np.asarray(loop.raw_f_hz)
        Lr = np.asarray(loop.raw_L)
        phr = _align_phase(_phase_deg(Lr), fr, ph, f)
        for ax, y in ((ax_m, mag_to_db(Lr)), (ax_p, phr)):
            ax.semilogx(
                fr,
                y,
                ".",
                ms=3.5,
                color=COLORS["raw"],
                alpha=0.45,
                zorder=1,
                label="L on raw measured data",
            )
    ax_m.axhline(0.0, color="k", lw=0.7)
    for k in range(
        -4, 3
    ):  # every -180 (mod 360) line; the one the PM is measured from is drawn darker
        c = -180.0 + 360.0 * k
        ax_p.axhline(c, color="k", lw=0.8 if c == ref else 0.5, alpha=1.0 if c == ref else 0.5)
    if loop.fs_hz is not None and loop.view == "sampled":
        for ax in (ax_m, ax_p):
            ax.axvline(loop.fs_hz / 2.0, color="0.4", ls=":", lw=1.0)
        ax_p.text(
            loop.fs_hz / 2.0,
            0.97,
            "Nyquist ",
            transform=ax_p.get_xaxis_transform(),
            va="top",
            ha="right",
            rotation=90,
            fontsize=8,
            color="0.3",
        )
    # other crossovers: small ticks
    for fc in m.crossovers_hz:
        if m.ugf_hz is None or abs(fc / m.ugf_hz - 1) > 1e-9:
            ax_m.plot([fc], [0.0], "o", mfc="none", color=COLORS["model"], ms=5)
    if m.ugf_hz is not None:
        for ax in (ax_m, ax_p):
            ax.axvline(
                m.ugf_hz, color="0.25", lw=0.8, ls="--", gid="ugf" if ax is ax_m else "ugf-phase"
            )
        ax_m.annotate(
            f"UGF {format_hz(m.ugf_hz)}",
            xy=(m.ugf_hz, 0.0),
            xytext=(-6, -8),
            textcoords="offset points",
            fontsize=9,
            ha="right",
            va="top",
            gid="ugf-label",
            bbox=_LABEL_BOX,
        )
    if m.phase_margin_deg is not None and m.ugf_hz is not None:
        ax_p.annotate(
            "",
            xy=(m.ugf_hz, ref + m.phase_margin_deg),
            xytext=(m.ugf_hz, ref),
            arrowprops={"arrowstyle": "<->", "color": COLORS["goal"], "lw": 1.5},
            gid="pm-arrow",
        )
        ax_p.annotate(
            f"PM {m.phase_margin_deg:.1f}°",
            xy=(m.ugf_hz, ref + m.phase_margin_deg / 2.0),
            xytext=(-6, 0),
            textcoords="offset points",
            fontsize=9,
            color=COLORS["goal"],
            va="center",
            ha="right",
            bbox=_LABEL_BOX,
        )
    gm, f_pc = _designated_gm(m)
    if gm is not None:
        ax_m.annotate(
            "",
            xy=(f_pc, -gm),
            xytext=(f_pc, 0.0),
            arrowprops={"arrowstyle": "<->", "color": COLORS["T"], "lw": 1.5},
            gid="gm-arrow",
        )
        ax_m.annotate(
            f"GM {gm:.1f} dB @ {format_hz(f_pc)}",
            xy=(f_pc, max(0.0, -gm)),
            xytext=(4, 6),
            textcoords="offset points",
            fontsize=9,
            color=COLORS["T"],
            va="bottom",
            bbox=_LABEL_BOX,
        )
        ph_pc = float(np.interp(np.log(f_pc), np.log(f), ph))
        ax_p.plot(
            [f_pc], [-180.0 + 360.0 * round((ph_pc + 180.0) / 360.0)], "x", color=COLORS["T"], ms=7
        )
    box = [
        f"UGF  {format_hz(m.ugf_hz)}",
        f"PM   {'-' if m.phase_margin_deg is None else f'{m.phase_margin_deg:.2f}°'}",
        f"GM   {'inf' if gm is None else f'{gm:.2f} dB'}",
        f"mod. margin {m.modulus_margin:.3g}",
        f"stable {'yes' if m.stable else ('NO' if m.stable is False else '?')}",
    ]
    ax_m.text(
        0.015,
        0.03,
        "\n".join(box),
        transform=ax_m.transAxes,
        fontsize=8.5,
        family="monospace",
        va="bottom",
        ha="left",
        gid="margins-box",
        bbox={"boxstyle": "round", "fc": "white", "ec": "0.7", "alpha": 0.9},
    )
    _bode_limits(ax_m, ax_p, mag_to_db(L), ph, ref)
    ax_m.set_ylabel("|L| [dB]")
    ax_p.set_ylabel("phase of L [deg]")
    ax_p.set_xlabel("frequency [Hz]")
    ax_p.set_xlim(f[0], f[-1])
    for ax in (ax_m, ax_p):
        ax.grid(True, which="both", alpha=0.3)
    ax_m.legend(fontsize=8, loc="upper right")
    ax_m.set_title(title or f"{loop.name}: open loop L = C·P ({_view_label(loop)})")
    fig.tight_layout()
    return fig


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
    if ax is None:
        fig, ax = _subplots(figsize=(6.4, 6.0))
    else:
        fig = ax.figure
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
    ax.set_title(title or f"{loop.name}: Nyquist ({_view_label(loop)}{enc})")
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    return fig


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
    if ax is None:
        fig, ax = _subplots(figsize=(6.8, 5.6))
    else:
        fig = ax.figure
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
        bbox=_LABEL_BOX,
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
    if ax is None:
        fig, ax = _subplots(figsize=(8.0, 5.0))
    else:
        fig = ax.figure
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
        fig, axs = _subplots(1, n, sharey=True, figsize=(7.5 * n, 5.0), squeeze=False)
        axes = list(axs[0])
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
        fig, axs = _subplots(1, n, figsize=(5.5 * n, 4.0), squeeze=False)
        axes = list(axs[0])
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
    from matplotlib.ticker import MaxNLocator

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


def loop_figures(loop, *, goals=None) -> dict[str, Any]:
    """The three figures of one loop: ``{"bode": fig, "nyquist": fig, "sensitivity": fig}``."""
    return {
        "bode": plot_bode(loop),
        "nyquist": plot_nyquist(loop),
        "sensitivity": plot_sensitivity(loop, goals=goals),
    }


def png_bytes(fig, *, dpi: int = DPI, close: bool = True, colors: int | None = PNG_COLORS) -> bytes:
    """The figure as PNG bytes, reduced to an adaptive palette of ``colors`` (None: full RGBA).

    Line figures have few distinct colours; the palette PNG is about a third of the size and looks
    the same.  Closes the figure unless ``close=False``.
    """
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    if close:
        import matplotlib.pyplot as plt

        plt.close(fig)
    if colors is None:
        return buf.getvalue()
    from PIL import Image

    buf.seek(0)
    img = (
        Image.open(buf)
        .convert("RGB")
        .quantize(colors=colors, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    )
    out = io.BytesIO()
    img.save(out, format="PNG", optimize=True)
    return out.getvalue()


def save_figure(fig, path: str | Path, *, dpi: int = DPI, close: bool = True) -> Path:
    """Write a figure as PNG atomically (and close it unless ``close=False``)."""
    return atomic_write_bytes(path, png_bytes(fig, dpi=dpi, close=close))


def write_analysis_figures(
    result,
    directory: str | Path,
    *,
    spec=None,
    fsm_only: Mapping[str, Any] | None = None,
    history: Iterable | None = None,
    dpi: int = DPI,
) -> list[Path]:
    """Write every figure of an analysis as PNG files into ``directory``.

    Files: ``<loop>.bode.png``, ``<loop>.nyquist.png``, ``<loop>.sensitivity.png`` per loop,
    ``pointing.<axis>.png`` per axis with a pointing budget, ``tuning-history.png`` when a history
    is given.

    Parameters
    ----------
    result : nestdesign.analysis.AnalysisResult
        The analysis.
    directory : str or Path
        Output folder (created).
    spec : nestdesign.spec.Spec, optional
        The analysed spec; places the ``s_bounds`` goals on the S/T figures.
    fsm_only : mapping axis -> PointingBudget, optional
        FSM-only budgets (AOCS open) drawn beside the nested ones.
    history : iterable, optional
        Tuning history (see :func:`plot_tuning_history`).
    dpi : int
        PNG resolution.

    Returns
    -------
    list of Path
        The files written, in order.
    """
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    spec = spec if spec is not None else getattr(result, "spec", None)
    out: list[Path] = []
    for name, loop in result.loops.items():
        goals = spec.loop(name).goals if spec is not None else None
        for kind, fig in loop_figures(loop, goals=goals).items():
            out.append(save_figure(fig, d / f"{name}.{kind}.png", dpi=dpi))
    for axis, budget in result.pointing.items():
        other = None if fsm_only is None else fsm_only.get(axis)
        out.append(
            save_figure(
                plot_pointing_comparison(budget, other), d / f"pointing.{axis}.png", dpi=dpi
            )
        )
    if history:
        out.append(save_figure(plot_tuning_history(history), d / "tuning-history.png", dpi=dpi))
    return out
