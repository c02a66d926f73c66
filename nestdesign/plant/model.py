"""The fitted plant model :class:`PlantModel`: zpk in rad/s, gain, delay, fit statistics, YAML round trip."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import yaml
from numpy.typing import ArrayLike, NDArray

from nestdesign.atomic import atomic_write_text
from nestdesign.errors import NestDesignWarning, SpecError
from nestdesign.lti.stability import pade_order_for, pade_zpk
from nestdesign.lti.zpk import Zpk, format_roots_hz, pair_conjugates, root_to_hz_q, zpk_response
from nestdesign.provenance import plain
from nestdesign.units import TWO_PI

from nestdesign.plant.stats import FitCovariance, FitStats

__all__ = ['PlantModel', 'load_plant', 'PLANT_SCHEMA', 'MATRIX_SCHEMA', 'SCHEMA_VERSION']

PLANT_SCHEMA = "nestdesign-plant"
MATRIX_SCHEMA = "nestdesign-matrix"
SCHEMA_VERSION = 1


def _upper_and_real(roots: NDArray) -> list[int]:
    return [i for i, r in enumerate(roots) if r.imag >= -1e-12 * max(1.0, abs(r))]


def _roots_to_yaml(roots: NDArray, sigma: NDArray | None) -> list[dict]:
    out = []
    for i in _upper_and_real(roots):
        r = roots[i]
        f, q = root_to_hz_q(r)
        d: dict[str, Any] = {"f_hz": float(f)}
        if f > 0:
            d["q"] = float(q)
        d["re_rad_s"] = float(r.real)
        d["im_rad_s"] = float(r.imag)
        if abs(r.imag) > 1e-12 * max(1.0, abs(r)):
            d["pair"] = True
        if sigma is not None:
            d["sigma_re_rad_s"] = float(sigma[i].real)
            d["sigma_im_rad_s"] = float(sigma[i].imag)
        out.append(d)
    out.sort(key=lambda d: d["f_hz"])
    return out


_ROOT_KEYS = {"f_hz", "q", "re_rad_s", "im_rad_s", "pair", "sigma_re_rad_s", "sigma_im_rad_s"}


def _roots_from_yaml(items: Any, where: str) -> tuple[NDArray, NDArray | None]:
    if items is None:
        items = []
    if not isinstance(items, list):
        raise SpecError(f"{where}: expected a list of roots, got {type(items).__name__}")
    roots: list[complex] = []
    sig: list[complex] = []
    have_sigma = True
    for n, d in enumerate(items):
        w = f"{where}[{n}]"
        if not isinstance(d, dict):
            raise SpecError(f"{w}: expected a mapping with f_hz/q or re_rad_s/im_rad_s")
        bad = set(d) - _ROOT_KEYS
        if bad:
            raise SpecError(f"{w}: unknown key(s) {sorted(bad)}; allowed {sorted(_ROOT_KEYS)}")
        try:
            if "re_rad_s" in d:
                r = complex(float(d["re_rad_s"]), float(d.get("im_rad_s", 0.0)))
            elif "f_hz" in d:
                wn = TWO_PI * float(d["f_hz"])
                q = float(d.get("q", 0.5))
                if wn == 0:
                    r = 0j
                elif abs(q) == 0.5:
                    r = complex(-wn if q > 0 else wn, 0.0)
                elif abs(q) < 0.5:
                    raise SpecError(f"{w}.q: |q| must be >= 0.5 (0.5 = real root), got {q}")
                else:
                    re = -wn / (2 * q)
                    r = complex(re, np.sqrt(wn**2 - re**2))
            else:
                raise SpecError(f"{w}: needs f_hz (and q) or re_rad_s/im_rad_s")
        except (TypeError, ValueError) as exc:
            raise SpecError(f"{w}: non-numeric value ({exc})") from None
        s = complex(float(d.get("sigma_re_rad_s", np.nan)), float(d.get("sigma_im_rad_s", np.nan)))
        have_sigma &= "sigma_re_rad_s" in d
        is_pair = abs(r.imag) > 1e-12 * max(1.0, abs(r))
        roots.append(r)
        sig.append(s)
        if is_pair:
            roots.append(np.conj(r))
            sig.append(s)
    arr = np.array(roots, dtype=complex)
    return arr, (np.array(sig, dtype=complex) if have_sigma and roots else None)


@dataclass(frozen=True, eq=False)
class PlantModel:
    """A continuous plant ``k * prod(s - z) / prod(s - p) * exp(-s delay_s)``, roots in rad/s.

    Attributes
    ----------
    zeros, poles : ndarray of complex
        Roots in rad/s (conjugate pairs complete).
    k : float
        Gain of the ``k * prod(s - z) / prod(s - p)`` form (``gain`` is its deprecated alias;
        the YAML key stays ``gain``).
    delay_s : float
        Pure delay in seconds.
    band_hz : (float, float) or None
        Frequency band the model was fitted on.
    stats : FitStats or None
        Fit quality figures.
    zeros_sigma, poles_sigma : ndarray of complex or None
        1-sigma of the real and imaginary parts (``sigma_re + 1j*sigma_im``) of each root, rad/s.
    k_sigma, delay_sigma_s : float or None
        1-sigma of gain and delay (``gain_sigma`` is the deprecated alias of ``k_sigma``).
    fit_covariance : FitCovariance or None
        The fit's parameter vector and covariance (``covariance`` and ``param_names`` are views
        of it), stored in the YAML file so plants can be drawn in the fit's parametrisation.
    provenance : dict
        Source file and sha256, settings, seed, tool version and date.
    name : str
        Short label.
    """

    zeros: NDArray[np.complex128]
    poles: NDArray[np.complex128]
    k: float
    delay_s: float = 0.0
    band_hz: tuple[float, float] | None = None
    stats: FitStats | None = None
    zeros_sigma: NDArray | None = None
    poles_sigma: NDArray | None = None
    k_sigma: float | None = None
    delay_sigma_s: float | None = None
    fit_covariance: FitCovariance | None = field(default=None, repr=False)
    provenance: Mapping[str, Any] = field(default_factory=dict)
    name: str = ""

    @property
    def covariance(self) -> NDArray | None:
        """Covariance of the internal fit parameters (names in ``param_names``, normalised units)."""
        return None if self.fit_covariance is None else self.fit_covariance.matrix

    @property
    def param_names(self) -> tuple[str, ...]:
        """Names of the internal fit parameters."""
        return () if self.fit_covariance is None else self.fit_covariance.names

    def __post_init__(self) -> None:
        z = np.atleast_1d(np.asarray(self.zeros, dtype=complex))
        p = np.atleast_1d(np.asarray(self.poles, dtype=complex))
        for label, arr in (("zeros", z), ("poles", p)):
            if not np.all(np.isfinite(arr)):
                raise SpecError(f"PlantModel.{label}: non-finite root in {arr}")
            try:
                pair_conjugates(arr, tol=1e-9)
            except ValueError as exc:
                raise SpecError(f"PlantModel.{label}: {exc}") from None
        if not np.isfinite(self.k) or not np.isfinite(self.delay_s) or self.delay_s < 0:
            raise SpecError(
                f"PlantModel: k must be finite and delay_s >= 0, got {self.k}, {self.delay_s}"
            )
        object.__setattr__(self, "zeros", z)
        object.__setattr__(self, "poles", p)
        object.__setattr__(self, "k", float(self.k))
        object.__setattr__(self, "delay_s", float(self.delay_s))
        object.__setattr__(self, "provenance", dict(self.provenance))

    @property
    def gain(self) -> float:
        """Deprecated alias of :attr:`k`."""
        warnings.warn("PlantModel.gain is deprecated; use PlantModel.k", DeprecationWarning, stacklevel=2)
        return self.k

    @property
    def gain_sigma(self) -> float | None:
        """Deprecated alias of :attr:`k_sigma`."""
        warnings.warn("PlantModel.gain_sigma is deprecated; use PlantModel.k_sigma", DeprecationWarning,
                      stacklevel=2)
        return self.k_sigma

    # ----------------------------------------------------------------- evaluation
    def response(self, f_hz: ArrayLike) -> NDArray[np.complex128]:
        """Complex response at ``f_hz`` (Hz), delay included."""
        return zpk_response(self.zeros, self.poles, self.k, f_hz, self.delay_s)

    def to_zpk(self) -> Zpk:
        """The model as a :class:`nestdesign.zpk.Zpk` (delay kept)."""
        return Zpk(self.zeros, self.poles, self.k, self.delay_s)

    def to_control(self, delay: str | None = None, *, pade_order: int | None = None) -> Any:
        """python-control ``TransferFunction`` of the plant.

        Parameters
        ----------
        delay : {"pade", "drop", "error"}, optional
            What to do with ``delay_s > 0``: a [n/n] Padé approximant (order ``pade_order``, else
            the smallest keeping the phase error below 0.5 deg up to 10x the largest root
            magnitude, see :func:`nestdesign.lti.stability.pade_order_for`), drop it, or raise.
            Default: drop it with a warning that names the delay (python-control has no pure
            delay in a rational model).
        pade_order : int, optional
            Padé order for ``delay="pade"`` (given alone it implies ``"pade"``).

        Raises
        ------
        SpecError
            ``delay="error"`` with a delay, or an unknown ``delay``.
        """
        if delay is None and pade_order is not None:
            delay = "pade"
        if delay not in (None, "pade", "drop", "error"):
            raise SpecError(f"PlantModel.to_control: delay={delay!r}; expected 'pade', 'drop' or 'error'")
        z = Zpk(self.zeros, self.poles, self.k)
        if self.delay_s > 0:
            if delay == "error":
                raise SpecError(f"PlantModel {self.name or ''}: delay_s = {self.delay_s!r} s has no exact "
                                "python-control form; use delay='pade' or 'drop'")
            if delay == "pade":
                n = pade_order
                if n is None:
                    mags = np.abs(np.concatenate([self.zeros, self.poles]))
                    w_max = 10.0 * float(mags.max()) if mags.size and mags.max() > 0 else 1.0 / self.delay_s
                    n = pade_order_for(self.delay_s, w_max)
                z = z * pade_zpk(self.delay_s, int(n))
            elif delay is None:
                warnings.warn(f"PlantModel.to_control: delay_s = {self.delay_s!r} s dropped (python-control "
                              "has no pure delay); pass delay='pade' for a Padé approximant or "
                              "delay='drop' to silence this", NestDesignWarning, stacklevel=2)
        return z.to_control()

    @classmethod
    def from_control(cls, sys: Any, *, delay_s: float = 0.0, name: str = "") -> "PlantModel":
        """A plant from a continuous SISO python-control system, plus an optional pure delay.

        The roots and gain come from :meth:`nestdesign.lti.zpk.Zpk.from_control`; the provenance
        records the source.
        """
        try:
            z = Zpk.from_control(sys)
        except ValueError as exc:
            raise SpecError(str(exc)) from None
        return cls(z.zeros, z.poles, z.k, float(delay_s), name=name,
                   provenance={"source": f"python-control {type(sys).__name__}"})

    @property
    def is_stable(self) -> bool:
        """No pole in the closed right half-plane except poles exactly at s = 0."""
        return bool(np.all((self.poles.real < 0) | (self.poles == 0)))

    @property
    def is_minimum_phase(self) -> bool:
        """No zero in the open right half-plane."""
        return bool(np.all(self.zeros.real <= 0))

    # ----------------------------------------------------------------- text
    def __str__(self) -> str:
        lines = [f"PlantModel {self.name or ''}".rstrip()]
        lines.append(f"  gain    k = {self.k:.6g}" + (f" +- {self.k_sigma:.2g}" if self.k_sigma else ""))
        d = f"  delay   {self.delay_s * 1e6:.4g} us"
        if self.delay_sigma_s:
            d += f" +- {self.delay_sigma_s * 1e6:.2g} us"
        lines.append(d)
        for label, roots in (("zeros", self.zeros), ("poles", self.poles)):
            items = format_roots_hz(roots)
            lines.append(f"  {label:<7} " + ("; ".join(items) if items else "none"))
        if self.band_hz:
            lines.append(f"  band    {self.band_hz[0]:.6g} - {self.band_hz[1]:.6g} Hz")
        if self.stats:
            s = self.stats
            lines.append(
                f"  fit     chi2/dof = {s.chi2_dof:.3g} ({s.weights} weights), "
                f"rms |dH/H| = {s.rms_rel_error:.3g}, max = {s.max_rel_error:.3g}, "
                f"noise floor {'reached' if s.reached_noise_floor else 'NOT reached'}"
            )
            if s.verdict_detail:
                lines.append(f"  verdict {s.verdict_detail}")
            for flag in s.flags:
                lines.append(f"  flag    {flag}")
            if s.deweighted:
                pts = ", ".join(f"{d['f_hz']:.6g} Hz" for d in s.deweighted)
                lines.append(f"  de-weighted {len(s.deweighted)} point(s): {pts}")
        return "\n".join(lines)

    # ----------------------------------------------------------------- YAML
    def to_dict(self) -> dict[str, Any]:
        """The YAML document as a plain dict."""
        d: dict[str, Any] = {
            "schema": PLANT_SCHEMA,
            "schema_version": SCHEMA_VERSION,
            "name": self.name,
            "gain": self.k,
            "delay_s": self.delay_s,
        }
        if self.k_sigma is not None:
            d["gain_sigma"] = float(self.k_sigma)
        if self.delay_sigma_s is not None:
            d["delay_sigma_s"] = float(self.delay_sigma_s)
        d["zeros"] = _roots_to_yaml(self.zeros, self.zeros_sigma)
        d["poles"] = _roots_to_yaml(self.poles, self.poles_sigma)
        if self.band_hz is not None:
            d["band_hz"] = [float(self.band_hz[0]), float(self.band_hz[1])]
        if self.stats is not None:
            d["stats"] = self.stats.to_dict()
        if self.fit_covariance is not None:
            d["fit_covariance"] = self.fit_covariance.to_dict()
        d["provenance"] = plain(dict(self.provenance))
        return d

    def save(self, path: str | Path) -> Path:
        """Write the YAML file atomically; returns the path."""
        text = yaml.safe_dump(self.to_dict(), sort_keys=False, default_flow_style=None, width=100)
        return atomic_write_text(Path(path), "# nestdesign fitted plant model\n" + text)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], where: str = "<plant>") -> "PlantModel":
        """Validate and build from a parsed YAML document."""
        if not isinstance(d, Mapping):
            raise SpecError(f"{where}: expected a mapping at top level")
        allowed = {
            "schema", "schema_version", "name", "gain", "delay_s", "gain_sigma", "delay_sigma_s",
            "zeros", "poles", "band_hz", "stats", "provenance", "fit_covariance",
        }
        bad = set(d) - allowed
        if bad:
            raise SpecError(f"{where}: unknown key(s) {sorted(bad)}")
        if d.get("schema") != PLANT_SCHEMA:
            raise SpecError(f"{where}: schema: expected {PLANT_SCHEMA!r}, got {d.get('schema')!r}")
        if d.get("schema_version") != SCHEMA_VERSION:
            raise SpecError(
                f"{where}: schema_version: expected {SCHEMA_VERSION}, got {d.get('schema_version')!r}"
            )
        if "gain" not in d:
            raise SpecError(f"{where}: gain: missing")
        zeros, zs = _roots_from_yaml(d.get("zeros"), f"{where}: zeros")
        poles, ps = _roots_from_yaml(d.get("poles"), f"{where}: poles")
        band = d.get("band_hz")
        try:
            return cls(
                zeros=zeros,
                poles=poles,
                k=float(d["gain"]),
                delay_s=float(d.get("delay_s", 0.0)),
                band_hz=None if band is None else (float(band[0]), float(band[1])),
                stats=None if d.get("stats") is None else FitStats.from_dict(d["stats"]),
                zeros_sigma=zs,
                poles_sigma=ps,
                k_sigma=None if d.get("gain_sigma") is None else float(d["gain_sigma"]),
                delay_sigma_s=None if d.get("delay_sigma_s") is None else float(d["delay_sigma_s"]),
                fit_covariance=(None if d.get("fit_covariance") is None
                                else FitCovariance.from_dict(d["fit_covariance"], f"{where}: fit_covariance")),
                provenance=d.get("provenance") or {},
                name=str(d.get("name") or ""),
            )
        except (TypeError, ValueError, KeyError) as exc:
            raise SpecError(f"{where}: invalid value ({exc})") from None


_plant_init = PlantModel.__init__


def _plant_init_with_aliases(self: PlantModel, *args: Any, gain: float | None = None,
                             gain_sigma: float | None = None, **kwargs: Any) -> None:
    """``PlantModel(...)``; the keywords ``gain`` / ``gain_sigma`` are deprecated (``k`` / ``k_sigma``)."""
    for old, new, value in (("gain", "k", gain), ("gain_sigma", "k_sigma", gain_sigma)):
        if value is None:
            continue
        if new in kwargs:
            raise TypeError(f"PlantModel: give {new}= only (not also its deprecated alias {old}=)")
        warnings.warn(f"PlantModel({old}=...) is deprecated; use {new}=", DeprecationWarning, stacklevel=2)
        kwargs[new] = value
    _plant_init(self, *args, **kwargs)


PlantModel.__init__ = _plant_init_with_aliases  # type: ignore[method-assign]


#: libyaml's parser when PyYAML has it (the same documents as ``yaml.SafeLoader``, ~10x faster: a
#: tuning run reads each plant file once per analysed parameter set)
_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def _read_yaml(path: str | Path) -> Any:
    path = Path(path)
    try:
        return yaml.load(path.read_text(encoding="utf-8"), Loader=_SAFE_LOADER)
    except yaml.YAMLError as exc:
        raise SpecError(f"{path}: not valid YAML ({exc})") from None


def load_plant(path: str | Path) -> PlantModel:
    """Read a ``nestdesign-plant`` YAML file.

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    PlantModel

    Raises
    ------
    SpecError
        If the file is not a valid plant file (message names the file and key).
    """
    return PlantModel.from_dict(_read_yaml(path), where=str(path))
