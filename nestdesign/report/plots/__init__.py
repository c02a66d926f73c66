"""Figures from result objects (``ax=None`` in, figure out).

One module per figure family: :mod:`~.bode`, :mod:`~.nyquist`, :mod:`~.sensitivity`,
:mod:`~.budget` (pointing-error ASD), :mod:`~.history` (tuning), :mod:`~.fit` (data vs model),
:mod:`~.raw` (measured data only), :mod:`~.sim` (time-domain results); :mod:`~.figures` writes
every figure of an analysis, :mod:`~.png` the PNG files, :mod:`~.style` holds what they share.
"""

from __future__ import annotations

from nestdesign.report.plots.bode import plot_bode
from nestdesign.report.plots.budget import plot_pointing_budget, plot_pointing_comparison
from nestdesign.report.plots.figures import loop_figures, write_analysis_figures
from nestdesign.report.plots.fit import plot_fit
from nestdesign.report.plots.history import plot_tuning_history
from nestdesign.report.plots.nyquist import plot_nyquist
from nestdesign.report.plots.png import png_bytes, save_figure
from nestdesign.report.plots.raw import bode_raw
from nestdesign.report.plots.sensitivity import plot_sensitivity
from nestdesign.report.plots.sim import plot_attitude, plot_lps, plot_pointing_asd, save_figures
from nestdesign.report.plots.style import format_hz

__all__ = [
    "bode_raw",
    "format_hz",
    "loop_figures",
    "plot_attitude",
    "plot_bode",
    "plot_fit",
    "plot_lps",
    "plot_nyquist",
    "plot_pointing_asd",
    "plot_pointing_budget",
    "plot_pointing_comparison",
    "plot_sensitivity",
    "plot_tuning_history",
    "png_bytes",
    "save_figure",
    "save_figures",
    "write_analysis_figures",
]
