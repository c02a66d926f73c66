"""Loop measurements: from what an analyzer measures around a closed loop to L and to the plant P.

Sign conventions
----------------
nestdesign uses negative feedback with open-loop gain ``L = C * P``, ``S = 1/(1 + L)``,
``T = L/(1 + L)``.  A loop is measured by adding the analyzer's source ``d`` at a summing point
inside the closed loop -- in the paper's DWS-FSM loop at the FSM setpoint, i.e. between the DWS
controller output and the FSM (ASS) command input.  Name the two signals at that point:

``x`` ("after")
    the signal leaving the summing point, ``x = u + d`` (the FSM setpoint actually applied);
``u`` ("before")
    the signal arriving at the summing point from the loop (the controller output).

Going once round the loop from ``x`` back to ``u`` passes the plant and the controller *with the
loop's minus sign*: ``u = -L x``.  Hence, for an analyzer whose Frequency Response is ``B/A``
(SR785: channel 2 / channel 1):

=====================  =====================  ===========================  ===================
``measured``           A, B                   analyzer reads               L from the reading m
=====================  =====================  ===========================  ===================
``"before/after"``     A = x, B = u           ``u/x = -L``                 ``L = -m``
``"after/before"``     A = u, B = x           ``x/u = -1/L``               ``L = -1/m``
``"after/injection"``  A = d, B = x           ``x/d = S = 1/(1+L)``        ``L = 1/m - 1``
``"before/injection"`` A = d, B = u           ``u/d = -T = -L/(1+L)``      ``L = -m/(1+m)``
=====================  =====================  ===========================  ===================

So with the usual wiring (A after the injection sum, B before it) the analyzer shows ``-L``:
at low frequency, where ``|L| >> 1`` and an integrator gives ``L ~ K/(j w)`` (phase -90 deg),
the display reads +90 deg; the unity-gain frequency is where the display crosses 0 dB, and the
phase margin is the displayed phase there (``PM = 180 deg + arg L = arg(-L)`` wrapped to
(-180, 180]).

Quality propagation: for the two ratio forms the relative error of ``L`` equals that of the
reading, and every quality field is kept.  For the two injection forms it is rescaled to first
order -- ``sigma_L = sigma_m / |1 - m|`` (after/injection) and ``sigma_L = sigma_m / |1 + m|``
(before/injection) -- and stored as ``normalized_variance = sigma_L**2`` (other quality fields
are dropped because they no longer describe ``L``).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, Callable, Literal, Union

import numpy as np
from numpy.typing import NDArray

from nestdesign.errors import AnalysisError
from nestdesign.lti.zpk import Zpk
from nestdesign.response import FrequencyResponse
from nestdesign.units import TWO_PI

__all__ = ["open_loop_from_injection", "plant_from_open_loop", "MEASURED_QUANTITIES"]

Measured = Literal["before/after", "after/before", "after/injection", "before/injection"]
MEASURED_QUANTITIES: tuple[str, ...] = ("before/after", "after/before", "after/injection", "before/injection")

Controller = Union[Zpk, FrequencyResponse, Callable[[NDArray[np.float64]], Any], Any]


def _label(r: FrequencyResponse) -> str:
    return r.source.path if r.source else (r.name or "<response>")


def _check_finite(r: FrequencyResponse, h: NDArray, what: str) -> None:
    bad = ~np.isfinite(h)
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        raise AnalysisError(f"{_label(r)}: {what} is singular at {r.f_hz[i]:.6g} Hz (index {i})")


def open_loop_from_injection(
    response: FrequencyResponse, *, measured: Measured = "before/after"
) -> FrequencyResponse:
    """Open-loop gain ``L`` from a closed-loop injection measurement.

    Parameters
    ----------
    response : FrequencyResponse
        The analyzer reading ``m`` (its ``B/A`` ratio), e.g. read with
        :func:`nestdesign.read_response`.
    measured : str, optional
        Which ratio ``m`` is (see the module docstring for the signal names): ``"before/after"``
        (default, ``m = -L``), ``"after/before"`` (``m = -1/L``), ``"after/injection"``
        (``m = S``) or ``"before/injection"`` (``m = -T``).

    Returns
    -------
    FrequencyResponse
        ``L`` on the same grid, with provenance kept and ``metadata["loop_measurement"]``
        recording the conversion; quality propagated as described in the module docstring.

    Raises
    ------
    AnalysisError
        If ``measured`` is unknown or ``L`` is singular at some frequency (e.g. ``m = 0`` for
        ``"after/before"`` or ``m = -1`` for ``"before/injection"``).
    """
    if measured not in MEASURED_QUANTITIES:
        raise AnalysisError(
            f"open_loop_from_injection: measured={measured!r}; expected one of {MEASURED_QUANTITIES}"
        )
    m = response.h
    with np.errstate(divide="ignore", invalid="ignore"):
        if measured == "before/after":
            L, gain = -m, None
        elif measured == "after/before":
            L, gain = -1.0 / m, None
        elif measured == "after/injection":
            L, gain = 1.0 / m - 1.0, 1.0 / np.abs(1.0 - m)
        else:
            L, gain = -m / (1.0 + m), 1.0 / np.abs(1.0 + m)
    _check_finite(response, L, f"L from {measured!r}")
    meta = dict(response.metadata)
    meta["loop_measurement"] = {"measured": measured, "converted_to": "open_loop_L"}
    name = f"L({response.name})" if response.name else "L"
    if gain is None:
        return replace(response, h=L, metadata=meta, name=name)
    sigma = response.relative_sigma()
    out = replace(response.with_h(L, name=name), metadata=meta)
    if sigma is None:
        return out
    nv = (sigma * gain) ** 2
    _check_finite(response, nv, "the propagated relative variance of L")
    return replace(out, normalized_variance=nv)


def _controller_response(controller: Controller, f_hz: NDArray[np.float64], where: str) -> NDArray:
    if isinstance(controller, FrequencyResponse):
        same = controller.n_points == f_hz.size and np.allclose(controller.f_hz, f_hz, rtol=1e-9, atol=0)
        if not same:
            raise AnalysisError(
                f"{where}: the controller response ({_label(controller)}, {controller.n_points} "
                f"points) is not on the grid of the open loop ({f_hz.size} points)"
            )
        return controller.h
    if isinstance(controller, Zpk):
        return controller.response(f_hz)
    try:
        import control  # deferred: import cost
    except ImportError:  # pragma: no cover - control is a dependency
        control = None
    if control is not None and isinstance(controller, control.LTI):
        if controller.ninputs != 1 or controller.noutputs != 1:
            raise AnalysisError(f"{where}: the controller must be SISO, found "
                                f"{controller.noutputs}x{controller.ninputs}")
        w = TWO_PI * f_hz
        x = np.exp(1j * w * controller.dt) if control.isdtime(controller, strict=True) else 1j * w
        return np.asarray(controller(x), dtype=complex).reshape(-1)
    if callable(controller):
        try:
            c = np.asarray(controller(f_hz), dtype=complex)
        except (TypeError, ValueError) as exc:
            raise AnalysisError(f"{where}: the controller callable failed on f_hz ({exc})") from exc
        c = np.broadcast_to(c, f_hz.shape) if c.ndim == 0 else c.reshape(-1)
        if c.shape != f_hz.shape:
            raise AnalysisError(
                f"{where}: the controller callable returned {c.size} values for {f_hz.size} frequencies"
            )
        return c
    raise AnalysisError(
        f"{where}: controller must be a Zpk, a FrequencyResponse, a python-control LTI or a "
        f"callable f_hz -> complex, found {type(controller).__name__}"
    )


def plant_from_open_loop(response: FrequencyResponse, controller: Controller) -> FrequencyResponse:
    """Plant ``P = L / C`` from a measured open loop ``L`` and the known controller ``C``.

    Parameters
    ----------
    response : FrequencyResponse
        The open-loop gain ``L`` (e.g. from :func:`open_loop_from_injection`), negative-feedback
        convention ``L = C * P``.
    controller : Zpk, FrequencyResponse, python-control LTI or callable
        ``C`` as a :class:`~nestdesign.zpk.Zpk` (rad/s), a response on the same grid, a SISO
        python-control system (continuous: evaluated at ``s = j w``; discrete: at
        ``z = exp(j w dt)``), or a callable taking ``f_hz`` (Hz) and returning complex values.

    Returns
    -------
    FrequencyResponse
        ``P`` on the same grid.  ``C`` is exact, so the relative error of ``P`` equals that of
        ``L`` and every quality field is kept.

    Raises
    ------
    AnalysisError
        If the controller cannot be evaluated on the grid or is zero/non-finite somewhere.
    """
    where = f"plant_from_open_loop({_label(response)})"
    c = _controller_response(controller, response.f_hz, where)
    bad = ~np.isfinite(c) | (c == 0)
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        raise AnalysisError(f"{where}: controller is {complex(c[i])!r} at {response.f_hz[i]:.6g} Hz; cannot divide")
    meta = dict(response.metadata)
    meta["loop_measurement"] = {**dict(meta.get("loop_measurement", {})), "converted_to": "plant_P"}
    name = f"P({response.name})" if response.name else "P"
    return replace(response, h=response.h / c, metadata=meta, name=name)
