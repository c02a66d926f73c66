"""nestdesign: design and tune nested precision-pointing control loops.

One subpackage per stage, imports pointing one way (checked by import-linter, see
``pyproject.toml``)::

    errors, units, atomic, jsonio, provenance     plumbing
      < lti        zpk, sos, c2d, holds, stability, grids, spectra (functions of arrays)
      < models     the paper's lab models and constants
      < response, plant                           data: measured responses, fitted models
      < io         readers per instrument family, the CSV writer
      < fit        rational + delay fitting, coupling matrices, loop measurements
      < spec       pydantic schema, YAML loading, compensator and plant-block registries
      < analysis   loops, margins, goals, sampled-vs-continuous comparison, pointing budget
      < export     the design document, coefficient sets, fixed point, file formats
      < tuning     compile -> casadi / cvxpy -> verify
      < sim        multirate time-domain simulation
      < report     figures and the HTML report
      < pipeline, cli, commands                   orchestration only

The tuner's subpackage is ``nestdesign.tuning`` (not ``tune``) so that ``nestdesign.tune`` can
be a plain function; likewise the c2d module is ``nestdesign.lti.c2d`` and ``discretize`` the
function.  Public names are imported lazily so that ``import nestdesign`` stays fast and heavy
dependencies (casadi, cvxpy, matplotlib) load only when used.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from nestdesign._version import __version__
from nestdesign.errors import (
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
from nestdesign.response import FrequencyResponse

#: public name -> module that defines it (imported on first use)
_LAZY = {
    # readers
    "read_response": "nestdesign.io",
    "read_response_matrix": "nestdesign.io",
    "ResponseMatrix": "nestdesign.io",
    "register_reader": "nestdesign.io",
    "write_csv": "nestdesign.io",
    # loop measurements
    "open_loop_from_injection": "nestdesign.fit.loopmeas",
    "plant_from_open_loop": "nestdesign.fit.loopmeas",
    # lti
    "Zpk": "nestdesign.lti.zpk",
    "DiscreteController": "nestdesign.lti.discrete",
    "discretize": "nestdesign.lti.c2d",
    "zpk_to_sos": "nestdesign.lti.sos",
    "sos_response": "nestdesign.lti.sos",
    "loop_grid": "nestdesign.lti.grid",
    "feature_frequencies": "nestdesign.lti.grid",
    "Spectrum": "nestdesign.lti.spectra",
    "nsf": "nestdesign.lti.spectra",
    "lpsd": "nestdesign.lti.spectra",
    "welch_asd": "nestdesign.lti.spectra",
    "band_limited_rms": "nestdesign.lti.spectra",
    "DiscreteZpk": "nestdesign.lti.stability",
    "nyquist_encirclements": "nestdesign.lti.stability",
    "closed_loop_poles": "nestdesign.lti.stability",
    # fitting
    "fit_plant": "nestdesign.fit",
    "fit_coupling_matrix": "nestdesign.fit",
    "PlantModel": "nestdesign.plant",
    "load_plant": "nestdesign.plant",
    "CouplingMatrix": "nestdesign.plant",
    "load_coupling_matrix": "nestdesign.plant",
    # spec / analysis
    "load_spec": "nestdesign.spec",
    "Spec": "nestdesign.spec",
    "analyze": "nestdesign.analysis",
    "AnalysisResult": "nestdesign.analysis",
    "NestedSystem": "nestdesign.analysis",
    "Margins": "nestdesign.analysis",
    "compute_margins": "nestdesign.analysis",
    "sensitivity": "nestdesign.analysis",
    "complementary": "nestdesign.analysis",
    "sampled_loop_response": "nestdesign.analysis",
    "compare_loops": "nestdesign.analysis",
    # tuning / export / simulation
    "tune": "nestdesign.tuning",
    "TuningResult": "nestdesign.tuning",
    "quantise": "nestdesign.export",
    "check_quantised": "nestdesign.export",
    "write_coefficients": "nestdesign.export",
    "read_coefficients": "nestdesign.export",
    "Design": "nestdesign.export",
    "controllers": "nestdesign.export",
    "compensator_block": "nestdesign.export",
    "import_foton": "nestdesign.export",
    "simulate": "nestdesign.sim",
    "AxisSimConfig": "nestdesign.sim",
    "SimulationResult": "nestdesign.sim",
    "TtlCoefficients": "nestdesign.sim",
    "paper_axis_config": "nestdesign.sim",
    "JitterModel": "nestdesign.sim",
    "synthesize_jitter": "nestdesign.sim",
    "HexapodModel": "nestdesign.sim",
    # figures, reports, the whole chain
    "write_analysis_figures": "nestdesign.report.plots",
    "plot_bode": "nestdesign.report.plots",
    "plot_nyquist": "nestdesign.report.plots",
    "plot_sensitivity": "nestdesign.report.plots",
    "plot_pointing_budget": "nestdesign.report.plots",
    "plot_tuning_history": "nestdesign.report.plots",
    "plot_fit": "nestdesign.report.plots",
    "write_report": "nestdesign.report",
    "collect_inputs": "nestdesign.report",
    "assemble_inputs": "nestdesign.report",
    "run_pipeline": "nestdesign.pipeline",
}

if TYPE_CHECKING:  # editors and type checkers resolve the lazy names from here
    from nestdesign.analysis import (
        AnalysisResult,
        Margins,
        NestedSystem,
        analyze,
        compare_loops,
        complementary,
        compute_margins,
        sampled_loop_response,
        sensitivity,
    )
    from nestdesign.export import (
        Design,
        check_quantised,
        compensator_block,
        controllers,
        import_foton,
        quantise,
        read_coefficients,
        write_coefficients,
    )
    from nestdesign.fit import fit_coupling_matrix, fit_plant
    from nestdesign.fit.loopmeas import open_loop_from_injection, plant_from_open_loop
    from nestdesign.io import (
        ResponseMatrix,
        read_response,
        read_response_matrix,
        register_reader,
        write_csv,
    )
    from nestdesign.lti.c2d import discretize
    from nestdesign.lti.discrete import DiscreteController
    from nestdesign.lti.grid import feature_frequencies, loop_grid
    from nestdesign.lti.sos import sos_response, zpk_to_sos
    from nestdesign.lti.spectra import Spectrum, band_limited_rms, lpsd, nsf, welch_asd
    from nestdesign.lti.stability import DiscreteZpk, closed_loop_poles, nyquist_encirclements
    from nestdesign.lti.zpk import Zpk
    from nestdesign.pipeline import run_pipeline
    from nestdesign.plant import CouplingMatrix, PlantModel, load_coupling_matrix, load_plant
    from nestdesign.report import assemble_inputs, collect_inputs, write_report
    from nestdesign.report.plots import (
        plot_bode,
        plot_fit,
        plot_nyquist,
        plot_pointing_budget,
        plot_sensitivity,
        plot_tuning_history,
        write_analysis_figures,
    )
    from nestdesign.sim import (
        AxisSimConfig,
        HexapodModel,
        JitterModel,
        SimulationResult,
        TtlCoefficients,
        paper_axis_config,
        simulate,
        synthesize_jitter,
    )
    from nestdesign.spec import Spec, load_spec
    from nestdesign.tuning import TuningResult, tune

__all__ = [
    "__version__",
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
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'nestdesign' has no attribute {name!r}")
    value = getattr(importlib.import_module(mod), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
