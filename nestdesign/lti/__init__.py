"""Linear time-invariant numerics: zpk models, second-order sections, c2d, holds, stability,
frequency grids and spectra. Functions of plain arrays; nothing here knows about specs or loops."""

from __future__ import annotations

from nestdesign.lti.c2d import *  # noqa: F401,F403
from nestdesign.lti.c2d import __all__ as _c2d_all
from nestdesign.lti.discrete import *  # noqa: F401,F403
from nestdesign.lti.discrete import __all__ as _discrete_all
from nestdesign.lti.grid import *  # noqa: F401,F403
from nestdesign.lti.grid import __all__ as _grid_all
from nestdesign.lti.hold import *  # noqa: F401,F403
from nestdesign.lti.interp import *  # noqa: F401,F403
from nestdesign.lti.interp import __all__ as _interp_all
from nestdesign.lti.plant_c2d import *  # noqa: F401,F403
from nestdesign.lti.plant_c2d import __all__ as _plant_c2d_all
from nestdesign.lti.hold import __all__ as _hold_all
from nestdesign.lti.sos import *  # noqa: F401,F403
from nestdesign.lti.sos import __all__ as _sos_all
from nestdesign.lti.spectra import *  # noqa: F401,F403
from nestdesign.lti.spectra import __all__ as _spectra_all
from nestdesign.lti.stability import *  # noqa: F401,F403
from nestdesign.lti.stability import __all__ as _stability_all
from nestdesign.lti.zpk import *  # noqa: F401,F403
from nestdesign.lti.zpk import __all__ as _zpk_all

__all__ = [*_zpk_all, *_sos_all, *_discrete_all, *_c2d_all, *_hold_all, *_plant_c2d_all, *_stability_all,
           *_grid_all, *_interp_all, *_spectra_all]
