"""Open-loop Bode figure of one loop with UGF, PM and GM annotated.

Artists carry a ``gid`` for tests and post-processing: ``"ugf"`` (vertical line at the designated
UGF), ``"ugf-phase"``, ``"ugf-label"``, ``"pm-arrow"``, ``"gm-arrow"``, ``"margins-box"``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from nestdesign.report.plots.style import (
    COLORS,
    LABEL_BOX,
    align_phase,
    figure_axes,
    format_hz,
    phase_deg,
    view_label,
)
from nestdesign.units import mag_to_db

__all__ = ["plot_bode"]



def _designated_gm(m) -> tuple[float | None, float | None]:
    """(GM dB, frequency Hz) of the reported gain margin, None when there is no phase crossover."""
    gm = m.gain_margin_db
    if gm is None or not math.isfinite(gm) or not m.phase_crossovers_hz:
        return None, None
    k = int(np.argmin(np.abs(np.asarray(m.gain_margins_db) - gm)))
    return float(gm), float(m.phase_crossovers_hz[k])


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
    fig, (ax_m, ax_p) = figure_axes(axes, 2, 1, sharex=True, figsize=(8.0, 6.4))
    m = loop.margins
    f = np.asarray(loop.f_hz)
    L = np.asarray(loop.L)
    ph = phase_deg(L)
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
        phc = align_phase(phase_deg(Lc), f, ph, f)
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
        phr = align_phase(phase_deg(Lr), fr, ph, f)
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
            bbox=LABEL_BOX,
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
            bbox=LABEL_BOX,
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
            bbox=LABEL_BOX,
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
    ax_m.set_title(title or f"{loop.name}: open loop L = C·P ({view_label(loop)})")
    fig.tight_layout()
    return fig
