"""Figures of a :class:`~nestdesign.sim.SimulationResult`, after the paper's Figs. 3-5.

* :func:`plot_attitude` -- spacecraft attitude angles (SAA) vs time, FSM-only vs nested;
* :func:`plot_pointing_asd` -- pointing-error ASD per axis (jitter, FSM-only, nested, zero-jitter)
  with the ``level * NSF(f)`` mask (median and 16-84 % band when several seeds ran);
* :func:`plot_lps` -- LPS (eq. 4) vs time and its ASD.

Each takes ``ax=None`` (or axes) and returns the figure; :func:`save_figures` writes PNGs.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from nestdesign.lti.spectra import lpsd, nsf
from nestdesign.report.plots.png import save_figure
from nestdesign.report.plots.style import figure_axes

__all__ = ["plot_attitude", "plot_pointing_asd", "plot_lps", "save_figures"]

_COLORS = {"fsm-only": "tab:red", "nested": "tab:green", "zero-jitter": "tab:gray", "jitter": "tab:blue"}


def _fig(ax: Any, nrows: int, figsize: tuple[float, float]):
    """(figure, list of axes): ``ax`` flattened, or a new column of ``nrows`` axes."""
    _, axs = figure_axes(ax, nrows, 1, figsize=figsize, squeeze=False)
    axs = list(np.atleast_1d(axs).ravel())
    return axs[0].figure, axs


def plot_attitude(result: Any, ax: Any = None):
    """SAA vs time per axis for every configuration (µrad, hours).

    Parameters
    ----------
    result : nestdesign.sim.SimulationResult
        The simulation.
    ax : Axes or sequence of Axes, optional
        One axes per simulated axis; a new figure is made when omitted.

    Returns
    -------
    matplotlib.figure.Figure
    """
    axes = sorted(next(iter(result.runs.values())))
    fig, axs = _fig(ax, len(axes), (8, 2.6 * len(axes)))
    for a, axis in zip(axs, axes, strict=False):  # a caller may pass more axes
        for c, runs in result.runs.items():
            r = runs[axis]
            a.plot(r.t_s / 3600, r.saa_rad * 1e6, lw=0.6, color=_COLORS.get(c), label=f"{axis} {c}")
        a.set_ylabel("SAA [µrad]")
        a.legend(loc="upper right", fontsize=8)
        a.grid(True, alpha=0.3)
    axs[-1].set_xlabel("time [h]")
    fig.tight_layout()
    return fig


def plot_pointing_asd(result: Any, ax: Any = None, *, mask_level_rad_rthz: float = 100e-9, f_c_hz: float = 3e-3):
    """Pointing-error ASD per axis with the jitter ASD and the NSF mask.

    Parameters
    ----------
    result : nestdesign.sim.SimulationResult
        The simulation.
    ax : Axes or sequence of Axes, optional
        One axes per simulated axis; a new figure is made when omitted.
    mask_level_rad_rthz : float
        Level of the ``level * NSF(f)`` mask, rad/sqrt(Hz).
    f_c_hz : float
        NSF corner frequency in Hz.

    Returns
    -------
    matplotlib.figure.Figure
    """
    axes = sorted(result.metrics)
    fig, axs = _fig(ax, len(axes), (7, 3.2 * len(axes)))
    for a, axis in zip(axs, axes, strict=False):  # a caller may pass more axes
        bands = getattr(result, "spectra_bands", None) or {}
        for c in result.configs:
            s = result.spectra[c][f"pointing.{axis}"]
            band = bands.get(c, {}).get(f"pointing.{axis}")
            if band is None:
                a.loglog(s.f_hz, s.asd, color=_COLORS.get(c), label=c)
            else:  # several realisations: median and 16-84 % band
                med, p16, p84 = band
                n = result.seed_stats.get("n")
                a.loglog(s.f_hz, med, color=_COLORS.get(c), label=f"{c} (median of {n})")
                a.fill_between(s.f_hz, p16, p84, color=_COLORS.get(c), alpha=0.25, lw=0)
        r = result.runs[result.configs[0]][axis]
        js = lpsd(r.jitter_rad - r.jitter_rad.mean(), r.fs_hz, n_freq=200)
        a.loglog(js.f_hz, js.asd, color=_COLORS["jitter"], lw=0.8, label="jitter")
        f = js.f_hz
        a.loglog(f, mask_level_rad_rthz * nsf(f, f_c_hz), "k--", lw=0.8, label="mask · NSF")
        lo, hi = result.metrics[axis].band_hz
        a.axvspan(lo, hi, color="0.9", zorder=0)
        g = (getattr(result, "seed_stats", None) or {}).get("axes", {}).get(axis, {}).get("pointing_improvement_db")
        if g:
            a.set_title(f"{axis}: nested vs FSM-only {g['median']:.2f} dB "
                        f"[{g['p16']:.2f}, {g['p84']:.2f}] (16-84 %, {g['n']} seeds)", fontsize=9)
        a.set_ylabel(f"{axis} pointing [rad/√Hz]")
        a.legend(fontsize=8)
        a.grid(True, which="both", alpha=0.3)
    axs[-1].set_xlabel("frequency [Hz]")
    fig.tight_layout()
    return fig


def plot_lps(result: Any, ax: Any = None):
    """LPS vs time (top) and its ASD (bottom) for every configuration.

    Parameters
    ----------
    result : nestdesign.sim.SimulationResult
        The simulation.
    ax : sequence of two Axes, optional
        Time and ASD axes; a new figure is made when omitted.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axs = _fig(ax, 2, (7, 6))
    if not result.lps_m:
        axs[0].text(0.5, 0.5, "LPS needs both TTL axes", ha="center", transform=axs[0].transAxes)
        return fig
    for c, lps in result.lps_m.items():
        r = next(iter(result.runs[c].values()))
        axs[0].plot(r.t_s / 3600, (lps - lps[0]) * 1e9, lw=0.6, color=_COLORS.get(c), label=c)
        s = result.spectra[c]["lps"]
        axs[1].loglog(s.f_hz, s.asd, color=_COLORS.get(c), label=c)
    axs[0].set_xlabel("time [h]")
    axs[0].set_ylabel("LPS [nm]")
    axs[1].set_xlabel("frequency [Hz]")
    axs[1].set_ylabel("LPS [m/√Hz]")
    for a in axs:
        a.legend(fontsize=8)
        a.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    return fig


def save_figures(result: Any, directory: str | Path, *, mask_level_rad_rthz: float = 100e-9,
                 f_c_hz: float = 3e-3) -> list[Path]:
    """Write ``attitude.png``, ``pointing_asd.png`` and ``lps.png`` (atomically) into ``directory``.

    Parameters
    ----------
    result : nestdesign.sim.SimulationResult
        The simulation.
    directory : str or Path
        Output folder.
    mask_level_rad_rthz : float
        Level of the ``level * NSF(f)`` mask on the ASD figure, rad/sqrt(Hz).
    f_c_hz : float
        NSF corner frequency, Hz.

    Returns
    -------
    list of Path
        The files written.
    """
    figs = {
        "attitude.png": plot_attitude(result),
        "pointing_asd.png": plot_pointing_asd(result, mask_level_rad_rthz=mask_level_rad_rthz, f_c_hz=f_c_hz),
        "lps.png": plot_lps(result),
    }
    # full RGBA: noise traces have too many shades for the report's palette reduction
    return [save_figure(fig, Path(directory) / name, colors=None) for name, fig in figs.items()]
