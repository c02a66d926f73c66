"""Figures from result objects (``ax=None`` in, figure out)."""

from __future__ import annotations

from nestdesign.report.plots.analysis import *  # noqa: F401,F403
from nestdesign.report.plots.analysis import __all__ as _analysis_all
from nestdesign.report.plots.fit import *  # noqa: F401,F403
from nestdesign.report.plots.fit import __all__ as _fit_all
from nestdesign.report.plots.raw import *  # noqa: F401,F403
from nestdesign.report.plots.raw import __all__ as _raw_all
from nestdesign.report.plots.sim import *  # noqa: F401,F403
from nestdesign.report.plots.sim import __all__ as _sim_all

__all__ = [*_analysis_all, *_fit_all, *_raw_all, *_sim_all]
