"""Pointing-error budget of an axis: every source's ASD through its closed-loop path, the NSF mask
margin and the band-limited rms, for the nested design and for the FSM-only one (AOCS open).

Discrete sources (orbital lines) enter the rms as line powers, not as an ASD on the grid
(:class:`~nestdesign.analysis.sources.LineSet`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np
from numpy.typing import NDArray

from nestdesign.analysis.loops import NestedSystem
from nestdesign.analysis.requirements import mask_asd
from nestdesign.analysis.sources import LineSet, path_factor_value, source_spectrum
from nestdesign.lti.spectra import band_limited_rms
from nestdesign.spec.requirements import SIMULATION_FACTORS
from nestdesign.spec.schema import Spec

__all__ = ["PointingBudget", "pointing_budget", "fsm_only_budgets"]


@dataclass
class PointingBudget:
    """Pointing-error ASD budget of one axis."""

    axis: str
    f_hz: NDArray
    contributions: dict[str, NDArray]
    total: NDArray
    mask: NDArray
    band_hz: tuple[float, float]
    worst_margin_db: float
    worst_margin_hz: float
    rms_rad: float | None
    rms_band_hz: tuple[float, float] | None
    lines: dict[str, LineSet] = field(default_factory=dict)
    """Discrete sources (orbital lines) at the pointing: in ``rms_rad``, not in ``total``/the mask."""

    def band_rms(self, lo: float, hi: float) -> float:
        """Band-limited rms over ``[lo, hi]`` (continuous part plus the lines in the band)."""
        ms = band_limited_rms(self.f_hz, self.total, lo, hi, method="powerlaw") ** 2
        return math.sqrt(ms + sum(ls.power_in(lo, hi) for ls in self.lines.values()))

    @property
    def meets_mask(self) -> bool:
        """True when the total ASD stays below the mask on the whole band."""
        return self.worst_margin_db >= 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary (no arrays)."""
        return {
            "band_hz": list(self.band_hz),
            "worst_margin_db": self.worst_margin_db,
            "worst_margin_hz": self.worst_margin_hz,
            "meets_mask": self.meets_mask,
            "rms_rad": self.rms_rad,
            "rms_band_hz": None if self.rms_band_hz is None else list(self.rms_band_hz),
            "contributions_rms_rad": {
                **{k: band_limited_rms(self.f_hz, v, *self.rms_band_hz, method="powerlaw") if self.rms_band_hz
                   else None for k, v in self.contributions.items()},
                **{k: math.sqrt(ls.power_in(*self.rms_band_hz)) if self.rms_band_hz else None
                   for k, ls in self.lines.items()},
            },
        }



def pointing_budget(system: NestedSystem, axis: str, *, n_points: int = 400) -> PointingBudget | None:
    """Pointing-error ASD budget of one axis (None when the spec has no pointing requirement).

    Every source of ``requirements.pointing.sources`` is its ASD (or, for discrete lines, its line
    powers) times the magnitude of its path (``S.<loop>``/``T.<loop>`` closed-loop factors on the
    sampled view, simulation path factors, numbers); the total is their root sum square.

    Parameters
    ----------
    system : NestedSystem
        The loops (and parameters) to evaluate.
    axis : str
        The axis.
    n_points : int
        Log-spaced frequencies over the mask band and the rms band.

    Returns
    -------
    PointingBudget or None
    """
    req = system.spec.requirements.pointing
    if req is None:
        return None
    band = req.mask.band_hz
    lo = band[0]
    hi = band[1]
    rms_band = req.rms_band(axis)
    if rms_band:
        lo, hi = min(lo, rms_band[0]), max(hi, rms_band[1])
    f = np.geomspace(lo, hi, n_points)
    contributions: dict[str, NDArray] = {}
    lines: dict[str, LineSet] = {}
    sim = system.spec.simulation
    on_grid: dict[str, Any] = {}  # each loop's response on f, shared by the sources' S and T factors

    def loop_factor(factor: str, ff: NDArray) -> NDArray:
        fn, _, loop_name = factor.partition(".")
        if ff is not f or getattr(system.spec.axes[axis], loop_name) is None:
            return system.closed_loop_factor(axis, factor, ff, view="sampled")
        if loop_name not in on_grid:
            on_grid[loop_name] = system.loop_response(f"{axis}.{loop_name}", f, view="sampled")
        r = on_grid[loop_name]
        return r.S if fn == "S" else r.T

    def path(through: tuple, ff: NDArray) -> NDArray:
        gain = np.ones(ff.shape, complex)
        for factor in through:
            if factor in SIMULATION_FACTORS:
                gain = gain * path_factor_value(factor, axis, sim)
            elif isinstance(factor, str):
                gain = gain * loop_factor(factor, ff)
            else:
                gain = gain * float(factor)
        return gain

    for name, src in req.sources.items():
        if src.axes is not None and axis not in src.axes:
            continue
        spectrum = source_spectrum(src.asd, sim, system.spec.base_dir())
        if isinstance(spectrum, LineSet):  # discrete lines: powers at the path's gain (no ASD)
            lines[name] = LineSet(spectrum.f_hz, np.abs(path(src.through, spectrum.f_hz)) * spectrum.amplitude)
            continue
        contributions[name] = np.abs(path(src.through, f)) * spectrum(f)
    total = np.sqrt(sum(c**2 for c in contributions.values())) if contributions else np.zeros_like(f)
    mask = mask_asd(req.mask, f)
    sel = (f >= band[0]) & (f <= band[1])
    with np.errstate(divide="ignore"):
        margin_db = 20 * np.log10(mask[sel] / np.maximum(total[sel], 1e-300))
    k = int(np.argmin(margin_db))
    pb = PointingBudget(axis, f, contributions, total, mask, tuple(band), float(margin_db[k]), float(f[sel][k]),
                        None, rms_band, lines)
    if rms_band:
        pb.rms_rad = pb.band_rms(*rms_band)  # power-law integration, exact for power laws, plus the lines
    return pb


def fsm_only_budgets(spec: Spec, params: Mapping[str, float] | None = None, *,
                     plants: Mapping[str, Any] | None = None, matrices: Mapping[str, Any] | None = None,
                     coupling_tol: float = 1e-12) -> dict[str, PointingBudget]:
    """Pointing budgets of the FSM-only design: the same spec with every AOCS loop removed.

    Factors ``S.aocs`` / ``T.aocs`` of the sources' paths then evaluate to 1 / 0 (the loop is open),
    which is what "FSM only" means in the paper's comparison.  Returns ``{}`` when the spec has no
    pointing requirement or no AOCS loop.

    Parameters
    ----------
    spec : nestdesign.spec.Spec
        The nested design.
    params : mapping, optional
        Tuned parameter values (``axis.loop.block.param`` -> value); AOCS entries are dropped.
    plants, matrices : mapping, optional
        Plant / matrix overrides, as :func:`analyze`.
    coupling_tol : float
        As :func:`analyze`.

    Returns
    -------
    dict
        Axis -> :class:`PointingBudget`.
    """
    if spec.requirements.pointing is None or not any(ax.aocs is not None for ax in spec.axes.values()):
        return {}
    axes = {a: ax.model_copy(update={"aocs": None}) for a, ax in spec.axes.items()}
    reduced = spec.model_copy(update={"axes": axes})
    keep = {k: v for k, v in (params or {}).items() if k.split(".")[1] != "aocs"}
    system = NestedSystem(reduced, keep, plants=dict(plants or {}), matrices=dict(matrices or {}),
                          coupling_tol=coupling_tol)
    out = {}
    for a in reduced.axes:
        pb = pointing_budget(system, a)
        if pb is not None:
            out[a] = pb
    return out
