"""Measured (or computed) frequency responses: frozen, validated data and nothing else.

A :class:`FrequencyResponse` holds complex samples ``h`` on a strictly increasing frequency grid
``f_hz`` (Hz, > 0), optional per-point quality figures, the number of averages when known, the
header fields of the file it came from and its provenance (path and sha256).

Quality figures are named for what they are:

``coherence``
    magnitude-squared coherence gamma^2 in [0, 1] (FFT-group measurements, generic CSV files);
``variance``
    absolute variance of ``h`` (|delta h|^2), when a tool exports it;
``normalized_variance``
    relative variance |delta h|^2 / |h|^2 per point, when a tool exports one;
``normalized_variance_channels``
    the SR785 swept-sine "Normalized Variance" columns, kept verbatim, one per channel.  The
    instrument's figure is near 1 for a high signal-to-noise ratio and near 0 for a poor one
    (SR785 manual, swept-sine measurements), so it is *not* a relative variance: it is shown by
    ``inspect`` and plotted, but not used as a fit weight.

CSV format written by :func:`nestdesign.io.write_csv` (and read back by
:func:`nestdesign.io.read_response` with its generic reader)::

    # nestdesign-frequency-response: 1
    # averages: 10
    # source_path: /path/to/original.txt
    # source_sha256: 0123...
    # meta.<key>: <value>                 (one line per metadata entry, JSON-encoded value)
    freq_hz,re,im[,coherence][,variance][,normalized_variance][,normalized_variance_1,...]
    1.0000000000000000e+00,...
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.errors import MeasurementFormatError
from nestdesign.provenance import sha256_of
from nestdesign.units import TWO_PI, mag_to_db, rad_to_deg, unwrap_rad

__all__ = ["FrequencyResponse", "Source", "sha256_of"]

CSV_SCHEMA = "nestdesign-frequency-response"
CSV_SCHEMA_VERSION = 1


@dataclass(frozen=True)
class Source:
    """Provenance of a response: the file(s) it was read from and their sha256 digests."""

    path: str
    sha256: str
    extra_paths: tuple[str, ...] = ()
    extra_sha256: tuple[str, ...] = ()

    @classmethod
    def from_path(cls, path: str | Path, *extra: str | Path) -> "Source":
        """Build a source record by hashing ``path`` (and companion files such as a ``.par``)."""
        return cls(
            path=str(path),
            sha256=sha256_of(path),
            extra_paths=tuple(str(p) for p in extra),
            extra_sha256=tuple(sha256_of(p) for p in extra),
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form for JSON/YAML outputs."""
        d: dict[str, Any] = {"path": self.path, "sha256": self.sha256}
        if self.extra_paths:
            d["extra_paths"] = list(self.extra_paths)
            d["extra_sha256"] = list(self.extra_sha256)
        return d


def _ro(a: NDArray) -> NDArray:
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class FrequencyResponse:
    """A complex frequency response on a strictly increasing grid in Hz.

    Parameters
    ----------
    f_hz : array_like of float
        Frequencies in Hz, finite, > 0, strictly increasing.
    h : array_like of complex
        Response samples (finite), same length as ``f_hz``.
    coherence : array_like of float, optional
        Magnitude-squared coherence in [0, 1] per point.
    variance : array_like of float, optional
        Absolute variance of ``h`` per point (>= 0).
    normalized_variance : array_like of float, optional
        Relative (normalized) variance of ``h`` per point (>= 0), e.g. the SR785 swept-sine figure.
    normalized_variance_channels : tuple of arrays, optional
        The per-channel SR785 "Normalized Variance" columns a file held (kept verbatim; near 1 is
        a good point).
    averages : int, optional
        Number of averages (or integration cycles) behind each point, when known.
    metadata : mapping, optional
        Header fields of the source file.
    source : Source, optional
        Provenance (path and sha256).
    name : str, optional
        A short label for tables and plots.

    Raises
    ------
    MeasurementFormatError
        If any array is malformed; the message names ``source.path`` when known.
    """

    f_hz: NDArray[np.float64]
    h: NDArray[np.complex128]
    coherence: NDArray[np.float64] | None = None
    variance: NDArray[np.float64] | None = None
    normalized_variance: NDArray[np.float64] | None = None
    normalized_variance_channels: tuple[NDArray[np.float64], ...] = ()
    averages: int | None = None
    metadata: Mapping[str, Any] = field(default_factory=dict)
    source: Source | None = None
    name: str = ""

    def __post_init__(self) -> None:
        where = f"{self.source.path}: " if self.source else ""

        def fail(msg: str) -> None:
            raise MeasurementFormatError(f"{where}{msg}")

        try:
            f = np.asarray(self.f_hz, dtype=float).reshape(-1)
            h = np.asarray(self.h, dtype=complex).reshape(-1)
        except (TypeError, ValueError) as exc:
            fail(f"frequency/response arrays are not numeric ({exc})")
        if f.size == 0:
            fail("no data points")
        if f.shape != h.shape:
            fail(f"f_hz has {f.size} points but h has {h.size}")
        if not np.all(np.isfinite(f)):
            fail(f"non-finite frequency at index {int(np.flatnonzero(~np.isfinite(f))[0])}")
        if np.any(f <= 0):
            i = int(np.flatnonzero(f <= 0)[0])
            fail(f"frequency must be > 0 Hz, found {float(f[i])!r} at index {i}")
        if f.size > 1 and np.any(np.diff(f) <= 0):
            i = int(np.flatnonzero(np.diff(f) <= 0)[0])
            fail(
                f"frequencies must be strictly increasing: {float(f[i])!r} Hz at index {i} is followed "
                f"by {float(f[i + 1])!r} Hz"
            )
        if not np.all(np.isfinite(h)):
            i = int(np.flatnonzero(~np.isfinite(h))[0])
            fail(f"non-finite response {complex(h[i])!r} at {float(f[i])!r} Hz (index {i})")
        object.__setattr__(self, "f_hz", _ro(f))
        object.__setattr__(self, "h", _ro(h))

        def quality(name: str, arr: Any, lo: float, hi: float | None) -> NDArray | None:
            if arr is None:
                return None
            try:
                a = np.asarray(arr, dtype=float).reshape(-1)
            except (TypeError, ValueError):
                fail(f"{name} is not numeric")
            if a.shape != f.shape:
                fail(f"{name} has {a.size} points but f_hz has {f.size}")
            bad = ~np.isfinite(a) | (a < lo) | ((a > hi) if hi is not None else False)
            if np.any(bad):
                i = int(np.flatnonzero(bad)[0])
                rng = f"[{lo}, {hi}]" if hi is not None else f">= {lo}"
                fail(f"{name} must be finite and in {rng}, found {float(a[i])!r} at {float(f[i])!r} Hz")
            return _ro(a)

        object.__setattr__(self, "coherence", quality("coherence", self.coherence, 0.0, 1.0))
        object.__setattr__(self, "variance", quality("variance", self.variance, 0.0, None))
        object.__setattr__(
            self,
            "normalized_variance",
            quality("normalized_variance", self.normalized_variance, 0.0, None),
        )
        chans = tuple(
            quality(f"normalized_variance_channels[{k}]", c, 0.0, None)
            for k, c in enumerate(self.normalized_variance_channels)
        )
        object.__setattr__(self, "normalized_variance_channels", chans)
        if self.averages is not None:
            try:
                n = int(self.averages)
            except (TypeError, ValueError):
                fail(f"averages must be a positive integer, found {self.averages!r}")
            if n < 1 or n != self.averages:
                fail(f"averages must be a positive integer, found {self.averages!r}")
            object.__setattr__(self, "averages", n)
        object.__setattr__(self, "metadata", dict(self.metadata))

    # ------------------------------------------------------------------ derived views
    @property
    def n_points(self) -> int:
        """Number of frequency points."""
        return int(self.f_hz.size)

    def __len__(self) -> int:
        return self.n_points

    @property
    def w_rad_s(self) -> NDArray[np.float64]:
        """Angular frequencies in rad/s."""
        return TWO_PI * self.f_hz

    @property
    def mag(self) -> NDArray[np.float64]:
        """Linear magnitude |h|."""
        return np.abs(self.h)

    @property
    def mag_db(self) -> NDArray[np.float64]:
        """Magnitude in dB (20 log10 |h|)."""
        return mag_to_db(self.h)

    @property
    def phase_rad(self) -> NDArray[np.float64]:
        """Unwrapped phase in radians (starting within (-pi, pi])."""
        return unwrap_rad(np.angle(self.h))

    @property
    def phase_deg(self) -> NDArray[np.float64]:
        """Unwrapped phase in degrees (starting within (-180, 180])."""
        return rad_to_deg(self.phase_rad)

    @property
    def band_hz(self) -> tuple[float, float]:
        """(first, last) frequency in Hz."""
        return float(self.f_hz[0]), float(self.f_hz[-1])

    def relative_sigma(self) -> NDArray[np.float64] | None:
        """Per-point 1-sigma relative error of ``h`` from the quality figures, or ``None``.

        Uses, in this order: ``variance`` (sigma = sqrt(var)/|h|), ``normalized_variance``
        (sigma = sqrt(nv)), ``coherence`` with ``averages`` (Bendat & Piersol,
        sigma = sqrt((1 - g2) / (2 n g2))).
        """
        if self.variance is not None:
            with np.errstate(divide="ignore"):
                return np.sqrt(self.variance) / np.maximum(np.abs(self.h), 1e-300)
        if self.normalized_variance is not None:
            return np.sqrt(self.normalized_variance)
        if self.coherence is not None and self.averages is not None:
            g2 = np.clip(self.coherence, 1e-12, 1.0)
            return np.sqrt((1.0 - g2) / (2.0 * self.averages * g2))
        return None

    # ------------------------------------------------------------------ transformations
    def _take(self, idx: NDArray) -> "FrequencyResponse":
        def pick(a: NDArray | None) -> NDArray | None:
            return None if a is None else a[idx]

        return replace(
            self,
            f_hz=self.f_hz[idx],
            h=self.h[idx],
            coherence=pick(self.coherence),
            variance=pick(self.variance),
            normalized_variance=pick(self.normalized_variance),
            normalized_variance_channels=tuple(c[idx] for c in self.normalized_variance_channels),
        )

    def band(self, fmin_hz: float | None = None, fmax_hz: float | None = None) -> "FrequencyResponse":
        """Return the points with ``fmin_hz <= f <= fmax_hz`` (either bound may be ``None``).

        Raises
        ------
        MeasurementFormatError
            If the band holds no point.
        """
        lo = -np.inf if fmin_hz is None else float(fmin_hz)
        hi = np.inf if fmax_hz is None else float(fmax_hz)
        if lo > hi:
            raise MeasurementFormatError(
                f"{self._label()}: band lower edge {lo} Hz is above upper edge {hi} Hz"
            )
        idx = np.flatnonzero((self.f_hz >= lo) & (self.f_hz <= hi))
        if idx.size == 0:
            raise MeasurementFormatError(
                f"{self._label()}: no points in band [{lo}, {hi}] Hz "
                f"(data span {self.f_hz[0]:.6g}-{self.f_hz[-1]:.6g} Hz)"
            )
        return self._take(idx)

    def mask(self, keep: ArrayLike) -> "FrequencyResponse":
        """Return the points where the boolean array ``keep`` is true."""
        keep = np.asarray(keep, dtype=bool)
        if keep.shape != self.f_hz.shape:
            raise ValueError(f"mask has shape {keep.shape}, expected {self.f_hz.shape}")
        return self._take(np.flatnonzero(keep))

    def with_h(self, h: ArrayLike, *, name: str | None = None) -> "FrequencyResponse":
        """Same grid and provenance, new response values (quality figures are dropped)."""
        return replace(
            self,
            h=np.asarray(h, dtype=complex),
            coherence=None,
            variance=None,
            normalized_variance=None,
            normalized_variance_channels=(),
            name=self.name if name is None else name,
        )

    def _label(self) -> str:
        if self.source is not None:
            return self.source.path
        return self.name or "<response>"

    # ------------------------------------------------------------------ python-control
    def to_frd(self):
        """Return a python-control ``FRD`` (frequencies in rad/s, as python-control expects)."""
        import control  # deferred: import cost

        return control.frd(self.h, self.w_rad_s)

    @classmethod
    def from_frd(cls, frd, *, name: str = "", **kwargs: Any) -> "FrequencyResponse":
        """Build a response from a SISO python-control ``FRD`` (its omega is in rad/s).

        Extra keyword arguments (``coherence``, ``averages``, ``metadata``...) are passed on.
        """
        omega = np.asarray(frd.omega, dtype=float)
        resp = np.asarray(frd.fresp)
        if resp.ndim == 3:
            if resp.shape[0] != 1 or resp.shape[1] != 1:
                raise MeasurementFormatError(
                    f"from_frd: expected a SISO FRD, found {resp.shape[0]}x{resp.shape[1]}"
                )
            resp = resp[0, 0]
        return cls(f_hz=omega / TWO_PI, h=resp, name=name, **kwargs)

    def __repr__(self) -> str:
        q = [n for n in ("coherence", "variance", "normalized_variance") if getattr(self, n) is not None]
        return (
            f"FrequencyResponse({self.name or self._label()!r}, {self.n_points} points, "
            f"{self.f_hz[0]:.4g}-{self.f_hz[-1]:.4g} Hz, quality={q or None}, "
            f"averages={self.averages})"
        )
