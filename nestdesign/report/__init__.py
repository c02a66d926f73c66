"""The design report: figures (``plots/``), the HTML page and ``summary.json``."""

from __future__ import annotations

from nestdesign.report.core import *  # noqa: F401,F403
from nestdesign.report.core import __all__ as _core_all

__all__ = [*_core_all]
