"""Bode plot of raw measured responses (no model): what ``nestdesign inspect --plot`` draws."""

from __future__ import annotations

from typing import Sequence

from nestdesign.response import FrequencyResponse

__all__ = ["bode_raw"]


def bode_raw(responses: Sequence[FrequencyResponse], *, labels: Sequence[str] | None = None, axes=None):
    """Draw magnitude (dB) and unwrapped phase (deg) of each response against log frequency.

    Parameters
    ----------
    responses : sequence of FrequencyResponse
        The data to draw, one line each.
    labels : sequence of str, optional
        Legend entries (default: the response name or file name).
    axes : pair of matplotlib Axes, optional
        (magnitude, phase) axes to draw into; a new figure is made when omitted.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt  # deferred: matplotlib loads only when drawing

    if axes is None:
        fig, (ax_m, ax_p) = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    else:
        ax_m, ax_p = axes
        fig = ax_m.figure
    for k, r in enumerate(responses):
        if labels is not None:
            lab = labels[k]
        else:
            lab = r.name or (r.source.path.rsplit("/", 1)[-1] if r.source else f"response {k}")
        ax_m.semilogx(r.f_hz, r.mag_db, ".-", ms=3, lw=0.8, label=lab)
        ax_p.semilogx(r.f_hz, r.phase_deg, ".-", ms=3, lw=0.8, label=lab)
    ax_m.set_ylabel("magnitude [dB]")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("frequency [Hz]")
    for ax in (ax_m, ax_p):
        ax.grid(True, which="both", alpha=0.3)
    if len(responses):
        ax_m.legend(fontsize="small")
    ax_m.set_title("raw measured data")
    fig.tight_layout()
    return fig
