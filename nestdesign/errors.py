"""Exception and warning tree of nestdesign.

Every exception raised on bad user input is a :class:`NestDesignError` and also subclasses the
builtin that describes the failure, so ``except ValueError`` keeps working for callers that do
not know nestdesign.  Messages name the file, line or key path, the value found and what was
expected.
"""

from __future__ import annotations

import re
from contextlib import contextmanager
from typing import Iterator

__all__ = [
    "error_context",
    "NestDesignError",
    "MeasurementFormatError",
    "SpecError",
    "FitError",
    "AnalysisError",
    "TuningError",
    "ExportError",
    "SimulationError",
    "OutputError",
    "NestDesignWarning",
    "DataQualityWarning",
    "FitQualityWarning",
    "MarginWarning",
    "DiscretizationWarning",
    "SpecDeprecationWarning",
]


class NestDesignError(Exception):
    """Base class of every error nestdesign raises on purpose."""


class MeasurementFormatError(NestDesignError, ValueError):
    """A measurement file could not be read: the message names the file and what was wrong."""


class SpecError(NestDesignError, ValueError):
    """A spec is invalid: the message reads ``file: key.path: what was expected``."""


class FitError(NestDesignError, RuntimeError):
    """No model of the allowed class fits the data (or the fit settings are contradictory)."""


class AnalysisError(NestDesignError, ValueError):
    """A loop cannot be analysed (e.g. the frequency grid misses the band that is needed)."""


class TuningError(NestDesignError, RuntimeError):
    """The tuner could not produce a design; the message names the binding goals."""


class ExportError(NestDesignError, RuntimeError):
    """A discretised / quantised controller violates the user's limits, or a file can't be written."""


class OutputError(NestDesignError, FileExistsError):
    """An output path nestdesign may not write: a file where a folder goes, or a folder holding
    files nestdesign did not write."""


class SimulationError(NestDesignError, RuntimeError):
    """A time-domain simulation cannot be set up or ran unstable."""


class NestDesignWarning(UserWarning):
    """Base class of legal-but-suspect results; the message names the value."""


class DataQualityWarning(NestDesignWarning):
    """Rows were dropped, or quality figures (coherence, variance) are poor."""


class FitQualityWarning(NestDesignWarning):
    """A fit did not reach the noise floor (chi2 per degree of freedom named in the message)."""


class MarginWarning(NestDesignWarning):
    """A margin is met only barely, or model and raw data disagree."""


class DiscretizationWarning(NestDesignWarning):
    """The discrete controller departs from the continuous design beyond a threshold."""


class SpecDeprecationWarning(NestDesignWarning, DeprecationWarning):
    """A spec uses a form that still works but will go (the message names the new form)."""


#: a message that starts with a spec key path (``axes.h.dws.plant.0: ...``) already locates itself
_KEY_FIRST = re.compile(r"(axes|matrices|requirements|tuning|simulation)(\.[\w\-\[\]]+)*: ")


def _located(msg: str, file: str, key: str) -> str:
    """``msg`` naming ``file`` and ``key`` (unchanged when it already starts with both)."""
    where = f"{file}: {key}" if key else file
    if msg.startswith(where):
        return msg
    if file and msg.startswith(f"{file}: "):
        rest = msg[len(file) + 2:]
        return msg if _KEY_FIRST.match(rest) else f"{where}: {rest}"
    if _KEY_FIRST.match(msg):  # the raising code named the key; add the file
        return f"{file}: {msg}"
    return f"{where}: {msg}"


@contextmanager
def error_context(file: str | None, key: str = "") -> Iterator[None]:
    """Make every :class:`NestDesignError` raised inside name ``file: key``.

    Errors raised deep in analysis, tuning or export (a discretisation, a goal check, a block's
    response) do not know which spec file and key they concern; the caller that does wraps the
    work in this context.  The message is rewritten in place (type, attributes and traceback
    kept): ``file: key: message``, unless it already starts with that (an inner context or the
    raising code named a deeper key, which is kept).

    Parameters
    ----------
    file : str or None
        The spec file (``Spec.source_path``); ``None`` or ``""`` names ``spec``.
    key : str
        Dotted key path in the spec, e.g. ``axes.h.dws.compensator.1`` (may be empty).
    """
    try:
        yield
    except NestDesignError as exc:
        msg = str(exc.args[0]) if exc.args else ""
        exc.args = (_located(msg, file or "spec", key), *exc.args[1:])
        raise
