"""Multi-input measurements: an N x M frequency-response matrix from one file (or response) per element."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Mapping, Union

import numpy as np
from numpy.typing import NDArray

from nestdesign.errors import MeasurementFormatError
from nestdesign.io.registry import read_response
from nestdesign.response import FrequencyResponse, Source
from nestdesign.lti.interp import interp_response

__all__ = ["ResponseMatrix", "read_response_matrix"]

Element = Union[str, Path, FrequencyResponse]


@dataclass(frozen=True, eq=False)
class ResponseMatrix:
    """An ``n_out x n_in`` frequency-response matrix on one grid.

    Attributes
    ----------
    f_hz : ndarray, shape (n_f,)
        Common frequency grid in Hz.
    h : ndarray, shape (n_f, n_out, n_in)
        ``h[k, i, j]`` is the response of output ``i`` to input ``j`` at ``f_hz[k]``.
    elements : dict
        ``(i, j) -> FrequencyResponse`` on ``f_hz`` (quality figures and provenance kept;
        interpolated when the matrix was assembled with ``interpolate=True``).
    interpolated : bool
        Whether any element was interpolated onto ``f_hz``.
    """

    f_hz: NDArray[np.float64]
    h: NDArray[np.complex128]
    elements: Mapping[tuple[int, int], FrequencyResponse] = field(default_factory=dict)
    interpolated: bool = False

    @property
    def shape(self) -> tuple[int, int]:
        """(n_out, n_in)."""
        return int(self.h.shape[1]), int(self.h.shape[2])

    def element(self, i: int, j: int) -> FrequencyResponse:
        """The (i, j) element as a :class:`FrequencyResponse` on the common grid."""
        try:
            return self.elements[(i, j)]
        except KeyError:
            raise KeyError(f"no element ({i}, {j}) in a {self.shape[0]}x{self.shape[1]} matrix") from None

    def source(self, i: int, j: int) -> Source | None:
        """Provenance of element (i, j)."""
        return self.element(i, j).source

    def relative_sigma(self, i: int, j: int) -> NDArray[np.float64] | None:
        """Per-point relative 1-sigma error of element (i, j) where the file gave a quality figure."""
        return self.element(i, j).relative_sigma()

    def at(self, k: int) -> NDArray[np.complex128]:
        """The ``n_out x n_in`` matrix at grid point ``k``."""
        return self.h[k]


def _load(key: tuple[int, int], item: Element) -> FrequencyResponse:
    if isinstance(item, FrequencyResponse):
        return item
    if isinstance(item, (str, Path)):

        return read_response(item)
    raise MeasurementFormatError(
        f"read_response_matrix: element {key}: expected a path or FrequencyResponse, "
        f"found {type(item).__name__}"
    )


def _label(r: FrequencyResponse) -> str:
    return r.source.path if r.source else (r.name or "<response>")


def _interp(r: FrequencyResponse, f_new: NDArray[np.float64]) -> FrequencyResponse:
    """Interpolate in log f: log-magnitude and unwrapped phase linearly; quality linearly."""
    x, xn = np.log(r.f_hz), np.log(f_new)
    h = interp_response(r.f_hz, r.h, f_new)

    def q(a):
        return None if a is None else np.interp(xn, x, a)

    meta = dict(r.metadata)
    meta["interpolated_from_points"] = r.n_points
    return replace(
        r,
        f_hz=f_new,
        h=h,
        coherence=q(r.coherence),
        variance=q(r.variance),
        normalized_variance=q(r.normalized_variance),
        normalized_variance_channels=tuple(q(c) for c in r.normalized_variance_channels),
        metadata=meta,
    )


def read_response_matrix(
    elements: Mapping[tuple[int, int], Element], *, interpolate: bool = False
) -> ResponseMatrix:
    """Assemble a frequency-response matrix from one measurement per element.

    Parameters
    ----------
    elements : mapping
        ``{(i, j): path_or_response}`` with 0-based output ``i`` and input ``j``; the keys must
        fill a full rectangle (e.g. the four of a 2x2).
    interpolate : bool, optional
        ``False`` (default): every element must share one grid exactly (relative tolerance
        1e-9).  ``True``: interpolate every element onto the grid of element ``(0, 0)``
        restricted to the overlap of all elements, in log-frequency, log-magnitude and
        unwrapped phase (quality figures linearly).

    Returns
    -------
    ResponseMatrix

    Raises
    ------
    MeasurementFormatError
        Missing or malformed keys, unreadable files, grids that differ (without
        ``interpolate``), or grids that do not overlap.
    """
    if not isinstance(elements, Mapping) or not elements:
        raise MeasurementFormatError("read_response_matrix: expected a non-empty {(i, j): path} mapping")
    keys = list(elements)
    for k in keys:
        if not (isinstance(k, tuple) and len(k) == 2 and all(isinstance(v, (int, np.integer)) and v >= 0 for v in k)):
            raise MeasurementFormatError(f"read_response_matrix: key {k!r} is not a (row, column) pair of indices >= 0")
    n_out = max(k[0] for k in keys) + 1
    n_in = max(k[1] for k in keys) + 1
    missing = [(i, j) for i in range(n_out) for j in range(n_in) if (i, j) not in elements]
    if missing:
        raise MeasurementFormatError(
            f"read_response_matrix: a {n_out}x{n_in} matrix needs every element; missing {missing}"
        )
    resp = {k: _load(k, elements[k]) for k in sorted(keys)}
    ref = resp[(0, 0)]
    if not interpolate:
        for k, r in resp.items():
            same = r.n_points == ref.n_points and np.allclose(r.f_hz, ref.f_hz, rtol=1e-9, atol=0)
            if not same:
                where = _first_difference(ref.f_hz, r.f_hz)
                raise MeasurementFormatError(
                    f"{_label(r)}: element {k} is not on the grid of element (0, 0) "
                    f"({_label(ref)}): {where}; pass interpolate=True to interpolate onto the overlap"
                )
        grid = ref.f_hz
        out = resp
    else:
        lo = max(r.f_hz[0] for r in resp.values())
        hi = min(r.f_hz[-1] for r in resp.values())
        grid = ref.f_hz[(ref.f_hz >= lo) & (ref.f_hz <= hi)]
        if grid.size < 2:
            spans = {k: (float(r.f_hz[0]), float(r.f_hz[-1])) for k, r in resp.items()}
            raise MeasurementFormatError(
                f"read_response_matrix: the element grids do not overlap in two or more points "
                f"of element (0, 0); spans in Hz: {spans}"
            )
        out = {k: _onto(r, grid) for k, r in resp.items()}
    h = np.empty((grid.size, n_out, n_in), dtype=complex)
    for (i, j), r in out.items():
        h[:, i, j] = r.h
    return ResponseMatrix(f_hz=np.array(grid), h=h, elements=out, interpolated=bool(interpolate))


def _onto(r: FrequencyResponse, grid: NDArray[np.float64]) -> FrequencyResponse:
    b = r.band(grid[0], grid[-1])
    if b.n_points == grid.size and np.allclose(b.f_hz, grid, rtol=1e-12, atol=0):
        return b
    return _interp(r, grid)


def _first_difference(a: NDArray, b: NDArray) -> str:
    if a.size != b.size:
        return f"{b.size} points vs {a.size}"
    k = int(np.flatnonzero(~np.isclose(a, b, rtol=1e-9, atol=0))[0])
    return f"point {k} is {b[k]!r} Hz vs {a[k]!r} Hz"
