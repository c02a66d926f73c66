"""Time-domain verification: multirate nested-loop simulation with jitter, noise, hexapod and TTL."""

from __future__ import annotations

from nestdesign.sim.core import *  # noqa: F401,F403
from nestdesign.sim.core import __all__ as _core_all
from nestdesign.sim.coupled import *  # noqa: F401,F403
from nestdesign.sim.coupled import __all__ as _coupled_all
from nestdesign.sim.discrete import *  # noqa: F401,F403
from nestdesign.sim.discrete import __all__ as _discrete_all
from nestdesign.sim.engines import *  # noqa: F401,F403
from nestdesign.sim.engines import __all__ as _engines_all
from nestdesign.sim.from_spec import *  # noqa: F401,F403
from nestdesign.sim.from_spec import __all__ as _from_spec_all
from nestdesign.sim.hexapod import *  # noqa: F401,F403
from nestdesign.sim.hexapod import __all__ as _hexapod_all
from nestdesign.sim.jitter import *  # noqa: F401,F403
from nestdesign.sim.jitter import __all__ as _jitter_all
from nestdesign.sim.measure import *  # noqa: F401,F403
from nestdesign.sim.measure import __all__ as _measure_all
from nestdesign.sim.noise import *  # noqa: F401,F403
from nestdesign.sim.noise import __all__ as _noise_all

__all__ = [*_hexapod_all, *_jitter_all, *_discrete_all, *_noise_all, *_engines_all, *_coupled_all, *_core_all, *_measure_all, *_from_spec_all]
