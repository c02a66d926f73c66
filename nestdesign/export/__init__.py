"""Discrete coefficients for the real-time controllers: coefficient sets, fixed point, file formats."""

from __future__ import annotations

from nestdesign.export.coefficients import *  # noqa: F401,F403
from nestdesign.export.coefficients import __all__ as _coefficients_all
from nestdesign.export.fixedpoint import *  # noqa: F401,F403
from nestdesign.export.fixedpoint import __all__ as _fixedpoint_all

__all__ = [*_fixedpoint_all, *_coefficients_all]
