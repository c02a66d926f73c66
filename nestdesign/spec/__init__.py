"""The YAML spec: pydantic schema, loading (``+inherit``, ``--set``) and the block registries.

Modules: ``base`` (shared pydantic base, loop order), ``blocks`` (plant/compensator blocks,
tunables), ``goals`` (loop goals, tuner options), ``requirements`` (pointing, TTL, simulation
settings), ``schema`` (loops, axes, the ``Spec`` itself), ``load`` (YAML, ``+inherit``, ``--set``,
validation with the project's error wording), ``compensators`` (compensator block registry).
"""

from __future__ import annotations

from nestdesign.spec.compensators import *  # noqa: F401,F403
from nestdesign.spec.compensators import __all__ as _compensators_all
from nestdesign.spec.load import *  # noqa: F401,F403
from nestdesign.spec.load import __all__ as _load_all
from nestdesign.spec.schema import *  # noqa: F401,F403
from nestdesign.spec.schema import __all__ as _schema_all

__all__ = [*_schema_all, *_load_all, *_compensators_all]
