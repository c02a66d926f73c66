"""The GRACE-FO-like lab set-up of the physics sheet as exact frequency-response formulas.

Plain data and functions of ``f_hz`` (Hz; ``s = 2j*pi*f`` inside), delays exact (no Padé).
Section numbers refer to ``shared/reference/physics-sheet.md``; every number there is tagged
[P] paper, [V] verified, [R] recalled or [E] estimate -- these are synthetic-plant defaults,
not measured values.  ``axis`` is ``"h"`` (horizontal / yaw) or ``"v"`` (vertical / pitch).

Used by ``plants/make_examples.py``, by the tests, and later by specs and simulations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.errors import SpecError
from nestdesign.units import TWO_PI

__all__ = [
    "FsmAxis", "FSM_AXES", "fsm_mechanics", "ass_controller", "fsm_ass_closed_loop",
    "TAU_PM_DWS", "DWS_CONTROLLER_RATE_HZ", "TAU_PLANT_DWS", "K_O_DWS", "dws_plant", "dws_open_loop",
    "TAU_M_HEX", "TAU_HEX_S", "AOCS_TS_S", "K_I_AOCS", "hexapod_plant", "aocs_chain", "aocs_open_loop",
    "M_DWS", "M_FSM_FROM_HEX", "M_HEX_FROM_FSM", "dws_matrix", "fsm_from_hex_matrix",
    "jitter_asd", "JITTER", "F_ORB_HZ", "orbital_lines", "THRUSTER",
    "dws_noise_asd", "ass_noise_asd", "TTL", "ttl_length", "nsf",
    "ASS_COMPACT", "AOCS_UGF_HZ", "HEXAPOD_NONLINEARITY", "ass_compact_zpk_parts",
]


def _axis(axis: str) -> str:
    a = str(axis).strip().lower()
    if a not in ("h", "v"):
        raise SpecError(f"axis: expected 'h' or 'v', found {axis!r}")
    return a


def _s(f_hz: ArrayLike) -> NDArray[np.complex128]:
    return 1j * TWO_PI * np.asarray(f_hz, dtype=float)


# ----------------------------------------------------------------------------- FSM + ASS (§1.4, §8)
@dataclass(frozen=True)
class FsmAxis:
    """FSM + ASS inner-loop parameters of one axis (physics sheet §1.4 and §8, all [E])."""

    f_r_hz: float  # loaded mechanical resonance
    k_i: float  # ASS integrator gain, 1/s
    zeta_r: float = 0.03
    f_amp_hz: float = 3000.0  # HV amplifier pole
    tau_in_s: float = 150e-6  # 100 us SGS processing [V, S18] + one 50 us servo cycle [E]
    notch_depth: float = 0.05  # E-727 recommended notch rejection [V, S18]
    notch_zeta_den: float = 0.3


FSM_AXES = {"h": FsmAxis(f_r_hz=1600.0, k_i=2128.0), "v": FsmAxis(f_r_hz=1300.0, k_i=923.0)}


def fsm_mechanics(axis: str, f_hz: ArrayLike) -> NDArray[np.complex128]:
    """Open-loop FSM command -> angle, §1.4: w_r^2/(s^2 + 2 zeta w_r s + w_r^2) / (1 + s/w_amp) e^(-s tau_in)."""
    p = FSM_AXES[_axis(axis)]
    s = _s(f_hz)
    wr = TWO_PI * p.f_r_hz
    return wr**2 / (s**2 + 2 * p.zeta_r * wr * s + wr**2) / (1 + s / (TWO_PI * p.f_amp_hz)) * np.exp(-s * p.tau_in_s)


def ass_controller(axis: str, f_hz: ArrayLike) -> NDArray[np.complex128]:
    """ASS controller C_in = K_i/s N(s), notch at f_r: (s^2 + 2 d z w s + w^2)/(s^2 + 2 z w s + w^2), §1.4."""
    p = FSM_AXES[_axis(axis)]
    s = _s(f_hz)
    wr = TWO_PI * p.f_r_hz
    z = p.notch_zeta_den
    notch = (s**2 + 2 * p.notch_depth * z * wr * s + wr**2) / (s**2 + 2 * z * wr * s + wr**2)
    return p.k_i / s * notch


def fsm_ass_closed_loop(axis: str, f_hz: ArrayLike) -> NDArray[np.complex128]:
    """Physical inner loop C_in G / (1 + C_in G): FSM setpoint -> ASS angle (§1.4, §8)."""
    lg = ass_controller(axis, f_hz) * fsm_mechanics(axis, f_hz)
    return lg / (1 + lg)


# ----------------------------------------------------------------------------- DWS-FSM loop (§1.5)
#: Total DWS-loop delay of §1.5 (phasemeter CIC, ZOH, computation), [E].
TAU_PM_DWS = 125e-6
#: DWS controller rate: 80 MHz / 2**12 (§1.5, inference from §0).
DWS_CONTROLLER_RATE_HZ = 80e6 / 2**12
#: Delay kept in the continuous DWS plant: the 125 us minus one controller sample (= 73.8 us).
#: The discrete loop model adds the other sample itself: the ZOH contributes half a sample and
#: the computation half a sample, so ``dws_plant`` * ZOH * compute = ``TAU_PM_DWS`` in total.
TAU_PLANT_DWS = TAU_PM_DWS - 1.0 / DWS_CONTROLLER_RATE_HZ
#: Outer integrator gains K_o (1/s) reproducing the paper's (UGF, PM), §1.5 [E fitted to P].
K_O_DWS = {"h": 703.5, "v": 678.5}


def dws_plant(axis: str, f_hz: ArrayLike) -> NDArray[np.complex128]:
    """DWS-loop plant seen by a sampled controller: fsm_ass_closed_loop * exp(-s TAU_PLANT_DWS).

    DWS gain normalised to 1 rad/rad (the physical gain sits in :data:`M_DWS`, §1.5).
    """
    return fsm_ass_closed_loop(axis, f_hz) * np.exp(-_s(f_hz) * TAU_PLANT_DWS)


def dws_open_loop(axis: str, f_hz: ArrayLike) -> NDArray[np.complex128]:
    """Reference DWS open loop of §1.5/§8: K_o/s * fsm_ass_closed_loop * exp(-s 125 us)."""
    a = _axis(axis)
    s = _s(f_hz)
    return K_O_DWS[a] / s * fsm_ass_closed_loop(a, f_hz) * np.exp(-s * TAU_PM_DWS)


# ----------------------------------------------------------------------------- hexapod / AOCS (§3.2)
#: Lumped motion-profile lag tau_m (s), fitted so C = K_i/s gives the paper's AOCS (UGF, PM) [E].
TAU_M_HEX = {"h": 0.774, "v": 0.431}
#: Computation + TCP latency (0.05 s) + hexapod trajectory start (0.05 s), §3.2 [E].
TAU_HEX_S = 0.10
#: AOCS sample time 2**25 / 80 MHz = 0.419 s (2.384 Hz), §0 [E inference].
AOCS_TS_S = 2**25 / 80e6
#: AOCS integrator gains (1/s), §3.2 [E].
K_I_AOCS = {"h": 0.4456, "v": 0.3972}


def hexapod_plant(axis: str, f_hz: ArrayLike) -> NDArray[np.complex128]:
    """Hexapod command -> attitude: exp(-0.1 s) / (1 + s tau_m), §3.2.

    The CIC4 decimator and the ZOH of the AOCS chain are separate blocks (:func:`aocs_chain`).
    """
    s = _s(f_hz)
    return np.exp(-s * TAU_HEX_S) / (1 + s * TAU_M_HEX[_axis(axis)])


def aocs_chain(axis: str, f_hz: ArrayLike) -> NDArray[np.complex128]:
    """Full AOCS chain of §3.2/§8: sinc^4(f Ts) e^(-2 Ts s) (1 - e^(-s Ts))/(s Ts) * hexapod_plant."""
    f = np.asarray(f_hz, dtype=float)
    s = _s(f)
    ts = AOCS_TS_S
    cic = np.sinc(f * ts) ** 4 * np.exp(-2 * ts * s)
    zoh = (1 - np.exp(-s * ts)) / (s * ts)
    return cic * zoh * hexapod_plant(axis, f)


def aocs_open_loop(axis: str, f_hz: ArrayLike) -> NDArray[np.complex128]:
    """Reference AOCS open loop K_i/s * aocs_chain (§3.2)."""
    a = _axis(axis)
    return K_I_AOCS[a] / _s(f_hz) * aocs_chain(a, f_hz)


# ----------------------------------------------------------------------------- matrices (§2.4, §3.3)
def _rot(phi_rad: float) -> NDArray[np.float64]:
    c, s = np.cos(phi_rad), np.sin(phi_rad)
    return np.array([[c, -s], [s, c]])


def dws_matrix(g_dws: float = 1e4, eps: float = -0.05, phi_deg: float = 3.0, inc_deg: float = 22.5) -> NDArray[np.float64]:
    """M_dws = G diag(1, 1+eps) R(phi) diag(2, 2 cos i): rad DWS per rad FSM, §2.4 [E]."""
    i = np.deg2rad(inc_deg)
    return g_dws * np.diag([1.0, 1.0 + eps]) @ _rot(np.deg2rad(phi_deg)) @ np.diag([2.0, 2.0 * np.cos(i)])


def fsm_from_hex_matrix(psi_deg: float = 2.0, g: float = 0.03, inc_deg: float = 22.5) -> NDArray[np.float64]:
    """M_fsm<-hex = -diag(1/2, 1/(2 cos i)) R(-psi) diag(1, 1+g), §3.3 [E]."""
    i = np.deg2rad(inc_deg)
    return -np.diag([0.5, 0.5 / np.cos(i)]) @ _rot(-np.deg2rad(psi_deg)) @ np.diag([1.0, 1.0 + g])


#: §2.4 default, ~[[19973, -967], [994, 17530]].
M_DWS = dws_matrix()
#: §3.3 default, ~[[-0.4997, -0.0180], [0.0189, -0.5571]].
M_FSM_FROM_HEX = fsm_from_hex_matrix()
#: Its inverse, used by the AOCS, ~[[-1.999, 0.064], [-0.068, -1.793]].
M_HEX_FROM_FSM = np.linalg.inv(M_FSM_FROM_HEX)
for _m in (M_DWS, M_FSM_FROM_HEX, M_HEX_FROM_FSM):
    _m.setflags(write=False)


# ----------------------------------------------------------------------------- disturbances (§4, §8)
#: Broadband jitter ASD parameters, §4.2 [E]: A0 (rad/sqrt(Hz)) at f0, low corner, roll-off corner.
JITTER = {"a0_rad_rthz": 50e-6, "f0_hz": 1e-3, "f_lo_hz": 0.05e-3, "f2_hz": 20e-3}
#: GRACE orbital frequency (94.45 min period), §4.1 [E from S25].
F_ORB_HZ = 0.1765e-3
#: Thruster impulses, §4.2 [E]: Poisson rate per day, rate step size (rad/s), AOCS damping time.
THRUSTER = {"rate_per_day": (1e2, 1e3), "rate_step_rad_s": (1e-6, 5e-6), "damping_s": 100.0}


def jitter_asd(f_hz: ArrayLike) -> NDArray[np.float64]:
    """Broadband pointing-jitter ASD (rad/sqrt(Hz)), §4.2: A0 f0 / sqrt(f^2 + f_lo^2) / sqrt(1 + (f/f2)^2)."""
    f = np.asarray(f_hz, dtype=float)
    j = JITTER
    return j["a0_rad_rthz"] * j["f0_hz"] / np.sqrt(f**2 + j["f_lo_hz"] ** 2) / np.sqrt(1 + (f / j["f2_hz"]) ** 2)


def orbital_lines(n_max: int = 10) -> list[tuple[float, float]]:
    """Orbital-harmonic jitter lines (frequency Hz, amplitude rad): 100 urad / n at n f_orb, §4.2."""
    return [(n * F_ORB_HZ, 100e-6 / n) for n in range(1, n_max + 1)]


def dws_noise_asd(f_hz: ArrayLike) -> NDArray[np.float64]:
    """DWS sensor noise, angle-equivalent (rad/sqrt(Hz)), §8: 3 nrad sqrt(1 + (20 mHz / f)^2)."""
    f = np.asarray(f_hz, dtype=float)
    return 3e-9 * np.sqrt(1 + (20e-3 / f) ** 2)


def ass_noise_asd(f_hz: ArrayLike) -> NDArray[np.float64]:
    """ASS sensor noise (rad/sqrt(Hz)), §8: 3 nrad sqrt(1 + 1 Hz / f)."""
    f = np.asarray(f_hz, dtype=float)
    return 3e-9 * np.sqrt(1 + 1.0 / f)


# ----------------------------------------------------------------------------- simulation defaults
#: Compact inner closed loops, §1.4 [E] (least-squares fits of the full model up to 2 kHz):
#: h: second order (f_b, zeta_b) with delay; v: first order (f_p) with delay.
ASS_COMPACT = {"h": {"f_hz": 838.0, "zeta": 0.52, "delay_s": 274e-6}, "v": {"f_hz": 232.0, "zeta": None, "delay_s": 377e-6}}
#: The paper's SAA-AOCS UGFs [P] (upper edge of the pointing-rms band, paper eq. 3).
AOCS_UGF_HZ = {"h": 67e-3, "v": 62e-3}
#: Hexapod nonlinearity defaults, §3.2 [E] (tuned towards the paper's +-40 urad [P]).
HEXAPOD_NONLINEARITY = {"quantum_rad": 2.5e-6, "backlash_rad": 10e-6, "rate_limit_rad_s": 10e-3}


def ass_compact_zpk_parts(axis: str) -> tuple[list[complex], float, float]:
    """Poles (rad/s), gain and delay of the compact inner closed loop of ``axis`` (unit DC gain)."""
    c = ASS_COMPACT[_axis(axis)]
    w = TWO_PI * c["f_hz"]
    if c["zeta"] is None:
        return [complex(-w)], w, c["delay_s"]
    r = w * (-c["zeta"] + 1j * np.sqrt(1 - c["zeta"] ** 2))
    return [r, np.conj(r)], w**2, c["delay_s"]


# ----------------------------------------------------------------------------- TTL (§6), NSF (§5)
#: Synthetic TTL factors, §6 [E]: pitch alpha, yaw beta in rad, LPS in m.
TTL = {"a1_m_rad": 50e-6, "a2_m_rad2": 0.3, "b1_m_rad": -30e-6, "b2_m_rad2": 0.2}


def ttl_length(alpha_rad: ArrayLike, beta_rad: ArrayLike) -> NDArray[np.float64]:
    """Tilt-to-length path-length error (m), §6: a1 alpha + a2 alpha^2 + b1 beta + b2 beta^2."""
    a = np.asarray(alpha_rad, dtype=float)
    b = np.asarray(beta_rad, dtype=float)
    t = TTL
    return t["a1_m_rad"] * a + t["a2_m_rad2"] * a**2 + t["b1_m_rad"] * b + t["b2_m_rad2"] * b**2


def nsf(f_hz: ArrayLike) -> NDArray[np.float64]:
    """LRI noise shaping function sqrt(1 + (3 mHz / f)^4), §5 [R]."""
    f = np.asarray(f_hz, dtype=float)
    return np.sqrt(1 + (3e-3 / f) ** 4)
