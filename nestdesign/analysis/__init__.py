"""Loop analysis of a spec: loops, margins, goals, sampled-vs-continuous comparison, pointing budget."""

from __future__ import annotations

from nestdesign.analysis.core import *  # noqa: F401,F403
from nestdesign.analysis.core import __all__ as _core_all
from nestdesign.analysis.loops import *  # noqa: F401,F403
from nestdesign.analysis.loops import __all__ as _loops_all
from nestdesign.analysis.margins import *  # noqa: F401,F403
from nestdesign.analysis.params import *  # noqa: F401,F403
from nestdesign.analysis.params import __all__ as _params_all
from nestdesign.analysis.margins import __all__ as _margins_all
from nestdesign.analysis.requirements import *  # noqa: F401,F403
from nestdesign.analysis.requirements import __all__ as _requirements_all
from nestdesign.analysis.sampled import *  # noqa: F401,F403
from nestdesign.analysis.sampled import __all__ as _sampled_all

__all__ = [*_margins_all, *_requirements_all, *_sampled_all, *_params_all, *_loops_all, *_core_all]
