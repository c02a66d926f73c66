"""Fitted plant models and coupling matrices: dataclasses with YAML round trips.

``plants/NAME.yaml`` files (``schema: nestdesign-plant``, ``schema_version: 1``) store each
real root and each conjugate pair once, readably (``f_hz`` and ``q``) and exactly
(``re_rad_s``, ``im_rad_s``), with the fit's 1-sigma where known.  A hand-written file may give
only ``f_hz`` and ``q`` (q = 0.5 a real LHP root, q = -0.5 a real RHP root, q < 0 an RHP pair,
f_hz = 0 a root at s = 0).  Spec files load them with ``load_plant(path).response(f_hz)``.
"""

from __future__ import annotations

from nestdesign.plant.matrix import CouplingMatrix, load_coupling_matrix
from nestdesign.plant.model import MATRIX_SCHEMA, PLANT_SCHEMA, SCHEMA_VERSION, PlantModel, load_plant
from nestdesign.plant.stats import FitCovariance, FitStats

__all__ = [
    "FitStats",
    "FitCovariance",
    "PlantModel",
    "load_plant",
    "CouplingMatrix",
    "load_coupling_matrix",
    "PLANT_SCHEMA",
    "MATRIX_SCHEMA",
]
