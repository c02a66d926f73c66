"""Goals and masks evaluated on a grid -> values and normalised slacks.

Normalised goal values follow MATLAB systune's convention: ``g <= 1`` means the goal is met, and
``g - 1`` is the (relative) violation.  For each loop goal:

``ugf_hz``            ``max over every gain crossover u of max(lo / u, u / hi)`` (range ``[lo, hi]``, a
                      target is ``target*(1 +- tol)``): an extra crossover outside the range violates
                      the goal and the check's ``note`` names it.  With ``allow_extra_crossovers``
                      only the designated crossover (nearest the goal centre) counts.
``pm_min_deg``        ``pm_min / pm`` (inf when pm <= 0)
``gm_min_db``         ``gm_min / gm`` (inf when gm <= 0 dB); no phase crossover -> 0
``modulus_margin_min`` ``mm_min / mm``
``s_peak_max_db``     ``|S|_max / 10^(max_db/20)``
``s_bounds``          ``max_db``: ``max |S| / 10^(max_db/20)`` over the bound's points (|T| with
                      ``function: T``); ``min_db``: ``10^(min_db/20) / min |S|``
``l_bounds``          the same on the open loop ``|L|``
``gain_stabilised_min_db`` ``peak / 10^(-N/20)`` with ``peak`` the largest local maximum of ``|L|``
                      above the designated UGF (0 when there is none): every resonance beyond the
                      crossover stays at least ``N`` dB below unity
``stable``            1 - (0 if stable else inf): a hard requirement always

The pointing mask is ``level * NSF(f)`` with ``NSF(f) = sqrt(1 + (f_c/f)^4)``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nestdesign.errors import SpecError
from nestdesign.lti.spectra import nsf
from nestdesign.spec.schema import AsdSpec, Goals, Mask

__all__ = ["GoalId", "GoalCheck", "check_goals", "asd_function", "nsf", "mask_asd", "goal_names",
           "gain_peaks_above"]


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
class GoalId:
    """Identifier of one goal: ``name`` (``ugf_hz``, ``s_bounds``, ...), the ``index`` of a list goal
    (``s_bounds[1]``) and the ``view`` it was checked on (None: the designated view, ``"raw"``).

    ``str(gid)`` is the identifier used in files and reports (``s_bounds[1]@raw``).
    """

    name: str
    index: int | None = None
    view: str | None = None

    def __str__(self) -> str:
        return self.name + (f"[{self.index}]" if self.index is not None else "") + (f"@{self.view}" if self.view else "")

    @classmethod
    def parse(cls, text: str) -> "GoalId":
        """Inverse of ``str``: ``"s_bounds[1]@raw"`` -> ``GoalId("s_bounds", 1, "raw")``."""
        base, _, view = str(text).partition("@")
        name, _, idx = base.partition("[")
        return cls(name, int(idx.rstrip("]")) if idx else None, view or None)

    def on_view(self, view: str | None) -> "GoalId":
        """The same goal on another view."""
        return GoalId(self.name, self.index, view)


@dataclass(frozen=True)
class GoalCheck:
    """One goal's verdict: value, limit, normalised value (<= 1 met), whether it is hard, and a
    ``note`` explaining a violation the value alone does not show (an extra crossover)."""

    id: GoalId
    value: float | None
    limit: Any
    normalized: float
    met: bool
    hard: bool
    note: str = ""

    def __post_init__(self) -> None:
        if isinstance(self.id, str):
            object.__setattr__(self, "id", GoalId.parse(self.id))

    @property
    def goal(self) -> str:
        """The goal identifier as text (``str(self.id)``)."""
        return str(self.id)

    def on_view(self, view: str) -> "GoalCheck":
        """The same verdict labelled with another view (``@raw``)."""
        return replace(self, id=self.id.on_view(view))

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form (non-finite numbers become None; ``note`` only when there is one)."""
        def clean(x: Any) -> Any:
            if isinstance(x, float) and not np.isfinite(x):
                return None
            if isinstance(x, tuple):
                return [clean(v) for v in x]
            return x

        out = {
            "goal": self.goal,
            "value": clean(self.value),
            "limit": clean(self.limit),
            "normalized": clean(float(self.normalized)),
            "slack": clean(float(1.0 - self.normalized)),
            "met": bool(self.met),
            "hard": bool(self.hard),
        }
        if self.note:
            out["note"] = self.note
        return out


def goal_names(goals: Goals) -> list[str]:
    """Names of the goals a loop declares (always including ``stable``)."""
    names = ["stable"]
    for n in ("ugf_hz", "pm_min_deg", "gm_min_db", "modulus_margin_min", "s_peak_max_db", "gain_stabilised_min_db"):
        if getattr(goals, n) is not None:
            names.append(n)
    names.extend(f"s_bounds[{i}]" for i in range(len(goals.s_bounds)))
    names.extend(f"l_bounds[{i}]" for i in range(len(goals.l_bounds)))
    return names


def _ratio(num: float, den: float | None) -> float:
    if den is None or not np.isfinite(den) or den <= 0:
        return float("inf")
    return num / den


def _fmt_hz(x: float) -> str:
    return f"{x:.5g}"


def gain_peaks_above(f_hz: NDArray, L: NDArray, f_above: float) -> tuple[NDArray, NDArray]:
    """Local maxima of ``|L|`` strictly above ``f_above``: (frequencies, |L| values).

    A point counts when it is larger than its lower neighbour and not smaller than its upper one
    (the grid end at Nyquist counts when ``|L|`` still rises there).
    """
    a = np.abs(np.asarray(L))
    f = np.asarray(f_hz, float)
    if a.size < 2:
        return np.array([]), np.array([])
    up = np.r_[False, a[1:] > a[:-1]]
    down = np.r_[a[:-1] >= a[1:], True]
    idx = np.flatnonzero(up & down & (f > f_above))
    return f[idx], a[idx]


def _ugf_check(goals: Goals, margins: Any, soft: set[str]) -> GoalCheck:
    lo, hi = goals.ugf_hz.bounds()
    u = margins.ugf_hz

    def g_of(x: float) -> float:
        return max(lo / x if lo > 0 else 0.0, x / hi if np.isfinite(hi) else 0.0)

    g = float("inf") if u is None else g_of(u)
    note = ""
    if u is not None and not goals.allow_extra_crossovers:
        others = [c for c in margins.crossovers_hz if g_of(c) > 1.0 and c != u]
        if others:
            g = max(g, *(g_of(c) for c in others))
            note = (f"gain crossovers at {', '.join(_fmt_hz(c) for c in margins.crossovers_hz)} Hz; "
                    f"outside [{_fmt_hz(lo)}, {_fmt_hz(hi)}] Hz: {', '.join(_fmt_hz(c) for c in others)} Hz "
                    "(allow_extra_crossovers: true if the loop is meant to be phase-stabilised there)")
    elif u is None:
        note = "no gain crossover"
    return GoalCheck(GoalId("ugf_hz"), u, (lo, hi), g, g <= 1.0, "ugf_hz" not in soft, note)


def _band_value(i: int, kind: str, b: Any, f_hz: NDArray, resp: NDArray) -> float:
    """|resp| at the bound's frequency (log interpolation), or its max / min over the bound's band."""
    if b.f_hz is not None:
        if not f_hz[0] <= b.f_hz <= f_hz[-1]:
            raise SpecError(f"{kind}[{i}].f_hz {b.f_hz} is outside the loop's grid {f_hz[0]:.4g}-{f_hz[-1]:.4g} Hz")
        return float(np.exp(np.interp(np.log(b.f_hz), np.log(f_hz), np.log(np.maximum(resp, 1e-300)))))
    sel = (f_hz >= b.band_hz[0]) & (f_hz <= b.band_hz[1])
    if not np.any(sel):
        raise SpecError(f"{kind}[{i}].band_hz {list(b.band_hz)} holds no grid point")
    return float(resp[sel].max() if b.sense == "max" else resp[sel].min())


def _bound_checks(kind: str, bounds: Any, f_hz: NDArray, responses: dict[str, NDArray], soft: set[str]) -> list[GoalCheck]:
    out = []
    for i, b in enumerate(bounds):
        resp = np.abs(responses[getattr(b, "function", "L")])
        val_db = 20 * np.log10(max(_band_value(i, kind, b, f_hz, resp), 1e-300))
        sign = 1.0 if b.sense == "max" else -1.0
        g = 10 ** (sign * (val_db - b.limit_db) / 20.0)
        out.append(GoalCheck(GoalId(kind, i), val_db, b.limit_db, g, g <= 1.0, kind not in soft))
    return out


def check_goals(goals: Goals, margins: Any, f_hz: NDArray, S: NDArray, T: NDArray | None = None,
                L: NDArray | None = None) -> list[GoalCheck]:
    """Evaluate a loop's goals on verified margins and the responses on the verification grid.

    Parameters
    ----------
    goals : Goals
        The loop's goals.
    margins : nestdesign.analysis.margins.Margins
        Margins computed on the verification grid.
    f_hz, S, T, L : ndarray
        Grid, sensitivity, complementary sensitivity (default ``1 - S``) and open loop (default
        ``1/S - 1``).
    """
    S = np.asarray(S)
    T = 1.0 - S if T is None else np.asarray(T)
    L = 1.0 / S - 1.0 if L is None else np.asarray(L)
    soft = set(goals.soft)
    out = [GoalCheck(GoalId("stable"), None if margins.stable is None else float(bool(margins.stable)), True,
                     1.0 if margins.stable else float("inf"), bool(margins.stable), True)]
    if goals.ugf_hz is not None:
        out.append(_ugf_check(goals, margins, soft))
    if goals.pm_min_deg is not None:
        pm = margins.phase_margin_deg
        g = _ratio(goals.pm_min_deg, pm)
        out.append(GoalCheck(GoalId("pm_min_deg"), pm, goals.pm_min_deg, g, g <= 1.0, "pm_min_deg" not in soft))
    if goals.gm_min_db is not None:
        gm = margins.gain_margin_db
        g = 0.0 if gm is None or (isinstance(gm, float) and np.isinf(gm) and gm > 0) else _ratio(goals.gm_min_db, gm)
        out.append(GoalCheck(GoalId("gm_min_db"), gm, goals.gm_min_db, g, g <= 1.0, "gm_min_db" not in soft))
    if goals.modulus_margin_min is not None:
        mm = margins.modulus_margin
        g = _ratio(goals.modulus_margin_min, mm)
        out.append(GoalCheck(GoalId("modulus_margin_min"), mm, goals.modulus_margin_min, g, g <= 1.0,
                             "modulus_margin_min" not in soft))
    if goals.s_peak_max_db is not None:
        sp = margins.s_peak_db
        g = 10 ** ((sp - goals.s_peak_max_db) / 20.0)
        out.append(GoalCheck(GoalId("s_peak_max_db"), sp, goals.s_peak_max_db, g, g <= 1.0,
                             "s_peak_max_db" not in soft))
    if goals.gain_stabilised_min_db is not None:
        n_db = goals.gain_stabilised_min_db
        u = margins.ugf_hz
        if u is None:
            out.append(GoalCheck(GoalId("gain_stabilised_min_db"), None, -n_db, float("inf"), False,
                                 "gain_stabilised_min_db" not in soft, "no gain crossover"))
        else:
            fp, ap = gain_peaks_above(f_hz, L, u)
            peak_db = float(20 * np.log10(ap.max())) if ap.size else None
            g = 0.0 if peak_db is None else 10 ** ((peak_db + n_db) / 20.0)
            note = "" if peak_db is None or g <= 1.0 else (
                f"|L| peaks at {peak_db:+.3g} dB at {_fmt_hz(float(fp[np.argmax(ap)]))} Hz, above the UGF "
                f"{_fmt_hz(u)} Hz (limit {-n_db:+.3g} dB)")
            out.append(GoalCheck(GoalId("gain_stabilised_min_db"), peak_db, -n_db, g, g <= 1.0,
                                 "gain_stabilised_min_db" not in soft, note))
    out.extend(_bound_checks("s_bounds", goals.s_bounds, f_hz, {"S": S, "T": T}, soft))
    out.extend(_bound_checks("l_bounds", goals.l_bounds, f_hz, {"L": L}, soft))
    return out
