"""Goals and masks evaluated on a grid -> values and normalised slacks.

Normalised goal values follow MATLAB systune's convention: ``g <= 1`` means the goal is met, and
``g - 1`` is the (relative) violation.  For each loop goal:

``ugf_hz``            ``max(lo / ugf, ugf / hi)`` (range ``[lo, hi]``, a target is ``target*(1 +- tol)``)
``pm_min_deg``        ``pm_min / pm`` (inf when pm <= 0)
``gm_min_db``         ``gm_min / gm`` (inf when gm <= 0 dB); no phase crossover -> 0
``modulus_margin_min`` ``mm_min / mm``
``s_peak_max_db``     ``|S|_max / 10^(max_db/20)``
``s_bounds``          ``max over the bound's points of |S| / 10^(max_db/20)``
``stable``            1 - (0 if stable else inf): a hard requirement always

The pointing mask is ``level * NSF(f)`` with ``NSF(f) = sqrt(1 + (f_c/f)^4)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.errors import SpecError
from nestdesign.lti.spectra import nsf
from nestdesign.spec.schema import AsdSpec, Goals, Mask

__all__ = ["GoalCheck", "check_goals", "asd_function", "nsf", "mask_asd", "goal_names"]


def mask_asd(mask: Mask, f_hz: ArrayLike) -> NDArray[np.float64]:
    """The pointing mask ``level * NSF(f)`` in rad/sqrt(Hz)."""
    return mask.level_rad_rthz * nsf(f_hz, mask.f_c_hz)


def asd_function(asd: AsdSpec, base_dir: Path | None = None) -> Callable[[NDArray], NDArray]:
    """Return ``f_hz -> ASD`` (rad/sqrt(Hz)) for an ASD spec (see :class:`~nestdesign.spec.AsdSpec`)."""
    m = asd.model
    sc = asd.scale
    if m == "white":
        return lambda f: sc * asd.level * np.ones_like(np.asarray(f, float))
    if m == "power_law":
        return lambda f: sc * asd.level * np.sqrt(1.0 + (asd.f_corner_hz / np.asarray(f, float)) ** asd.alpha)
    if m == "dws_noise":
        return lambda f: sc * asd.level * np.sqrt(1.0 + (asd.f_corner_hz / np.asarray(f, float)) ** 2)
    if m == "ass_noise":
        return lambda f: sc * asd.level * np.sqrt(1.0 + asd.f_corner_hz / np.asarray(f, float))
    if m == "grace_fo_jitter":
        def jitter(f: NDArray) -> NDArray:
            f = np.asarray(f, float)
            return sc * asd.a0 * asd.f0_hz / np.sqrt(f**2 + asd.f_lo_hz**2) / np.sqrt(1.0 + (f / asd.f2_hz) ** 2)

        return jitter
    if m == "file":
        p = Path(asd.path)
        if base_dir is not None and not p.is_absolute():
            p = base_dir / p
        try:
            data = np.loadtxt(p, delimiter=",", comments="#", ndmin=2)
        except (OSError, ValueError) as exc:
            raise SpecError(f"{p}: cannot read ASD file as 'f_hz,asd' CSV ({exc})") from None
        if data.shape[1] < 2 or np.any(data[:, 0] <= 0) or np.any(np.diff(data[:, 0]) <= 0) or np.any(data[:, 1] <= 0):
            raise SpecError(f"{p}: ASD file needs increasing f_hz > 0 and asd > 0 in two columns")
        lf, la = np.log(data[:, 0]), np.log(data[:, 1])
        return lambda f: sc * np.exp(np.interp(np.log(np.asarray(f, float)), lf, la))
    raise SpecError(f"unknown ASD model {m!r}")  # pragma: no cover


@dataclass(frozen=True)
class GoalCheck:
    """One goal's verdict: value, limit, normalised value (<= 1 met) and whether it is hard."""

    goal: str
    value: float | None
    limit: Any
    normalized: float
    met: bool
    hard: bool

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form (non-finite numbers become None)."""
        def clean(x: Any) -> Any:
            if isinstance(x, float) and not np.isfinite(x):
                return None
            if isinstance(x, tuple):
                return [clean(v) for v in x]
            return x

        return {
            "goal": self.goal,
            "value": clean(self.value),
            "limit": clean(self.limit),
            "normalized": clean(float(self.normalized)),
            "slack": clean(float(1.0 - self.normalized)),
            "met": bool(self.met),
            "hard": bool(self.hard),
        }


def goal_names(goals: Goals) -> list[str]:
    """Names of the goals a loop declares (always including ``stable``)."""
    names = ["stable"]
    for n in ("ugf_hz", "pm_min_deg", "gm_min_db", "modulus_margin_min", "s_peak_max_db"):
        if getattr(goals, n) is not None:
            names.append(n)
    names.extend(f"s_bounds[{i}]" for i in range(len(goals.s_bounds)))
    return names


def _ratio(num: float, den: float | None) -> float:
    if den is None or not np.isfinite(den) or den <= 0:
        return float("inf")
    return num / den


def check_goals(goals: Goals, margins: Any, f_hz: NDArray, S: NDArray, T: NDArray | None = None) -> list[GoalCheck]:
    """Evaluate a loop's goals on verified margins and the sensitivity on the verification grid.

    Parameters
    ----------
    goals : Goals
        The loop's goals.
    margins : nestdesign.margins.Margins
        Margins computed on the verification grid.
    f_hz, S, T : ndarray
        Grid and closed-loop responses (``T`` defaults to ``1 - S``).
    """
    T = 1.0 - S if T is None else T
    soft = set(goals.soft)
    out = [GoalCheck("stable", None if margins.stable is None else float(bool(margins.stable)), True,
                     1.0 if margins.stable else float("inf"), bool(margins.stable), True)]
    if goals.ugf_hz is not None:
        lo, hi = goals.ugf_hz.bounds()
        u = margins.ugf_hz
        g = float("inf") if u is None else max(lo / u if lo > 0 else 0.0, u / hi if np.isfinite(hi) else 0.0)
        out.append(GoalCheck("ugf_hz", u, (lo, hi), g, g <= 1.0, "ugf_hz" not in soft))
    if goals.pm_min_deg is not None:
        pm = margins.phase_margin_deg
        g = _ratio(goals.pm_min_deg, pm)
        out.append(GoalCheck("pm_min_deg", pm, goals.pm_min_deg, g, g <= 1.0, "pm_min_deg" not in soft))
    if goals.gm_min_db is not None:
        gm = margins.gain_margin_db
        g = 0.0 if gm is None or (isinstance(gm, float) and np.isinf(gm) and gm > 0) else _ratio(goals.gm_min_db, gm)
        out.append(GoalCheck("gm_min_db", gm, goals.gm_min_db, g, g <= 1.0, "gm_min_db" not in soft))
    if goals.modulus_margin_min is not None:
        mm = margins.modulus_margin
        g = _ratio(goals.modulus_margin_min, mm)
        out.append(GoalCheck("modulus_margin_min", mm, goals.modulus_margin_min, g, g <= 1.0,
                             "modulus_margin_min" not in soft))
    if goals.s_peak_max_db is not None:
        sp = margins.s_peak_db
        g = 10 ** ((sp - goals.s_peak_max_db) / 20.0)
        out.append(GoalCheck("s_peak_max_db", sp, goals.s_peak_max_db, g, g <= 1.0, "s_peak_max_db" not in soft))
    for i, b in enumerate(goals.s_bounds):
        resp = np.abs(S if b.function == "S" else T)
        if b.f_hz is not None:
            if not f_hz[0] <= b.f_hz <= f_hz[-1]:
                raise SpecError(f"s_bounds[{i}].f_hz {b.f_hz} is outside the loop's grid {f_hz[0]:.4g}-{f_hz[-1]:.4g} Hz")
            val = float(np.exp(np.interp(np.log(b.f_hz), np.log(f_hz), np.log(resp))))
        else:
            sel = (f_hz >= b.band_hz[0]) & (f_hz <= b.band_hz[1])
            if not np.any(sel):
                raise SpecError(f"s_bounds[{i}].band_hz {list(b.band_hz)} holds no grid point")
            val = float(resp[sel].max())
        val_db = 20 * np.log10(max(val, 1e-300))
        g = 10 ** ((val_db - b.max_db) / 20.0)
        out.append(GoalCheck(f"s_bounds[{i}]", val_db, b.max_db, g, g <= 1.0, "s_bounds" not in soft))
    return out
