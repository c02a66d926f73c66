"""The normalised fitting problem shared by the search, the starts and the verdict."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from nestdesign.fit.delay import DelaySpec

__all__ = ["Problem", "q_max_for", "Q_MAX_MIN"]


@dataclass(frozen=True)
class Problem:
    s: NDArray[np.complex128]
    h: NDArray[np.complex128]  # data with fixed roots divided out
    sigma: NDArray[np.float64]
    w0: float
    stable: bool
    delay: DelaySpec
    n_obs: int
    robust: bool = False
    q_max: float = np.inf


#: Quality-factor cap of free complex poles: at least Q_MAX_MIN, else 4 / (median log spacing)
#: -- a resonance much narrower than the sampling is unidentifiable and would only fit noise.
Q_MAX_MIN = 50.0


def q_max_for(f_hz: NDArray) -> float:
    d = float(np.median(np.diff(np.log(f_hz)))) if f_hz.size > 1 else 1.0
    return max(Q_MAX_MIN, 4.0 / max(d, 1e-12))



def tau_bounds(prob: Problem) -> tuple[float, float] | None:
    """Normalised delay bounds of the NLS, ``None`` when the delay is fixed."""
    return None if prob.delay.fixed else (prob.delay.lo * prob.w0, prob.delay.hi * prob.w0)
