"""The one discrete-time controller type: z-plane zpk, its SOS realisation, its rate.

:class:`DiscreteController` is what :func:`nestdesign.lti.c2d.discretize` returns, what
``coefficients.json`` holds per loop, what the stability analysis takes as a rational discrete
open loop (``delay_samples`` whole-sample delays, exact), and what leaves nestdesign for scipy
(:meth:`~DiscreteController.to_scipy`) and python-control (:meth:`~DiscreteController.to_control`).

``H(z) = k * prod(z - z_i) / prod(z - p_j) * z**(-delay_samples)``; ``sos`` realises the rational
part (rows ``[b0, b1, b2, 1, a1, a2]``, scipy's layout), the delay is not in it.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.errors import AnalysisError, ExportError
from nestdesign.lti.sos import sos_response, sos_to_zpk, zpk_to_sos
from nestdesign.lti.zpk import Zpk, gain_from_response, lti_roots, zpk_response_z
from nestdesign.units import TWO_PI

__all__ = ["DiscreteController"]


def _roots(x: Any) -> NDArray[np.complex128]:
    return np.atleast_1d(np.asarray(x, dtype=complex))


@dataclass(frozen=True)
class DiscreteController:
    """A discrete-time controller (or rational discrete open loop) at one sample rate.

    Attributes
    ----------
    zeros_z, poles_z : ndarray of complex
        Roots of ``H(z) = k * prod(z - z_i) / prod(z - p_j) * z**(-delay_samples)``.
    k : float
        Gain of that form.
    fs_hz : float
        Sample rate in Hz.
    delay_samples : int
        Whole-sample delay, part of the response (exact: poles at ``z = 0``); 0 for a
        controller exported as coefficients (the computation delay belongs to the loop).
    method : str
        How it was made: a :data:`nestdesign.lti.c2d.METHODS` entry, ``"sos"`` (built from
        coefficients) or ``"zpk"`` (given as roots).
    prewarp_hz : float or None
        Prewarp frequency of ``"tustin_prewarp"`` (and the start of ``"lsq"``).
    sos : ndarray, shape (n, 6)
        ``[b0, b1, b2, 1, a1, a2]`` rows of the rational part, gain distributed, integrators at
        ``z = 1`` exact; built from the roots when not given.
    continuous : Zpk or None
        The continuous design it approximates (for :meth:`deviation`).
    name : str or None
        Dotted loop name (``h.dws``) when it belongs to a loop.
    """

    zeros_z: NDArray[np.complex128] = field(default_factory=lambda: np.zeros(0, complex))
    poles_z: NDArray[np.complex128] = field(default_factory=lambda: np.zeros(0, complex))
    k: float = 1.0
    fs_hz: float = 1.0
    delay_samples: int = 0
    method: str = field(default="zpk", kw_only=True)
    prewarp_hz: float | None = field(default=None, kw_only=True)
    sos: NDArray[np.float64] = field(default=None, repr=False, kw_only=True)  # type: ignore[assignment]
    continuous: Zpk | None = field(default=None, repr=False, kw_only=True)
    name: str | None = field(default=None, kw_only=True)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "zeros_z", _roots(self.zeros_z))
        set_(self, "poles_z", _roots(self.poles_z))
        set_(self, "k", float(np.real(self.k)))
        set_(self, "fs_hz", float(self.fs_hz))
        set_(self, "delay_samples", int(self.delay_samples))
        if not (math.isfinite(self.fs_hz) and self.fs_hz > 0):
            raise AnalysisError(
                f"DiscreteController.fs_hz = {self.fs_hz!r}: expected a sample rate > 0 Hz"
            )
        if self.delay_samples < 0:
            raise AnalysisError(
                f"DiscreteController.delay_samples = {self.delay_samples}: expected >= 0"
            )
        if self.prewarp_hz is not None:
            set_(self, "prewarp_hz", float(self.prewarp_hz))
        if self.sos is None:
            # an open loop for the stability analysis may be improper in its rational part (the
            # delay makes it causal) or have k = 0: it has no SOS, and to_scipy() says so
            with contextlib.suppress(ExportError):
                set_(self, "sos", zpk_to_sos(self.zeros_z, self.poles_z, self.k, fs_hz=self.fs_hz))
        else:
            set_(self, "sos", np.atleast_2d(np.asarray(self.sos, dtype=float)))

    # ------------------------------------------------------------------ responses
    def response(self, f_hz: ArrayLike) -> NDArray[np.complex128]:
        """Response at ``z = exp(2j pi f / fs)``: product of root factors times ``z**-delay``."""
        h = zpk_response_z(self.zeros_z, self.poles_z, self.k, f_hz, self.fs_hz)
        if self.delay_samples:
            z = np.exp(1j * TWO_PI * np.asarray(f_hz, dtype=float) / self.fs_hz)
            h = h * z ** (-self.delay_samples)
        return h

    def sos_response(self, f_hz: ArrayLike) -> NDArray[np.complex128]:
        """Response of the SOS rows times ``z**-delay`` (equals :meth:`response` to rounding)."""
        sos, _ = self.to_scipy()
        return sos_response(sos, f_hz, self.fs_hz)

    def deviation(self, f_max_hz: float | None = None, *, n: int = 400) -> tuple[float, float]:
        """Largest ``|20 log10 |H/C||`` (dB) and ``|angle(H/C)|`` (deg) against :attr:`continuous`.

        On ``n`` log points from ``fs * 1e-5`` to ``f_max_hz`` (default ``fs/20``), with ``H`` the
        SOS response.  ``(nan, nan)`` without a continuous design.
        """
        if self.continuous is None:
            return float("nan"), float("nan")
        fmax = self.fs_hz / 20.0 if f_max_hz is None else float(f_max_hz)
        f = np.geomspace(self.fs_hz * 1e-5, fmax, n)
        r = self.sos_response(f) / self.continuous.response(f)
        return (float(np.max(np.abs(20 * np.log10(np.abs(r))))),
                float(np.max(np.abs(np.degrees(np.angle(r))))))

    @property
    def max_dev_db(self) -> float:
        """:meth:`deviation` in dB up to ``fs/20``."""
        return self.deviation()[0]

    @property
    def max_dev_deg(self) -> float:
        """:meth:`deviation` in degrees up to ``fs/20``."""
        return self.deviation()[1]

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_sos(cls, sos: ArrayLike, fs_hz: float, *, method: str = "sos",
                 prewarp_hz: float | None = None, continuous: Zpk | None = None,
                 name: str | None = None, delay_samples: int = 0) -> "DiscreteController":
        """Wrap existing SOS rows (e.g. a quantised, read-back or imported set)."""
        sos = np.atleast_2d(np.asarray(sos, dtype=float))
        z, p, k = sos_to_zpk(sos)
        return cls(z, p, k, float(fs_hz), delay_samples, method=method, prewarp_hz=prewarp_hz,
                   sos=sos, continuous=continuous, name=name)

    @classmethod
    def from_controller(cls, c: Any, delay_samples: int = 0) -> "DiscreteController":
        """From any object with ``zeros_z, poles_z, k, fs_hz`` (its own ``delay_samples`` wins)."""
        d = int(getattr(c, "delay_samples", 0) or delay_samples)
        if isinstance(c, cls):
            return replace(c, delay_samples=d)
        return cls(c.zeros_z, c.poles_z, c.k, c.fs_hz, d)

    def with_delay(self, delay_samples: int) -> "DiscreteController":
        """The same controller followed by ``delay_samples`` whole-sample delays."""
        return replace(self, delay_samples=int(delay_samples))

    # ------------------------------------------------------------------ other libraries
    def to_scipy(self) -> tuple[NDArray[np.float64], float]:
        """``(sos, fs_hz)`` for ``scipy.signal.sosfilt`` / ``sosfreqz(sos, worN=f, fs=fs_hz)``.

        Whole-sample delays are appended as exact rows ``[0, 0, 1, 1, 0, 0]`` (``z**-2``) and
        ``[0, 1, 0, 1, 0, 0]`` (``z**-1``).
        """
        if self.sos is None:
            raise AnalysisError(
                f"DiscreteController: {len(self.zeros_z)} zeros, {len(self.poles_z)} poles, "
                f"k={self.k!r}: no SOS realisation (expected a proper rational part, k != 0)"
            )
        rows = [self.sos]
        d = self.delay_samples
        if d:
            rows.append(np.tile([0.0, 0.0, 1.0, 1.0, 0.0, 0.0], (d // 2, 1)))
            if d % 2:
                rows.append(np.array([[0.0, 1.0, 0.0, 1.0, 0.0, 0.0]]))
        return np.vstack(rows), self.fs_hz

    def to_control(self) -> Any:
        """python-control discrete transfer function (``dt = 1/fs_hz``) with the delay.

        Built as the product of the sections' transfer functions, so no polynomial of the
        whole controller is formed by nestdesign (python-control multiplies them out).
        """
        import control  # deferred: python-control costs ~1 s at import, only the bridge needs it

        sos, fs = self.to_scipy()
        dt = 1.0 / fs
        tf = control.tf([1.0], [1.0], dt)
        for b0, b1, b2, a0, a1, a2 in sos:
            tf = tf * control.tf([b0, b1, b2], [a0, a1, a2], dt)
        return tf

    @classmethod
    def from_control(cls, sys: Any, *, name: str | None = None) -> "DiscreteController":
        """From a discrete SISO python-control system (``dt > 0``): roots, gain and delays.

        Poles at ``z = 0`` beyond zeros at ``z = 0`` become ``delay_samples``; the gain comes from
        the response at three points on the unit circle.
        """
        try:
            z, p = lti_roots(sys, "DiscreteController.from_control", discrete=True)
        except ValueError as exc:
            raise AnalysisError(str(exc)) from None
        fs = 1.0 / float(sys.dt)
        z_on = np.exp(1j * np.pi * np.array([0.137, 0.291, 0.533]))
        k = gain_from_response(sys, z, p, z_on)
        small = 1e-12
        n_z0, n_p0 = int(np.sum(np.abs(z) < small)), int(np.sum(np.abs(p) < small))
        common = min(n_z0, n_p0)
        z = np.concatenate([z[np.abs(z) >= small], np.zeros(n_z0 - common, complex)])
        p_rest = p[np.abs(p) >= small]
        d = n_p0 - common
        return cls(z, p_rest, k, fs, d, method="zpk", name=name)
