"""PNG output of figures: palette-reduced bytes, atomic files."""

from __future__ import annotations

import io
from pathlib import Path

from nestdesign.atomic import atomic_write_bytes
from nestdesign.report.plots.style import DPI, PNG_COLORS

__all__ = ["png_bytes", "save_figure"]


def png_bytes(fig, *, dpi: int = DPI, close: bool = True, colors: int | None = PNG_COLORS) -> bytes:
    """The figure as PNG bytes, reduced to an adaptive palette of ``colors``.

    Line figures have few distinct colours; the palette PNG is about a third of the size and looks
    the same.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    dpi : int
        Resolution.
    close : bool
        Close the figure once rendered.
    colors : int or None
        Palette size; None keeps full RGBA.

    Returns
    -------
    bytes
    """
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    if close:
        import matplotlib.pyplot as plt  # deferred: matplotlib loads only when drawing

        plt.close(fig)
    if colors is None:
        return buf.getvalue()
    from PIL import Image  # deferred: Pillow (matplotlib's dependency) loads only when drawing

    buf.seek(0)
    img = (
        Image.open(buf)
        .convert("RGB")
        .quantize(colors=colors, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    )
    out = io.BytesIO()
    img.save(out, format="PNG", optimize=True)
    return out.getvalue()


def save_figure(
    fig,
    path: str | Path,
    *,
    dpi: int = DPI,
    close: bool = True,
    colors: int | None = PNG_COLORS,
) -> Path:
    """Write a figure as a PNG file atomically.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or Path
        Destination file.
    dpi : int
        Resolution.
    close : bool
        Close the figure once written.
    colors : int or None
        Palette size (see :func:`png_bytes`); None keeps full RGBA.

    Returns
    -------
    Path
        The file written.
    """
    return atomic_write_bytes(path, png_bytes(fig, dpi=dpi, close=close, colors=colors))
