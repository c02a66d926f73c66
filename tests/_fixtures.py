"""Shared test helpers for the reader tests: fixture paths, the fixture model, real-data location."""

from __future__ import annotations

import importlib.util
from pathlib import Path

DATA = Path(__file__).resolve().parent / "data"
REALDATA = Path(__file__).resolve().parents[1].parent / "shared" / "realdata"

_spec = importlib.util.spec_from_file_location("_nd_make_fixtures", DATA / "make_fixtures.py")
fixtures = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fixtures)
