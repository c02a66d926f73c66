"""The YAML spec: pydantic schema, loading (``+inherit``, ``--set``) and the block registries.

Modules: ``base`` (shared pydantic base, loop order), ``blocks`` (plant/compensator blocks,
tunables), ``goals`` (loop goals, tuner options), ``requirements`` (pointing, TTL, simulation
settings), ``schema`` (loops, axes, the ``Spec`` itself), ``load`` (YAML, ``+inherit``, ``--set``,
validation), ``messages`` (validation errors in the project's wording), ``yaml_read`` (bounded
YAML), ``params`` (parameter declarations, value ranges, root lists in Hz), ``compensators`` and
``plant_blocks`` (the two block registries).
"""

from __future__ import annotations

from nestdesign.spec.compensators import *  # noqa: F401,F403
from nestdesign.spec.compensators import __all__ as _compensators_all
from nestdesign.spec.load import *  # noqa: F401,F403
from nestdesign.spec.load import __all__ as _load_all
from nestdesign.spec.params import ParamSpec, roots_from_hz
from nestdesign.spec.plant_blocks import *  # noqa: F401,F403
from nestdesign.spec.plant_blocks import __all__ as _plant_blocks_all
from nestdesign.spec.schema import *  # noqa: F401,F403
from nestdesign.spec.schema import __all__ as _schema_all

__all__ = [*_schema_all, *_load_all, *_compensators_all, *_plant_blocks_all, "roots_from_hz", "ParamSpec"]
