"""Exception and warning tree of nestdesign.

Every exception raised on bad user input is a :class:`NestDesignError` and also subclasses the
builtin that describes the failure, so ``except ValueError`` keeps working for callers that do
not know nestdesign.  Messages name the file, line or key path, the value found and what was
expected.
"""

from __future__ import annotations

__all__ = [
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
