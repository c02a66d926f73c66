"""Coefficient file formats, one module each: render a :class:`CoefficientSet` to text and parse
the text back (every file is read back before it is written, see
:func:`nestdesign.export.write_coefficients`).

=========  ==================================  ==============================================
format     files                               module
=========  ==================================  ==============================================
``json``   ``coefficients.json`` (primary)     :mod:`nestdesign.export.formats.json`
``csv``    ``coefficients.csv``                :mod:`nestdesign.export.formats.csv`
``c``      ``coefficients.h``,                 :mod:`nestdesign.export.formats.c`
           ``nestdesign_df2t.c``
``foton``  ``foton_<rate>Hz.txt`` per rate     :mod:`nestdesign.export.formats.foton`
``fixed``  ``coefficients_fixed.json``         :mod:`nestdesign.export.formats.fixed`
=========  ==================================  ==============================================
"""

from __future__ import annotations

from nestdesign.export.formats.c import *  # noqa: F401,F403
from nestdesign.export.formats.c import __all__ as _c_all
from nestdesign.export.formats.csv import *  # noqa: F401,F403
from nestdesign.export.formats.csv import __all__ as _csv_all
from nestdesign.export.formats.fixed import *  # noqa: F401,F403
from nestdesign.export.formats.fixed import __all__ as _fixed_all
from nestdesign.export.formats.foton import *  # noqa: F401,F403
from nestdesign.export.formats.foton import __all__ as _foton_all
from nestdesign.export.formats.json import *  # noqa: F401,F403
from nestdesign.export.formats.json import __all__ as _json_all

__all__ = [*_json_all, *_csv_all, *_c_all, *_foton_all, *_fixed_all]
