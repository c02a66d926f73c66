"""Build simulation configurations from a nestdesign spec (``AxisSimConfig.from_spec``).

Mapping (per axis, loops addressed ``<axis>.dws`` and ``<axis>.aocs``):

* DWS loop plant chain -> the inner closed-loop model: ``model`` (fitted plant, zpk + delay),
  ``zpk``, ``gain``, ``delay`` and ``matrix`` blocks multiply (matrices by their diagonal element of
  the chain's matrix product, i.e. decoupled axes); any other block type is an error.
* DWS controller: the spec's compensator discretised by :meth:`NestedSystem.discrete_compensator`
  (the coefficients the real-time system runs), or re-discretised with the same method when the
  inner rate is overridden (``simulation.inner_rate_hz`` / ``inner_rate_hz=``).  A fractional
  ``computation_delay_samples`` is split into whole samples plus a continuous delay on the plant
  input (exact for a held output).
* AOCS plant chain: matrices before the hexapod ``model`` give the AOCS-side inverse Matrix2
  element, matrices after it Matrix2 (FSM per bench); the hexapod model must be a first-order lag
  with delay (``k / (s + 1/tau)``, DC gain folded into the measurement gain); ``decimator`` gives
  the CIC order (``average`` = order 1) and the AOCS rate; ``closed_loop`` and ``zoh`` are
  implied by the simulation.
* Noise and jitter ASDs from ``requirements.pointing.sources`` (by ASD model ``dws_noise``,
  ``ass_noise``, ``grace_fo_jitter``; the first source of each model, ``model: simulation`` sources
  skipped: they are the budget's view of the simulation's own sources) unless
  ``simulation.jitter.asd`` is given; hexapod
  nonlinearity, jitter simulator and TTL coefficients from ``simulation`` / ``requirements.ttl``.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from nestdesign.analysis.loops import NestedSystem
from nestdesign.analysis.requirements import asd_function
from nestdesign.errors import SimulationError
from nestdesign.export.coefficients import CoefficientSet, read_coefficients
from nestdesign.lti.c2d import discretize
from nestdesign.lti.zpk import Zpk
from nestdesign.sim.config import AxisSimConfig
from nestdesign.sim.coupled import AxisCoupling
from nestdesign.sim.hexapod import HexapodModel
from nestdesign.sim.jitter import JitterModel, JitterSeries, grace_fo_jitter_asd, read_jitter_file
from nestdesign.spec.load import load_spec
from nestdesign.spec.schema import TTL as TtlCoefficients
from nestdesign.spec.schema import Spec

__all__ = [
    "load_any_spec",
    "axis_config_from_spec",
    "configs_from_spec",
    "coupling_from_spec",
    "jitter_from_spec",
    "ttl_from_spec",
    "with_coefficients",
]


def load_any_spec(spec: Any) -> Any:
    """A :class:`~nestdesign.spec.Spec` from a Spec or a path."""

    if isinstance(spec, Spec):
        return spec
    if isinstance(spec, (str, Path)):
        return load_spec(spec)
    raise SimulationError(f"expected a Spec, a spec path, an AxisSimConfig or 'paper'; got {type(spec).__name__}")


def _where(spec: Any, lname: str, i: int | None = None) -> str:
    a, _, n = lname.partition(".")
    tail = f".plant.{i}" if i is not None else ""
    return f"{spec.source_path or 'spec'}: axes.{a}.{n}{tail}"


def _block_zpk(ns: Any, b: Any) -> Zpk:
    """The block's rational model from the plant-block registry (KeyError when it has none)."""
    z = b.block_type.rational(b, ns) if b.role == "lti" else None
    if z is None:
        raise KeyError(b.type)
    return z


def _matrix(ns: Any, b: Any) -> np.ndarray:
    return ns.block_matrix(b.name, b.inverse)


def _dws_matrix(spec: Any, ns: Any, axis: str) -> np.ndarray:
    """Product of the matrix blocks of ``axis``'s DWS plant chain (Matrix1 times the optics)."""
    mat = np.eye(len(ns.axis_names))
    for b in spec.loop(f"{axis}.dws").plant:
        if b.role == "matrix":
            mat = _matrix(ns, b) @ mat
    return mat


def _dws_plant(spec: Any, ns: Any, axis: str, idx: int) -> Zpk:
    lname = f"{axis}.dws"
    z = Zpk([], [], 1.0)
    mat = np.eye(len(ns.axis_names))
    for i, b in enumerate(spec.loop(lname).plant):
        if b.role == "matrix":
            mat = _matrix(ns, b) @ mat
            continue
        try:
            z = z * _block_zpk(ns, b)
        except KeyError:
            raise SimulationError(
                f"{_where(spec, lname, i)}: block type {b.type!r} is not supported in the simulated DWS plant "
                "(expected a rational block, e.g. model, zpk, gain, delay, lowpass, or a matrix)"
            ) from None
    return Zpk(z.zeros, z.poles, z.k * float(mat[idx, idx]), z.delay_s)


def _aocs_chain(spec: Any, ns: Any, axis: str, idx: int) -> dict[str, Any]:
    lname = f"{axis}.aocs"
    before = np.eye(len(ns.axis_names))
    after = np.eye(len(ns.axis_names))
    hexa: Zpk | None = None
    order, fs_out, extra_delay = 1, None, 0.0
    for i, b in enumerate(spec.loop(lname).plant):
        meaning = b.block_type.sampled_meaning(b, ns)
        if meaning.kind == "matrix":
            if hexa is None:
                before = _matrix(ns, b) @ before
            else:
                after = _matrix(ns, b) @ after
        elif meaning.kind == "decimator":
            order, fs_out = meaning.order, meaning.fs_hz
        elif meaning.kind in ("inner_loop", "hold"):
            continue
        elif meaning.kind == "lti":
            z = _block_zpk(ns, b)
            if not z.zeros.size and not z.poles.size:  # static: a gain and/or a delay
                after = after * float(np.real(z.k))
                extra_delay += float(z.delay_s)
                continue
            if hexa is not None:
                raise SimulationError(f"{_where(spec, lname, i)}: a second dynamic block; expected one hexapod model")
            hexa = z
        else:
            raise SimulationError(f"{_where(spec, lname, i)}: block type {b.type!r} is not supported in the simulated AOCS plant")
    if hexa is None:
        raise SimulationError(f"{_where(spec, lname)}.plant: no hexapod model block (type model or zpk)")
    real = [p for p in hexa.poles if abs(p.imag) < 1e-12 * max(1.0, abs(p))]
    if hexa.zeros.size or hexa.poles.size != 1 or len(real) != 1 or not real[0].real < 0:
        raise SimulationError(
            f"{_where(spec, lname)}.plant: the simulated hexapod is a first-order lag with delay; the model has "
            f"zeros {hexa.zeros.tolist()} and poles {hexa.poles.tolist()} (rad/s)"
        )
    p = float(real[0].real)
    return {
        "before": before,
        "after": after,
        "tau_m_s": -1.0 / p,
        "delay_s": hexa.delay_s + extra_delay,
        "dc_gain": hexa.k / -p,
        "aocs_gain": float(before[idx, idx]),
        "m": float(after[idx, idx]),
        "cic_order": order,
        "fs_aocs_hz": fs_out or spec.loop(lname).fs_hz,
    }


def _controller_sos(ns: Any, spec: Any, lname: str, fs_hz: float) -> np.ndarray:

    loop = spec.loop(lname)
    if loop.fs_hz is not None and abs(loop.fs_hz - fs_hz) <= 1e-9 * fs_hz:
        return ns.discrete_compensator(lname).sos
    method, pw = ns.discretization(lname)
    if pw is not None and pw >= fs_hz / 2:
        method, pw = "tustin", None
    return discretize(ns.compensator(lname), fs_hz, method, prewarp_hz=pw).sos


def _sources(spec: Any) -> dict[str, Any]:

    out: dict[str, Any] = {}
    pt = spec.requirements.pointing
    if pt is None:
        return out
    for src in pt.sources.values():
        if src.asd.model == "simulation":  # the budget's view of a simulation source, not an input to it
            continue
        out.setdefault(src.asd.model, (asd_function(src.asd, spec.base_dir()), src.axes))
    return out


def _noise_for(sources: Mapping[str, Any], model: str, axis: str) -> Any:
    hit = sources.get(model)
    if hit is None:
        return None
    fn, axes = hit
    return fn if axes is None or axis in axes else None


def _hexapod_model(tau_m_s: float, delay_s: float, hx: Any) -> HexapodModel:
    """Lag + delay with the spec's nonlinearity (``simulation.hexapod`` / ``jitter_hexapod``)."""
    return HexapodModel(
        tau_m_s, delay_s,
        hx.quantum_rad if hx.enabled else 0.0,
        hx.backlash_rad if hx.enabled else 0.0,
        hx.rate_limit_rad_s if hx.enabled else None,
    )


def axis_config_from_spec(spec: Any, axis: str, *, inner_rate_hz: float | None = None,
                          system: NestedSystem | None = None) -> Any:
    """One :class:`~nestdesign.simulate.AxisSimConfig` from a spec (see module docstring).

    ``system`` (a :class:`NestedSystem` of this spec, e.g. with drawn plants and matrices) is
    used instead of a fresh one with the spec's plant files.
    """

    spec = load_any_spec(spec)
    if axis not in spec.axes:
        raise SimulationError(f"{spec.source_path or 'spec'}: no axis {axis!r} (have {sorted(spec.axes)})")
    ax = spec.axes[axis]
    if ax.dws is None or ax.aocs is None:
        raise SimulationError(f"{spec.source_path or 'spec'}: axes.{axis}: the simulation needs both a dws and an aocs loop")
    ns = system if system is not None else NestedSystem(spec)
    idx = ns.axis_names.index(axis)
    fs = inner_rate_hz or spec.simulation.inner_rate_hz or ax.dws.fs_hz
    if fs is None:
        raise SimulationError(f"{spec.source_path or 'spec'}: axes.{axis}.dws.fs_hz: needed for the simulation")
    plant = _dws_plant(spec, ns, axis, idx)
    cd = float(ax.dws.computation_delay_samples)
    dc = int(math.floor(cd + 1e-12))
    plant = Zpk(plant.zeros, plant.poles, plant.k, plant.delay_s + (cd - dc) / fs)
    ch = _aocs_chain(spec, ns, axis, idx)
    R = int(round(fs / ch["fs_aocs_hz"]))
    if R < 2:
        raise SimulationError(f"axis {axis}: inner rate {fs} Hz is not above the AOCS rate {ch['fs_aocs_hz']} Hz")
    sim = spec.simulation
    hx = sim.hexapod
    hexa = _hexapod_model(ch["tau_m_s"], ch["delay_s"], hx)
    ro = sim.readout
    base = spec.base_dir()
    src = _sources(spec)
    ugf = ax.aocs.goals.ugf_hz
    ugf_hz = float(np.sqrt(np.prod(ugf.bounds()))) if ugf is not None and all(np.isfinite(ugf.bounds())) else None
    return AxisSimConfig(
        name=axis,
        fs_dws_hz=float(fs),
        ass_closed_loop=plant,
        dws_controller_sos=_controller_sos(ns, spec, f"{axis}.dws", float(fs)),
        decimation=R,
        aocs_controller_sos=_controller_sos(ns, spec, f"{axis}.aocs", fs / R),
        m_fsm_from_hex=ch["m"],
        hexapod=hexa,
        jitter_hexapod=_hexapod_model(sim.jitter_hexapod_tau_s, sim.jitter_hexapod_delay_s, sim.jitter_hexapod),
        computation_delay_samples=dc,
        cic_order=ch["cic_order"],
        dws_noise_asd=_noise_for(src, "dws_noise", axis),
        ass_noise_asd=_noise_for(src, "ass_noise", axis),
        aocs_gain=ch["aocs_gain"] * ch["dc_gain"],
        aocs_ugf_hz=ugf_hz,
        jitter_update_s=sim.jitter.update_s,
        # optional (not in every spec schema): SAA-dependent DWS offset, rad per rad
        dws_offset_coupling=sim.dws_offset(axis),
        environment_asd=None if ro.environment is None else asd_function(ro.environment, base),
        qpr2_noise_asd=None if ro.qpr2_noise is None else asd_function(ro.qpr2_noise, base),
        qpr2_gain_error=float(ro.qpr2_gain_error),
        qpr2_offset_rad=float(ro.qpr2_offset_rad),
    )


def coupling_from_spec(spec: Any, *, system: NestedSystem | None = None) -> AxisCoupling | None:
    """The 2x2 axis couplings of a two-axis spec (Matrix2 and its AOCS-side matrix), or None.

    ``M`` (FSM per bench rotation) is the product of the matrix blocks after the hexapod model in
    the AOCS chain, ``B`` the product before it (the AOCS-side inverse); both must be the same
    for the two axes' chains.  The hexapods' DC gains scale the commands.

    Parameters
    ----------
    spec : Spec or path
        The spec.
    system : NestedSystem, optional
        A system of this spec (e.g. with drawn plants and matrices) instead of a fresh one.
    """
    spec = load_any_spec(spec)
    axes = [a for a, ax in spec.axes.items() if ax.dws is not None and ax.aocs is not None]
    ns = system if system is not None else NestedSystem(spec)
    if len(axes) != 2 or len(ns.axis_names) != 2:
        return None
    names = tuple(ns.axis_names)
    chains = {a: _aocs_chain(spec, ns, a, ns.axis_names.index(a)) for a in names}
    c0, c1 = chains[names[0]], chains[names[1]]
    for key in ("before", "after"):
        if not np.allclose(c0[key], c1[key], rtol=1e-12, atol=0):
            raise SimulationError(
                f"{spec.source_path or 'spec'}: the AOCS chains of {names[0]} and {names[1]} use different "
                f"matrices {'before' if key == 'before' else 'after'} the hexapod; the coupled simulation needs one "
                "Matrix2 (use decoupled=True / --decoupled)"
            )
    dws = _dws_matrix(spec, ns, names[0])
    dc = np.array([chains[a]["dc_gain"] for a in names])
    return AxisCoupling.from_matrices(names, c0["after"], c0["before"], dc, dws)


def configs_from_spec(spec: Any, *, inner_rate_hz: float | None = None,
                      system: NestedSystem | None = None) -> dict[str, Any]:
    """Every axis of a spec that has both a dws and an aocs loop (``system``: see
    :func:`axis_config_from_spec`)."""
    spec = load_any_spec(spec)
    axes = [a for a, ax in spec.axes.items() if ax.dws is not None and ax.aocs is not None]
    if not axes:
        raise SimulationError(f"{spec.source_path or 'spec'}: no axis has both a dws and an aocs loop")
    return {a: axis_config_from_spec(spec, a, inner_rate_hz=inner_rate_hz, system=system) for a in axes}


def jitter_from_spec(spec: Any) -> JitterModel | dict[str, JitterSeries]:
    """The jitter model (or recorded series per axis) of ``simulation.jitter``."""

    spec = load_any_spec(spec)
    j = spec.simulation.jitter
    if j.file:
        path = spec.resolve_path(j.file)
        return {a: read_jitter_file(path, a, update_s=j.update_s) for a in spec.axes}
    if j.asd is not None:
        asd = asd_function(j.asd, spec.base_dir())
    else:
        hit = _sources(spec).get("grace_fo_jitter")
        asd = hit[0] if hit else grace_fo_jitter_asd
    return JitterModel(
        asd=asd,
        orbital_line_amplitude_rad=j.orbital_line_amplitude_rad,
        orbital_frequency_hz=j.orbital_frequency_hz,
        n_lines=j.n_lines,
        thruster_rate_per_day=j.thruster_rate_per_day,
        thruster_rate_step_rad_s=tuple(j.thruster_rate_step_rad_s),
        thruster_damping_s=j.thruster_damping_s,
        update_s=j.update_s,
        scale=j.scale,
    )


def ttl_from_spec(spec: Any) -> Any:
    """TTL coefficients of ``requirements.ttl`` (physics-sheet defaults when absent)."""

    spec = load_any_spec(spec)
    t = spec.requirements.ttl
    if t is None:
        return TtlCoefficients()
    return t


def with_coefficients(configs: Mapping[str, Any], coefficients: Any) -> dict[str, Any]:
    """Replace the DWS / AOCS controllers by exported ones (``coefficients.json`` or a CoefficientSet).

    Loops ``<axis>.dws`` and ``<axis>.aocs`` present in the file replace the configuration's SOS;
    their ``fs_hz`` must equal the simulated loop rate (the coefficients are rate-specific).
    """
    cs = coefficients if isinstance(coefficients, CoefficientSet) else read_coefficients(coefficients)
    out = {}
    used = set()
    for axis, cfg in configs.items():
        new = cfg
        for loop, fs, field in (("dws", cfg.fs_dws_hz, "dws_controller_sos"), ("aocs", cfg.fs_aocs_hz, "aocs_controller_sos")):
            lc = cs.loops.get(f"{axis}.{loop}")
            if lc is None:
                continue
            if abs(lc.fs_hz - fs) > 1e-9 * fs:
                raise SimulationError(
                    f"coefficients {axis}.{loop}: fs_hz = {lc.fs_hz:g} Hz, but the simulation runs that loop at "
                    f"{fs:g} Hz (drop --inner-rate or export at that rate)"
                )
            new = replace(new, **{field: np.asarray(lc.sos, float)})
            used.add(f"{axis}.{loop}")
        out[axis] = new
    if not used:
        raise SimulationError(f"coefficients: no loop of {sorted(configs)} (file has {sorted(cs.loops)})")
    return out
