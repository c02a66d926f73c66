"""The paper's lab set-up: plant, controller and noise models and their constants (one home)."""

from __future__ import annotations

