"""Discrete coefficients for the real-time controllers.

:mod:`.design` (the ``design.json`` document), :mod:`.coefficient_set` (a design's discrete
controllers), :mod:`.coefficients` (write every format, each read back), :mod:`.formats` (json,
csv, c, foton, fixed), :mod:`.fixedpoint` and :mod:`.quantisation` (quantised coefficients and
their checks).
"""

from __future__ import annotations

from nestdesign.export.bridge import *  # noqa: F401,F403
from nestdesign.export.bridge import __all__ as _bridge_all
from nestdesign.export.coefficient_set import *  # noqa: F401,F403
from nestdesign.export.coefficient_set import __all__ as _set_all
from nestdesign.export.coefficients import *  # noqa: F401,F403
from nestdesign.export.coefficients import __all__ as _coefficients_all
from nestdesign.export.design import *  # noqa: F401,F403
from nestdesign.export.design import __all__ as _design_all
from nestdesign.export.foton_import import *  # noqa: F401,F403
from nestdesign.export.foton_import import __all__ as _import_all
from nestdesign.export.fixedpoint import *  # noqa: F401,F403
from nestdesign.export.fixedpoint import __all__ as _fixedpoint_all
from nestdesign.export.formats import *  # noqa: F401,F403
from nestdesign.export.formats import __all__ as _formats_all
from nestdesign.export.quantisation import *  # noqa: F401,F403
from nestdesign.export.quantisation import __all__ as _quantisation_all

__all__ = list(dict.fromkeys([*_design_all, *_set_all, *_coefficients_all, *_formats_all,
                             *_fixedpoint_all, *_quantisation_all, *_bridge_all, *_import_all]))
