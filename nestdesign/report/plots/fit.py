"""Fit figure: data and model (magnitude, phase), normalised residuals with the expected noise
band, and the per-point quality column (the sigma the fit used).

The data's phase is drawn *relative to the model*: model phase plus the data-model phase
difference wrapped to +-180 deg, so noisy dips cannot slip whole cycles and make a small error
look like 1500 deg.  Points the fit de-weighted are drawn as open red markers; the verdict and
the worst band are in the title."""

from __future__ import annotations

import numpy as np

from nestdesign.plant import PlantModel
from nestdesign.response import FrequencyResponse
from nestdesign.units import mag_to_db, rad_to_deg, unwrap_rad

__all__ = ["plot_fit"]


def plot_fit(resp: FrequencyResponse, model: PlantModel, *, fig=None, title: str | None = None):
    """Four stacked panels sharing the frequency axis; returns the matplotlib figure.

    Panels: |H| in dB (data points, model line); phase in degrees (unwrapped, model offset to
    the data by a multiple of 360); residual ``log(H_model/H_data)/sigma`` of log-magnitude and
    phase with the +-1 and +-3 sigma bands; the quality column sigma (relative, per quadrature).

    Parameters
    ----------
    resp : FrequencyResponse
        The measured data.
    model : PlantModel
        The fitted model (with residuals for the residual panels).
    fig : matplotlib.figure.Figure, optional
        Figure to draw into (its axes are created).
    title : str, optional
        Title (default: the model name or the data file).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt  # deferred: matplotlib loads only when drawing

    if fig is None:
        fig = plt.figure(figsize=(8.0, 9.0))
    axes = fig.subplots(4, 1, sharex=True, gridspec_kw={"height_ratios": [3, 2, 2, 1.2]})
    f = resp.f_hz
    fm = np.geomspace(f[0], f[-1], 2000)
    hm = model.response(fm)
    st = model.stats
    dw = np.zeros(f.size, bool)
    if st is not None and st.deweighted:
        for d in st.deweighted:
            dw |= np.isclose(f, d["f_hz"], rtol=1e-9)
    ax = axes[0]
    ax.semilogx(f[~dw], mag_to_db(resp.h[~dw]), ".", ms=3, label="data")
    if dw.any():
        ax.semilogx(f[dw], mag_to_db(resp.h[dw]), "o", ms=5, mfc="none", mec="tab:red",
                    label="de-weighted")
    ax.semilogx(fm, mag_to_db(hm), "-", lw=1.2, label="model")
    ax.set_ylabel("|H| [dB]")
    ax.legend(loc="best", fontsize=8)
    ph_m = rad_to_deg(unwrap_rad(np.angle(hm)))
    ph_m_at = np.interp(np.log(f), np.log(fm), ph_m)
    h_at = model.response(f)
    ph_d = ph_m_at + rad_to_deg(np.angle(resp.h / h_at))  # data relative to the model
    axes[1].semilogx(f[~dw], ph_d[~dw], ".", ms=3)
    if dw.any():
        axes[1].semilogx(f[dw], ph_d[dw], "o", ms=5, mfc="none", mec="tab:red")
    axes[1].semilogx(fm, ph_m, "-", lw=1.2)
    axes[1].set_ylabel("phase [deg]\n(data rel. to model)")
    ax = axes[2]
    if st is not None and st.residual is not None and st.f_hz is not None:
        r = st.residual / st.sigma
        ax.semilogx(st.f_hz, r.real, ".", ms=3, label="log-magnitude")
        ax.semilogx(st.f_hz, r.imag, ".", ms=3, label="phase (wrapped)")
        for k, a in ((1, 0.25), (3, 0.1)):
            ax.fill_between(st.f_hz, -k, k, color="grey", alpha=a, lw=0)
        ax.legend(loc="best", fontsize=8)
        axes[3].loglog(st.f_hz, st.sigma, "-", lw=1)
        axes[3].set_ylabel(f"sigma ({st.weights})")
        label = (f"chi2/dof = {st.chi2_dof:.3g}, whiteness z = {st.whiteness_z:.2f}, "
                 f"noise floor {'reached' if st.reached_noise_floor else 'NOT reached'}")
        ax.set_title(label, fontsize=9)
        if st.worst_band_hz is not None:
            for a in axes[:3]:
                a.axvspan(*st.worst_band_hz, color="tab:red", alpha=0.08, lw=0)
    ax.set_ylabel("residual / sigma")
    axes[3].set_xlabel("frequency [Hz]")
    if title is None:
        title = model.name or (resp.source.path if resp.source else "fit")
        if st is not None and st.verdict_detail:
            detail = st.verdict_detail.split(" (chi2/dof")[0]
            n_rhp = int(np.sum(model.poles.real > 0))
            if n_rhp:
                detail += f"; {n_rhp} right-half-plane pole(s)"
            title = f"{title}\n{detail.upper() if st.verdict == 'failed' else detail}"
    fig.suptitle(title, fontsize=10)
    for a in axes:
        a.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    return fig
