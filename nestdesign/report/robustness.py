"""Figures and the report section of a Monte-Carlo result (``montecarlo.json``, plain data).

* :func:`plot_bode_envelope` -- |L| and phase of one loop: nominal, the 5-95 % and min-max bands
  of the draws, and the raw measured data with its posterior-predictive band where there is some;
* :func:`plot_nyquist_envelope` -- the nominal and a sample of drawn open loops near -1;
* :func:`plot_histograms` -- PM, UGF and GM of every loop over the draws (nominal marked);
* :func:`plot_pointing_band` -- the pointing-error ASD per axis: nominal, 5-95 % band, mask.

Each takes ``ax=None`` (or axes) and returns the figure; :func:`write_montecarlo_figures` writes
PNGs; :func:`robustness_section` is the report's HTML section.
"""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from nestdesign.atomic import atomic_write_bytes

__all__ = ["plot_bode_envelope", "plot_nyquist_envelope", "plot_histograms", "plot_pointing_band",
           "write_montecarlo_figures", "robustness_section", "summary_rows"]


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
    for a, (axis, b) in zip(axs, bands.items()):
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


def _save(fig: Any, path: Path) -> Path:
    import io

    import matplotlib.pyplot as plt  # deferred: matplotlib is only needed for figures

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return atomic_write_bytes(path, buf.getvalue())


def write_montecarlo_figures(doc: Mapping[str, Any], directory: str | Path) -> list[Path]:
    """Write ``bode_<loop>.png``, ``nyquist_<loop>.png``, ``histograms.png`` and ``pointing_band.png``."""
    d = Path(directory)
    out = []
    for loop in doc["loops"]:
        out.append(_save(plot_bode_envelope(doc, loop), d / f"bode_{loop}.png"))
        out.append(_save(plot_nyquist_envelope(doc, loop), d / f"nyquist_{loop}.png"))
    out.append(_save(plot_histograms(doc), d / "histograms.png"))
    if doc.get("pointing_bands"):
        out.append(_save(plot_pointing_band(doc), d / "pointing_band.png"))
    return out


def _g(x: Any, fmt: str = ".4g") -> str:
    return "-" if x is None else format(x, fmt)


def summary_rows(doc: Mapping[str, Any]) -> list[list[str]]:
    """One row per loop and metric: nominal, median, q05, q95, worst (draw index)."""
    rows = []
    for loop, ms in doc["loops"].items():
        for metric in ("ugf_hz", "phase_margin_deg", "gain_margin_db", "modulus_margin", "disk_margin"):
            s = ms.get(metric)
            if s is None:
                continue
            w = s.get("worst") or {}
            rows.append([loop, metric, _g(s["nominal"]), _g(s["median"]), _g(s["q05"]), _g(s["q95"]),
                         f"{_g(w.get('value'))} (#{w.get('index')})" if w else "-"])
    return rows


def robustness_section(doc: Mapping[str, Any], figures: Mapping[str, str] | None = None,
                       nominal_doc: Mapping[str, Any] | None = None) -> str:
    """The report's robustness section (HTML); ``figures`` maps figure names to relative paths;
    ``nominal_doc`` (a second ``montecarlo.json``, e.g. of the nominal design) is shown beside."""
    y = doc["yield"]

    def yline(d: Mapping[str, Any], label: str) -> str:
        yy = d["yield"]
        return (f"<tr><td>{html.escape(label)}</td><td>{yy['value']:.3f}</td>"
                f"<td>[{yy['ci_low']:.3f}, {yy['ci_high']:.3f}]</td><td>{yy['k']}/{yy['n']}</td>"
                f"<td>{'yes' if d.get('nominal_hard_goals_met') else 'NO'}</td></tr>")

    parts = ["<section id='robustness'><h2>Robustness (Monte-Carlo)</h2>",
             f"<p>{doc['n']} plant draws (seed {doc['seed']}, {html.escape(str(doc['engine']))} on "
             f"{doc['workers']} workers). Yield = fraction of draws meeting every hard goal, with its "
             f"{int(100 * y['confidence'])} % {y['method']} interval.</p>",
             "<table><tr><th>design</th><th>yield</th><th>interval</th><th>draws</th>"
             "<th>nominal plant meets hard goals</th></tr>"]
    if nominal_doc is not None:
        parts.append(yline(nominal_doc, "nominal design"))
    parts.append(yline(doc, "this design"))
    parts.append("</table>")
    if doc.get("failed_goals"):
        parts.append("<p>Failed goals (draws): " + ", ".join(
            f"{html.escape(k)} {v}" for k, v in doc["failed_goals"].items()) + "</p>")
    parts.append("<table><tr><th>loop</th><th>metric</th><th>nominal</th><th>median</th><th>q05</th>"
                 "<th>q95</th><th>worst (draw)</th></tr>")
    for r in summary_rows(doc):
        parts.append("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>")
    parts.append("</table>")
    for name, rel in (figures or {}).items():
        parts.append(f"<figure><img src='{html.escape(rel)}' alt='{html.escape(name)}' style='max-width:100%'>"
                     f"<figcaption>{html.escape(name)}</figcaption></figure>")
    parts.append("</section>")
    return "\n".join(parts)
