"""All figures of an analysis at once: the three per loop, the pointing budgets, the tuning history."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from nestdesign.report.plots.bode import plot_bode
from nestdesign.report.plots.budget import plot_pointing_comparison
from nestdesign.report.plots.history import plot_tuning_history
from nestdesign.report.plots.nyquist import plot_nyquist
from nestdesign.report.plots.png import save_figure
from nestdesign.report.plots.sensitivity import plot_sensitivity
from nestdesign.report.plots.style import DPI

__all__ = ["loop_figures", "write_analysis_figures"]


def loop_figures(loop, *, goals=None) -> dict[str, Any]:
    """The three figures of one loop.

    Parameters
    ----------
    loop : nestdesign.analysis.LoopAnalysis
        The loop.
    goals : nestdesign.spec.Goals, optional
        Its goals from the spec (places ``s_bounds`` on the S/T figure).

    Returns
    -------
    dict
        ``{"bode": Figure, "nyquist": Figure, "sensitivity": Figure}``.
    """
    return {
        "bode": plot_bode(loop),
        "nyquist": plot_nyquist(loop),
        "sensitivity": plot_sensitivity(loop, goals=goals),
    }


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
