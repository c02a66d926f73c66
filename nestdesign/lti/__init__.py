"""Linear time-invariant numerics: zpk models, second-order sections, c2d, holds, stability,
frequency grids and spectra. Functions of plain arrays; nothing here knows about specs or loops.

The names below are exported lazily: each submodule is imported on first use of one of its names,
so that importing one submodule (``nestdesign.lti.zpk``, which every spec needs) does not import
the others (``spectra`` pulls in ``scipy.signal``, ~1.5 s; ``c2d``/``plant_c2d`` ``scipy.optimize``
and ``scipy.linalg``).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

#: submodule -> the public names it defines (its ``__all__``; a test keeps the two equal)
_EXPORTS: dict[str, tuple[str, ...]] = {
    "zpk": ("Zpk", "zpk_response", "zpk_response_z", "pair_conjugates", "root_to_hz_q", "format_roots_hz",
            "lti_roots", "gain_from_response"),
    "sos": ("zpk_to_sos", "sos_response", "sos_to_zpk", "group_roots", "z_minus_one", "quad_at"),
    "discrete": ("DiscreteController",),
    "c2d": ("METHODS", "discretize", "inverse_tustin"),
    "hold": ("hold_response", "hold_and_delay", "decimator_response"),
    "plant_c2d": ("DiscretePlant", "discretize_plant", "zoh_state_space", "modal_realization", "HOLDS"),
    "stability": ("DiscreteZpk", "nyquist_encirclements", "nyquist_contour", "winding", "detect_integrators",
                  "closed_loop_poles", "polish_feedback_roots", "pade_zpk", "pade_order_for", "PADE_MAX_ORDER"),
    "grid": ("loop_grid", "feature_frequencies", "refine_crossings", "refine_extrema", "refine_extrema_shared", "densify",
             "check_grid"),
    "interp": ("interp_response",),
    "spectra": ("Spectrum", "lpsd", "welch_asd", "band_limited_rms", "nsf", "gaussian_noise_from_psd"),
}
_WHERE = {name: mod for mod, names in _EXPORTS.items() for name in names}

__all__ = [name for names in _EXPORTS.values() for name in names]


def __getattr__(name: str) -> Any:
    mod = _WHERE.get(name)
    if mod is None:
        raise AttributeError(f"module 'nestdesign.lti' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"nestdesign.lti.{mod}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:  # editors and type checkers resolve the lazy names from here
    from nestdesign.lti.zpk import *  # noqa: F401,F403
    from nestdesign.lti.sos import *  # noqa: F401,F403
    from nestdesign.lti.discrete import *  # noqa: F401,F403
    from nestdesign.lti.c2d import *  # noqa: F401,F403
    from nestdesign.lti.hold import *  # noqa: F401,F403
    from nestdesign.lti.plant_c2d import *  # noqa: F401,F403
    from nestdesign.lti.stability import *  # noqa: F401,F403
    from nestdesign.lti.grid import *  # noqa: F401,F403
    from nestdesign.lti.interp import *  # noqa: F401,F403
    from nestdesign.lti.spectra import *  # noqa: F401,F403
