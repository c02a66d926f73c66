"""What a plant block may ask while one loop's chain is evaluated: the environment the plant-block
registry (:mod:`nestdesign.spec.plant_blocks`) hands to ``evaluate(block, f, env)``.

Kept apart from :class:`~nestdesign.analysis.loops.NestedSystem`, which builds one per block: a block
type sees this narrow interface (fitted models, raw data, inner closed loops), not the whole system.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from numpy.typing import NDArray

__all__ = ["ChainEnv"]


@dataclass(frozen=True)
class ChainEnv:
    """What a plant block may ask while one loop's chain is evaluated (plant-block registry env)."""

    system: Any  # the NestedSystem being evaluated
    lname: str
    index: int
    view: str
    source: str

    def plant_model(self, path: str) -> Any:
        """The fitted plant model (``PlantModel``) of ``path``."""
        return self.system.plant_model(path)

    def raw_response(self, path: str, f: NDArray) -> NDArray:
        """The raw measurement ``path`` on the frequencies ``f`` of the loop's chain."""
        return self.system._raw_on(path, f, self.lname, self.index)

    def inner_loop(self, loop: str, function: str, f: NDArray) -> NDArray:
        """``T`` or ``S`` (``function``) of the axis' inner loop ``loop`` on ``f``."""
        # an inner loop enters the raw view of an outer loop through its model when it has one:
        # its measurements cover its own band, not the outer loop's
        inner_name = f"{self.lname.partition('.')[0]}.{loop}"
        source = "model" if self.system.has_model_view(inner_name) else self.source
        inner = self.system.loop_response(inner_name, f, view=self.view, source=source)
        return inner.T if function == "T" else inner.S
