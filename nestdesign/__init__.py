"""nestdesign: design and tune nested precision-pointing control loops.

Public names are imported lazily so that ``import nestdesign`` stays fast and a sub-package's
heavy dependencies (casadi, cvxpy, matplotlib) load only when used.
"""

from __future__ import annotations

import importlib
from typing import Any

from ._version import __version__
from .errors import (
    AnalysisError,
    DataQualityWarning,
    DiscretizationWarning,
    ExportError,
    FitError,
    FitQualityWarning,
    MarginWarning,
    MeasurementFormatError,
    NestDesignError,
    NestDesignWarning,
    SimulationError,
    SpecError,
    TuningError,
)
from .response import FrequencyResponse

_LAZY = {
    # readers
    "read_response": "nestdesign.io",
    "read_response_matrix": "nestdesign.io",
    "ResponseMatrix": "nestdesign.io",
    "register_reader": "nestdesign.io",
    # loop measurements
    "open_loop_from_injection": "nestdesign.loopmeas",
    "plant_from_open_loop": "nestdesign.loopmeas",
    # zpk
    "Zpk": "nestdesign.zpk",
    # fitting
    "fit_plant": "nestdesign.fit",
    "fit_coupling_matrix": "nestdesign.fit",
    "PlantModel": "nestdesign.plant",
    "load_plant": "nestdesign.plant",
    "CouplingMatrix": "nestdesign.plant",
    "load_coupling_matrix": "nestdesign.plant",
    # spec / analysis
    "load_spec": "nestdesign.spec",
    "analyze": "nestdesign.analysis",
    "Margins": "nestdesign.margins",
    "compute_margins": "nestdesign.margins",
    "sensitivity": "nestdesign.margins",
    "complementary": "nestdesign.margins",
    "nyquist_encirclements": "nestdesign.margins",
    "closed_loop_poles": "nestdesign.margins",
    "DiscreteZpk": "nestdesign.margins",
    "loop_grid": "nestdesign.grid",
    "feature_frequencies": "nestdesign.grid",
    "AnalysisResult": "nestdesign.analysis",
    "NestedSystem": "nestdesign.loops",
    "Spec": "nestdesign.spec",
    # tuning / export / simulation
    "TuningResult": "nestdesign.tune",
    "DiscreteController": "nestdesign.discretize",
    "sampled_loop_response": "nestdesign.discretize",
    "compare_loops": "nestdesign.discretize",
    "zpk_to_sos": "nestdesign.sos",
    "sos_response": "nestdesign.sos",
    "quantise": "nestdesign.fixedpoint",
    "check_quantised": "nestdesign.fixedpoint",
    "write_coefficients": "nestdesign.export",
    "read_coefficients": "nestdesign.export",
    "AxisSimConfig": "nestdesign.simulate",
    "SimulationResult": "nestdesign.simulate",
    "TtlCoefficients": "nestdesign.simulate",
    "paper_axis_config": "nestdesign.simulate",
    "Spectrum": "nestdesign.spectra",
    "nsf": "nestdesign.spectra",
    "JitterModel": "nestdesign.jitter",
    "synthesize_jitter": "nestdesign.jitter",
    "HexapodModel": "nestdesign.hexapod",
    # figures, reports, the whole chain
    "write_analysis_figures": "nestdesign.plot",
    "plot_bode": "nestdesign.plot",
    "plot_nyquist": "nestdesign.plot",
    "plot_sensitivity": "nestdesign.plot",
    "plot_pointing_budget": "nestdesign.plot",
    "plot_tuning_history": "nestdesign.plot",
    "plot_fit": "nestdesign.plot_fit",
    "write_report": "nestdesign.report",
    "collect_inputs": "nestdesign.report",
    "assemble_inputs": "nestdesign.report",
    "run_pipeline": "nestdesign.pipeline",
    "lpsd": "nestdesign.spectra",
    "welch_asd": "nestdesign.spectra",
    "band_limited_rms": "nestdesign.spectra",
}

#: sub-modules that are also callable as the package's main function of the same name
_CALLABLE_MODULES = {"tune": "nestdesign.tune", "simulate": "nestdesign.simulate", "discretize": "nestdesign.discretize"}

__all__ = [
    "__version__",
    *_CALLABLE_MODULES,
    "FrequencyResponse",
    "NestDesignError",
    "MeasurementFormatError",
    "SpecError",
    "FitError",
    "AnalysisError",
    "TuningError",
    "ExportError",
    "SimulationError",
    "NestDesignWarning",
    "DataQualityWarning",
    "FitQualityWarning",
    "MarginWarning",
    "DiscretizationWarning",
    *_LAZY,
]


def __getattr__(name: str) -> Any:
    if name in _CALLABLE_MODULES:
        return importlib.import_module(_CALLABLE_MODULES[name])
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'nestdesign' has no attribute {name!r}")
    value = getattr(importlib.import_module(mod), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
