"""Every figure of a report, rendered to PNG bytes keyed by file name."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from nestdesign.errors import NestDesignError
from nestdesign.fit.weights import data_weights
from nestdesign.report.inputs import ReportInputs
from nestdesign.report.plots.budget import plot_pointing_comparison
from nestdesign.report.plots.figures import loop_figures
from nestdesign.report.plots.fit import plot_fit
from nestdesign.report.plots.history import plot_tuning_history
from nestdesign.report.plots.png import png_bytes
from nestdesign.report.robustness import montecarlo_figures
from nestdesign.report.summary import tuning_history

__all__ = ["render_figures", "with_residuals"]


def with_residuals(model, measurement):
    """The model with its fit residuals restored when it was loaded from YAML (which keeps no arrays).

    ``residual = log(H_model / H_data)`` on the model's fit band, ``sigma`` from the same weighting
    kind the fit recorded (:func:`nestdesign.fit.weights.data_weights`).  Returns the model unchanged
    when it already has them, has no statistics, or the weights were user-given arrays.

    Parameters
    ----------
    model : PlantModel
        The fitted model.
    measurement : FrequencyResponse
        The data it was fitted to.

    Returns
    -------
    PlantModel
    """
    st = model.stats
    if st is None or st.residual is not None or st.weights == "user":
        return model
    resp = measurement.band(*model.band_hz) if model.band_hz else measurement
    try:
        # the floor and outlier handling the fit recorded (none in files older than issue 12)
        sigma = data_weights(resp, st.weights, floor=st.systematic_floor,
                             outliers=bool(st.deweighted)).sigma
    except NestDesignError:
        return model
    residual = np.log(model.response(resp.f_hz) / resp.h)
    return replace(model, stats=replace(st, f_hz=resp.f_hz.copy(), residual=residual, sigma=sigma))


def _fit_figure(model, measurement):
    """The data-vs-fit figure of :mod:`nestdesign.report.plots.fit`."""
    return plot_fit(measurement, with_residuals(model, measurement))


def render_figures(inputs: ReportInputs) -> dict[str, bytes]:
    """Every figure of the report as PNG bytes, keyed by file name (ordered as shown).

    Parameters
    ----------
    inputs : ReportInputs
        Loaded results; a fit figure that cannot be drawn is noted in ``inputs.notes``.

    Returns
    -------
    dict
        File name -> PNG bytes.
    """
    figs: dict[str, Any] = {}
    for lname, la in inputs.analysis.loops.items():
        for kind, fig in loop_figures(la, goals=inputs.spec.loop(lname).goals).items():
            figs[f"{lname}.{kind}.png"] = fig
    for axis, pb in inputs.analysis.pointing.items():
        figs[f"pointing.{axis}.png"] = plot_pointing_comparison(pb, inputs.fsm_only.get(axis))
    history = tuning_history(inputs.design)
    if history:
        figs["tuning-history.png"] = plot_tuning_history(history)
    for path, model in inputs.plants.items():
        meas = inputs.measurements.get(path)
        if meas is not None:
            try:
                fig = _fit_figure(model, meas)
            except (NestDesignError, ValueError) as exc:  # an optional figure never sinks the report
                inputs.notes.append(f"plant {path}: fit figure not drawn ({exc})")
                fig = None
            if fig is not None:
                figs[f"plant.{Path(path).stem}.png"] = fig
    out = {name: png_bytes(fig) for name, fig in figs.items()}
    if inputs.montecarlo is not None:
        out.update(montecarlo_figures(inputs.montecarlo))
    out.update(inputs.simulation_figures)  # drawn by `nestdesign simulate`, embedded as written
    return out
