"""The YAML spec: pydantic schema, loading (``+inherit``, ``--set``) and the block registries."""

from __future__ import annotations

from nestdesign.spec.compensators import *  # noqa: F401,F403
from nestdesign.spec.compensators import __all__ as _compensators_all
from nestdesign.spec.schema import *  # noqa: F401,F403
from nestdesign.spec.schema import __all__ as _schema_all

__all__ = [*_schema_all, *_compensators_all]
