"""Continuous-time zero-pole-gain models in rad/s: the one canonical internal form.

``H(s) = k * prod(s - z_i) / prod(s - p_j) * exp(-s * delay_s)``.  Responses are evaluated as
products of first-order factors (never expanded polynomials), so models spanning many decades stay
accurate.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.units import TWO_PI

__all__ = ["Zpk", "zpk_response", "zpk_response_z", "pair_conjugates", "root_to_hz_q", "format_roots_hz",
           "lti_roots", "gain_from_response"]


def zpk_response(
    zeros: ArrayLike, poles: ArrayLike, k: float, f_hz: ArrayLike, delay_s: float = 0.0
) -> NDArray[np.complex128]:
    """Evaluate ``k * prod(s - z) / prod(s - p) * exp(-s delay)`` at ``s = 2j*pi*f``."""
    s = 1j * TWO_PI * np.asarray(f_hz, dtype=float)
    h = np.full(s.shape, complex(k), dtype=complex)
    for z in np.atleast_1d(np.asarray(zeros, dtype=complex)):
        h = h * (s - z)
    for p in np.atleast_1d(np.asarray(poles, dtype=complex)):
        h = h / (s - p)
    if delay_s:
        h = h * np.exp(-s * delay_s)
    return h


def zpk_response_z(
    zeros_z: ArrayLike, poles_z: ArrayLike, k: float, f_hz: ArrayLike, fs_hz: float
) -> NDArray[np.complex128]:
    """Evaluate a discrete ``k * prod(z - z_i) / prod(z - p_j)`` at ``z = exp(2j pi f / fs)``."""
    z = np.exp(1j * TWO_PI * np.asarray(f_hz, dtype=float) / fs_hz)
    h = np.full(z.shape, complex(k), dtype=complex)
    for r in np.atleast_1d(np.asarray(zeros_z, dtype=complex)):
        h = h * (z - r)
    for r in np.atleast_1d(np.asarray(poles_z, dtype=complex)):
        h = h / (z - r)
    return h


def pair_conjugates(roots: ArrayLike, tol: float = 1e-9) -> NDArray[np.complex128]:
    """Return roots with complex ones sorted in exact conjugate pairs (upper half first).

    Raises ``ValueError`` if a complex root has no conjugate partner within ``tol`` (relative).
    """
    r = list(np.atleast_1d(np.asarray(roots, dtype=complex)))
    out: list[complex] = []
    reals = [x for x in r if abs(x.imag) <= tol * max(1.0, abs(x))]
    cplx = [x for x in r if abs(x.imag) > tol * max(1.0, abs(x))]
    used = [False] * len(cplx)
    for i, x in enumerate(cplx):
        if used[i] or x.imag < 0:
            continue
        best, bi = np.inf, -1
        for j, y in enumerate(cplx):
            if not used[j] and j != i and y.imag < 0:
                d = abs(y - np.conj(x))
                if d < best:
                    best, bi = d, j
        if bi < 0 or best > 1e-6 * max(1.0, abs(x)):
            raise ValueError(f"complex root {x} has no conjugate partner")
        used[i] = used[bi] = True
        m = 0.5 * (x + np.conj(cplx[bi]))
        out.extend([m, np.conj(m)])
    if not all(used[i] for i, x in enumerate(cplx)):
        leftover = [cplx[i] for i in range(len(cplx)) if not used[i]]
        raise ValueError(f"complex roots without conjugate partner: {leftover}")
    out.extend(complex(x.real, 0.0) for x in reals)
    return np.array(out, dtype=complex)


def root_to_hz_q(root: complex) -> tuple[float, float]:
    """Natural frequency in Hz and quality factor Q of a root (Q = |r| / (-2 Re r)); real roots Q=0.5."""
    w = abs(root)
    if w == 0:
        return 0.0, float("nan")
    if abs(root.imag) < 1e-12 * w:
        return w / TWO_PI, 0.5 if root.real < 0 else -0.5
    return w / TWO_PI, w / (-2.0 * root.real) if root.real != 0 else float("inf")


def format_roots_hz(roots: ArrayLike) -> list[str]:
    """Human-readable list of roots: one entry per real root or conjugate pair, in Hz with Q."""
    out = []
    for r in np.atleast_1d(np.asarray(roots, dtype=complex)):
        if r.imag < -1e-12 * max(1.0, abs(r)):
            continue
        f, q = root_to_hz_q(r)
        if f == 0:
            out.append("0 (s = 0)")
        elif abs(r.imag) < 1e-12 * abs(r):
            side = "" if r.real < 0 else " RHP"
            out.append(f"{f:.6g} Hz (real{side})")
        else:
            side = "" if r.real < 0 else " RHP"
            out.append(f"{f:.6g} Hz, Q = {q:.4g}{side}")
    return out


def lti_roots(sys: Any, where: str, *, discrete: bool) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    """Zeros and poles of a SISO python-control LTI system, checked for its time base.

    Parameters
    ----------
    sys : python-control TransferFunction or StateSpace
    where : str
        Prefix of error messages.
    discrete : bool
        Whether a discrete system (``dt > 0``) is expected.

    Raises
    ------
    ValueError
        MIMO, FRD or the wrong time base (callers wrap it in their own error).
    """
    if not (hasattr(sys, "poles") and hasattr(sys, "zeros") and callable(sys)):
        raise ValueError(f"{where}: expected a python-control TransferFunction or StateSpace, got "
                         f"{type(sys).__name__}")
    if getattr(sys, "ninputs", 1) != 1 or getattr(sys, "noutputs", 1) != 1:
        raise ValueError(f"{where}: expected a SISO system, got {sys.noutputs}x{sys.ninputs}")
    dt = getattr(sys, "dt", 0)
    is_discrete = dt is not None and dt is not False and dt != 0
    if is_discrete != discrete:
        kind = "discrete" if is_discrete else "continuous"
        raise ValueError(f"{where}: got a {kind} system (dt={dt!r}); expected "
                         f"{'a discrete one with dt > 0' if discrete else 'a continuous one (dt=0)'}")
    if discrete and (dt is True or dt <= 0):
        raise ValueError(f"{where}: dt={dt!r}; expected the sample time in seconds (> 0)")
    try:
        z = pair_conjugates(np.asarray(sys.zeros(), complex), tol=1e-7)
        p = pair_conjugates(np.asarray(sys.poles(), complex), tol=1e-7)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    return z, p


def _test_points(zeros: NDArray, poles: NDArray) -> NDArray[np.float64]:
    """Three frequencies (rad/s) away from the roots, at their geometric middle."""
    mags = np.abs(np.concatenate([zeros, poles]))
    mags = mags[mags > 0]
    w0 = float(np.exp(np.mean(np.log(mags)))) if mags.size else 1.0
    return w0 * np.array([0.371, 1.13, 3.07])


def gain_from_response(sys: Any, zeros: NDArray, poles: NDArray, points: NDArray) -> float:
    """The ``k`` of ``k prod(x - z) / prod(x - p)`` that reproduces ``sys(x)`` at ``points``.

    Parameters
    ----------
    sys : callable
        ``sys(x)``: the response at a complex point (``s`` or ``z``).
    zeros, poles : ndarray of complex
    points : ndarray of complex
        Evaluation points away from the roots; the median of the real gains is returned.
    """
    ks = []
    for x in points:
        h = complex(np.squeeze(sys(x)))
        ks.append(h * np.prod(x - poles) / np.prod(x - zeros))
    ks = np.array(ks)
    return float(np.median(ks.real))


@dataclass(frozen=True)
class Zpk:
    """A continuous-time zpk model (rad/s) with an optional pure delay.

    Attributes
    ----------
    zeros, poles : ndarray of complex
        Roots in rad/s (conjugate pairs complete).
    k : float
        Gain in the ``k * prod(s - z) / prod(s - p)`` form.
    delay_s : float
        Pure delay in seconds.
    """

    zeros: NDArray[np.complex128] = field(default_factory=lambda: np.zeros(0, complex))
    poles: NDArray[np.complex128] = field(default_factory=lambda: np.zeros(0, complex))
    k: float = 1.0
    delay_s: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "zeros", np.atleast_1d(np.asarray(self.zeros, dtype=complex)))
        object.__setattr__(self, "poles", np.atleast_1d(np.asarray(self.poles, dtype=complex)))
        object.__setattr__(self, "k", float(np.real(self.k)))
        object.__setattr__(self, "delay_s", float(self.delay_s))

    def response(self, f_hz: ArrayLike) -> NDArray[np.complex128]:
        """Complex response at frequencies ``f_hz`` (Hz)."""
        return zpk_response(self.zeros, self.poles, self.k, f_hz, self.delay_s)

    def __mul__(self, other: "Zpk") -> "Zpk":
        return Zpk(
            np.concatenate([self.zeros, other.zeros]),
            np.concatenate([self.poles, other.poles]),
            self.k * other.k,
            self.delay_s + other.delay_s,
        )

    def to_control(self, pade_order: int | None = None):
        """python-control TransferFunction (delay dropped, or as a Padé approximant of that order)."""
        import control  # deferred: import cost

        tf = control.zpk(self.zeros, self.poles, self.k)
        if self.delay_s and pade_order:
            num, den = control.pade(self.delay_s, pade_order)
            tf = tf * control.tf(num, den)
        return tf

    @classmethod
    def from_control(cls, sys: Any, *, delay_s: float = 0.0) -> "Zpk":
        """From a continuous SISO python-control system (``TransferFunction``, ``StateSpace``).

        Roots from ``sys.zeros()`` / ``sys.poles()`` (paired into exact conjugates); the gain of
        the ``k prod(s - z) / prod(s - p)`` form from the response at three test points (no
        polynomial of the whole system is formed here).
        """
        zeros, poles = lti_roots(sys, "Zpk.from_control", discrete=False)
        k = gain_from_response(sys, zeros, poles, 1j * _test_points(zeros, poles))
        return cls(zeros, poles, k, float(delay_s))

    def to_dict(self) -> dict:
        """JSON-friendly form: roots as [re, im] pairs in rad/s."""
        return {
            "zeros_rad_s": [[float(z.real), float(z.imag)] for z in self.zeros],
            "poles_rad_s": [[float(p.real), float(p.imag)] for p in self.poles],
            "k": self.k,
            "delay_s": self.delay_s,
        }

    @classmethod
    def from_dict(cls, d: dict) -> "Zpk":
        """Inverse of :meth:`to_dict`."""
        return cls(
            np.array([complex(a, b) for a, b in d.get("zeros_rad_s", [])], dtype=complex),
            np.array([complex(a, b) for a, b in d.get("poles_rad_s", [])], dtype=complex),
            float(d.get("k", 1.0)),
            float(d.get("delay_s", 0.0)),
        )
