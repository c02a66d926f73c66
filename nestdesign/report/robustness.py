"""Figures and the report section of a Monte-Carlo result (``montecarlo.json``, plain data).

* :func:`plot_bode_envelope` -- |L| and phase of one loop: nominal, the 5-95 % and min-max bands
  of the draws, and the raw measured data with its posterior-predictive band where there is some;
* :func:`plot_nyquist_envelope` -- the nominal and a sample of drawn open loops near -1;
* :func:`plot_histograms` -- PM, UGF and GM of every loop over the draws (nominal marked);
* :func:`plot_pointing_band` -- the pointing-error ASD per axis: nominal, 5-95 % band, mask.

Each takes ``ax=None`` (or axes) and returns the figure; :func:`write_montecarlo_figures` writes
PNGs (:func:`montecarlo_figures` renders them in memory); the report's HTML section is
:func:`nestdesign.report.html.robustness.robustness_section`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import numpy as np

from nestdesign.atomic import atomic_write_bytes
from nestdesign.report.plots.png import png_bytes

__all__ = ["plot_bode_envelope", "plot_nyquist_envelope", "plot_histograms", "plot_pointing_band",
           "montecarlo_figures", "write_montecarlo_figures"]


def _arr(x: Any) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in x], dtype=float)


def _db(x: Any) -> np.ndarray:
    with np.errstate(divide="ignore"):
        return 20 * np.log10(_arr(x))


def _axes(ax: Any, n: int, figsize: tuple[float, float], sharex: bool = True):
    import matplotlib.pyplot as plt  # deferred: matplotlib is only needed for figures

    if ax is None:
        fig, axs = plt.subplots(n, 1, figsize=figsize, sharex=sharex, squeeze=False)
        return fig, list(axs[:, 0])
    axs = list(np.atleast_1d(ax))
    return axs[0].figure, axs


def plot_bode_envelope(doc: Mapping[str, Any], loop: str, ax: Any = None):
    """Bode envelope of one loop's open loop over the draws."""
    e = doc["envelopes"][loop]
    fig, (am, ap) = _axes(ax, 2, (7, 5.5))
    f = _arr(e["f_hz"])
    am.fill_between(f, _db(e["mag_min"]), _db(e["mag_max"]), color="tab:blue", alpha=0.18, label="draws min-max")
    am.fill_between(f, _db(e["mag_q05"]), _db(e["mag_q95"]), color="tab:blue", alpha=0.4, label="draws 5-95 %")
    am.semilogx(f, _db(e["nominal_mag"]), color="k", lw=1.0, label="nominal")
    ap.fill_between(f, _arr(e["phase_deg_min"]), _arr(e["phase_deg_max"]), color="tab:blue", alpha=0.18)
    ap.fill_between(f, _arr(e["phase_deg_q05"]), _arr(e["phase_deg_q95"]), color="tab:blue", alpha=0.4)
    ap.semilogx(f, _arr(e["nominal_phase_deg"]), color="k", lw=1.0)
    raw = doc["envelopes"].get(f"{loop}@raw", {}).get("raw")
    if raw:
        rf = _arr(raw["f_hz"])
        pe = doc["envelopes"][f"{loop}@raw"]
        am.fill_between(rf, _db(pe["raw"]["predictive_mag_q01"]), _db(pe["raw"]["predictive_mag_q99"]),
                        color="tab:orange", alpha=0.25, label="predictive 1-99 % (draw + noise)")
        am.semilogx(rf, _db(raw["mag"]), ".", ms=2.5, color="tab:red", label="raw data")
        ap.semilogx(rf, _arr(raw["phase_deg"]), ".", ms=2.5, color="tab:red")
    am.axhline(0, color="0.5", lw=0.6)
    ap.axhline(-180, color="0.5", lw=0.6)
    am.set_ylabel("|L| [dB]")
    ap.set_ylabel("phase [deg]")
    ap.set_xlabel("frequency [Hz]")
    am.set_title(f"{loop}: open loop over {doc['n']} draws")
    am.legend(fontsize=7, loc="lower left")
    for a in (am, ap):
        a.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    return fig


def plot_nyquist_envelope(doc: Mapping[str, Any], loop: str, ax: Any = None):
    """Nyquist plot near -1: the nominal open loop and the sampled draws."""
    e = doc["envelopes"][loop]
    fig, (a,) = _axes(ax, 1, (5.5, 5.5))
    for s in e["samples"]:
        a.plot(_arr(s["re"]), _arr(s["im"]), color="tab:blue", lw=0.5, alpha=0.5)
    m = _arr(e["nominal_mag"])
    ph = np.radians(_arr(e["nominal_phase_deg"]))
    a.plot(m * np.cos(ph), m * np.sin(ph), color="k", lw=1.2, label="nominal")
    t = np.linspace(0, 2 * np.pi, 200)
    a.plot(np.cos(t), np.sin(t), color="0.6", lw=0.6)
    a.plot([-1], [0], "r+", ms=10)
    a.set_xlim(-2.5, 1.0)
    a.set_ylim(-2.0, 2.0)
    a.set_aspect("equal")
    a.set_xlabel("Re L")
    a.set_ylabel("Im L")
    a.set_title(f"{loop}: nominal and {len(e['samples'])} drawn open loops")
    a.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


_HIST = (("phase_margin_deg", "PM [deg]"), ("ugf_hz", "UGF [Hz]"), ("gain_margin_db", "GM [dB]"))


def plot_histograms(doc: Mapping[str, Any], ax: Any = None):
    """Histograms of PM, UGF and GM per loop over the draws (``doc["values"]``), nominal marked."""
    import matplotlib.pyplot as plt  # deferred: matplotlib is only needed for figures

    loops = list(doc["loops"])
    fig, axs = plt.subplots(len(loops), len(_HIST), figsize=(10, 2.3 * len(loops)), squeeze=False)
    for i, loop in enumerate(loops):
        for j, (metric, label) in enumerate(_HIST):
            a = axs[i, j]
            v = _arr(doc.get("values", {}).get(loop, {}).get(metric, []))
            v = v[np.isfinite(v)]
            if v.size:
                a.hist(v, bins=40, color="tab:blue", alpha=0.7)
            nom = doc["loops"][loop][metric]["nominal"]
            if nom is not None:
                a.axvline(nom, color="k", lw=1.0)
            a.set_title(f"{loop} {label}", fontsize=8)
            a.tick_params(labelsize=7)
    fig.tight_layout()
    return fig


def plot_pointing_band(doc: Mapping[str, Any], ax: Any = None):
    """Pointing-error ASD per axis over the draws with the mask."""
    bands = doc.get("pointing_bands") or {}
    fig, axs = _axes(ax, max(len(bands), 1), (7, 3.0 * max(len(bands), 1)))
    for a, (axis, b) in zip(axs, bands.items(), strict=False):  # a caller may pass more axes
        f = _arr(b["f_hz"])
        a.fill_between(f, _arr(b["q05"]), _arr(b["q95"]), color="tab:green", alpha=0.35, label="draws 5-95 %")
        a.loglog(f, _arr(b["max"]), color="tab:green", lw=0.6, ls=":", label="draws max")
        a.loglog(f, _arr(b["nominal"]), color="k", lw=1.0, label="nominal")
        a.loglog(f, _arr(b["mask"]), color="tab:red", lw=1.0, ls="--", label="mask")
        a.set_ylabel(f"{axis} pointing [rad/√Hz]")
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=7)
    axs[-1].set_xlabel("frequency [Hz]")
    fig.tight_layout()
    return fig


def montecarlo_figures(doc: Mapping[str, Any]) -> dict[str, bytes]:
    """PNG bytes by file name: ``mc_bode_<loop>.png``, ``mc_nyquist_<loop>.png``, ``mc_histograms.png``,
    ``mc_pointing_band.png``."""
    out = {}
    for loop in doc["loops"]:
        out[f"mc_bode_{loop}.png"] = png_bytes(plot_bode_envelope(doc, loop))
        out[f"mc_nyquist_{loop}.png"] = png_bytes(plot_nyquist_envelope(doc, loop))
    out["mc_histograms.png"] = png_bytes(plot_histograms(doc))
    if doc.get("pointing_bands"):
        out["mc_pointing_band.png"] = png_bytes(plot_pointing_band(doc))
    return out


def write_montecarlo_figures(doc: Mapping[str, Any], directory: str | Path) -> list[Path]:
    """Write :func:`montecarlo_figures` into ``directory``."""
    d = Path(directory)
    return [atomic_write_bytes(d / name, data) for name, data in montecarlo_figures(doc).items()]
