"""Fit statistics and the fit's parameter covariance carried by a fitted plant model."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np
from numpy.typing import NDArray

from nestdesign.errors import SpecError


__all__ = ['FitStats', 'FitCovariance']

@dataclass(frozen=True)
class FitStats:
    """Quality figures of a fit.

    ``chi2_dof`` is chi-square per degree of freedom with the ``weights`` sigma: meaningful as a
    noise-floor test when ``absolute`` (quality figures of the file) or ``weights == 'estimated'``
    (noise floor estimated from the data).  ``rms_rel_error`` / ``max_rel_error`` are of
    ``|H_model / H_data - 1|`` over the band.  Arrays (``residual`` = complex
    ``log(H_model/H_data)``, ``sigma``) are kept in memory for plots, not written to YAML.
    """

    n_points: int
    n_params: int
    chi2: float
    dof: int
    chi2_dof: float
    weights: str
    absolute: bool
    reached_noise_floor: bool
    whiteness_z: float
    rms_rel_error: float
    max_rel_error: float
    orders_tried: tuple[dict, ...] = ()
    verdict: str = ""
    verdict_detail: str = ""
    worst_band_hz: tuple[float, float] | None = None
    flags: tuple[str, ...] = ()
    deweighted: tuple[dict, ...] = ()
    systematic_floor: float = 0.0
    f_hz: NDArray | None = field(default=None, repr=False)
    residual: NDArray | None = field(default=None, repr=False)
    sigma: NDArray | None = field(default=None, repr=False)

    def to_dict(self) -> dict[str, Any]:
        """Scalar figures as a plain dict."""
        return {
            "n_points": self.n_points,
            "n_params": self.n_params,
            "chi2": float(self.chi2),
            "dof": self.dof,
            "chi2_dof": float(self.chi2_dof),
            "weights": self.weights,
            "absolute_weights": self.absolute,
            "reached_noise_floor": self.reached_noise_floor,
            "whiteness_z": float(self.whiteness_z),
            "rms_rel_error": float(self.rms_rel_error),
            "max_rel_error": float(self.max_rel_error),
            "orders_tried": [dict(d) for d in self.orders_tried],
            "verdict": self.verdict,
            "verdict_detail": self.verdict_detail,
            "worst_band_hz": None if self.worst_band_hz is None else list(self.worst_band_hz),
            "flags": list(self.flags),
            "deweighted": [dict(d) for d in self.deweighted],
            "systematic_floor": float(self.systematic_floor),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "FitStats":
        """Inverse of :meth:`to_dict`."""
        return cls(
            n_points=int(d["n_points"]),
            n_params=int(d["n_params"]),
            chi2=float(d["chi2"]),
            dof=int(d["dof"]),
            chi2_dof=float(d["chi2_dof"]),
            weights=str(d["weights"]),
            absolute=bool(d["absolute_weights"]),
            reached_noise_floor=bool(d["reached_noise_floor"]),
            whiteness_z=float(d["whiteness_z"]),
            rms_rel_error=float(d["rms_rel_error"]),
            max_rel_error=float(d["max_rel_error"]),
            orders_tried=tuple(dict(x) for x in d.get("orders_tried", [])),
            verdict=str(d.get("verdict", "")),
            verdict_detail=str(d.get("verdict_detail", "")),
            worst_band_hz=None if d.get("worst_band_hz") is None
            else tuple(float(v) for v in d["worst_band_hz"]),
            flags=tuple(str(x) for x in d.get("flags", [])),
            deweighted=tuple(dict(x) for x in d.get("deweighted", [])),
            systematic_floor=float(d.get("systematic_floor", 0.0)),
        )


_STRUCTURE_KEYS = ("n_real_zeros", "n_pair_zeros", "n_real_poles", "n_pair_poles", "fit_delay", "stable",
                   "q_max")


@dataclass(frozen=True, eq=False)
class FitCovariance:
    """The fit's own parameter vector and its covariance: what a Monte-Carlo draw needs.

    The parameters are those of :mod:`nestdesign.fit.nls` in normalised units ``s / w0``
    (real zeros, complex zero pairs as ``re, log im``, stable poles as ``log(-re - im/(2 q_max))``,
    ``log im``, then ``log |k|`` and the normalised delay ``tau * w0``); ``structure`` holds the
    root layout (:class:`nestdesign.fit.nls.Structure` fields) and the fixed roots (kept exactly by
    the fit, rad/s) complete the model.  ``x`` is the fitted vector, ``matrix`` its covariance
    (``(J^T J)^-1 chi2/dof``).

    Attributes
    ----------
    names : tuple of str
        Parameter names in vector order.
    x : ndarray
        Fitted parameter vector.
    matrix : ndarray
        Covariance of ``x``.
    w0_rad_s : float
        Normalisation frequency of the fit.
    structure : dict
        ``n_real_zeros n_pair_zeros n_real_poles n_pair_poles fit_delay stable q_max``.
    fixed_zeros_rad_s, fixed_poles_rad_s : ndarray of complex
        Roots outside the parameter vector (exact), rad/s.
    """

    names: tuple[str, ...]
    x: NDArray[np.float64]
    matrix: NDArray[np.float64]
    w0_rad_s: float
    structure: Mapping[str, Any]
    fixed_zeros_rad_s: NDArray[np.complex128] = field(default_factory=lambda: np.zeros(0, complex))
    fixed_poles_rad_s: NDArray[np.complex128] = field(default_factory=lambda: np.zeros(0, complex))

    def __post_init__(self) -> None:
        x = np.asarray(self.x, dtype=float)
        c = np.asarray(self.matrix, dtype=float)
        if x.ndim != 1 or c.shape != (x.size, x.size) or len(self.names) != x.size:
            raise SpecError(f"fit_covariance: {len(self.names)} names, x of shape {x.shape} and a covariance of "
                            f"shape {c.shape}; expected n names, n values and an n x n matrix")
        missing = set(_STRUCTURE_KEYS) - set(self.structure)
        if missing:
            raise SpecError(f"fit_covariance.structure: missing {sorted(missing)}")
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "matrix", c)
        object.__setattr__(self, "names", tuple(str(n) for n in self.names))
        object.__setattr__(self, "structure", {k: self.structure[k] for k in _STRUCTURE_KEYS})
        for k in ("fixed_zeros_rad_s", "fixed_poles_rad_s"):
            object.__setattr__(self, k, np.atleast_1d(np.asarray(getattr(self, k), dtype=complex)))

    def to_dict(self) -> dict[str, Any]:
        """Plain YAML mapping."""
        st = dict(self.structure)
        return {
            "w0_rad_s": float(self.w0_rad_s),
            "structure": {k: (bool(st[k]) if k in ("fit_delay", "stable") else
                              float(st[k]) if k == "q_max" else int(st[k])) for k in _STRUCTURE_KEYS},
            "fixed_zeros_rad_s": [[float(r.real), float(r.imag)] for r in self.fixed_zeros_rad_s],
            "fixed_poles_rad_s": [[float(r.real), float(r.imag)] for r in self.fixed_poles_rad_s],
            "parameters": list(self.names),
            "x": [float(v) for v in self.x],
            "matrix": [[float(v) for v in row] for row in self.matrix],
        }

    @classmethod
    def from_dict(cls, d: Any, where: str) -> "FitCovariance":
        """Validate and build from a parsed YAML mapping (errors name ``where``)."""
        keys = {"w0_rad_s", "structure", "fixed_zeros_rad_s", "fixed_poles_rad_s", "parameters", "x", "matrix"}
        if not isinstance(d, Mapping):
            raise SpecError(f"{where}: expected a mapping with {sorted(keys)}, found {type(d).__name__}")
        bad = set(d) - keys
        if bad:
            raise SpecError(f"{where}: unknown key(s) {sorted(bad)}; allowed {sorted(keys)}")
        try:
            def roots(key: str) -> NDArray:
                return np.array([complex(float(a), float(b)) for a, b in d.get(key) or []], dtype=complex)

            return cls(names=tuple(d["parameters"]), x=np.asarray(d["x"], dtype=float),
                       matrix=np.asarray(d["matrix"], dtype=float), w0_rad_s=float(d["w0_rad_s"]),
                       structure=dict(d["structure"]), fixed_zeros_rad_s=roots("fixed_zeros_rad_s"),
                       fixed_poles_rad_s=roots("fixed_poles_rad_s"))
        except KeyError as exc:
            raise SpecError(f"{where}: {exc.args[0]}: missing") from None
        except (TypeError, ValueError) as exc:
            raise SpecError(f"{where}: invalid value ({exc})") from None
