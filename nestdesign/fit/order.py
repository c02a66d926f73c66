"""Order selection: chi-square and residual-whiteness tests, and an information criterion.

A candidate "reaches the noise floor" when

* chi2 / dof <= 1 + ``z`` * sqrt(2 / dof) (the chi-square upper tail at ~``z`` sigma), and
* the residual signs along frequency pass a Wald-Wolfowitz runs test (z-score > -``z``) for
  both the log-magnitude and the phase parts: systematic misfit shows up as long runs
  (waived when chi2 / dof < 0.5: structure that far below the stated sigma is not resolvable).

The smallest model (fewest real parameters) that passes both is preferred; if none passes, the
one with the lowest BIC = n ln(chi2/n) + p ln(n) is returned and the caller warns with its chi2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["runs_z", "whiteness_z", "chi2_threshold", "bic", "Candidate", "choose"]

Z_ACCEPT = 3.0


def runs_z(x: NDArray) -> float:
    """Wald-Wolfowitz runs-test z-score of the signs of ``x`` (negative = too few runs)."""
    sgn = np.asarray(x) > 0
    n1 = int(sgn.sum())
    n2 = sgn.size - n1
    if n1 == 0 or n2 == 0:
        return -np.inf if sgn.size > 1 else 0.0
    runs = 1 + int(np.count_nonzero(sgn[1:] != sgn[:-1]))
    n = n1 + n2
    mu = 2.0 * n1 * n2 / n + 1.0
    var = 2.0 * n1 * n2 * (2.0 * n1 * n2 - n) / (n * n * (n - 1.0))
    return float((runs - mu) / np.sqrt(var)) if var > 0 else 0.0


def whiteness_z(residual: NDArray) -> float:
    """Worse runs-test z of the two halves (log-mag, phase) of a stacked residual vector."""
    n = residual.size // 2
    return min(runs_z(residual[:n]), runs_z(residual[n:]))


def chi2_threshold(dof: int, z: float = Z_ACCEPT) -> float:
    """Upper acceptance bound of chi2 / dof."""
    return 1.0 + z * np.sqrt(2.0 / max(dof, 1))


def bic(chi2: float, n_params: int, n_obs: int) -> float:
    """Bayesian information criterion for a Gaussian likelihood with known sigma."""
    return chi2 + n_params * np.log(n_obs)


@dataclass
class Candidate:
    """One fitted order (kept by :func:`choose`)."""

    nz: int
    np_: int
    n_params: int
    chi2: float
    dof: int
    white_z: float
    result: object

    @property
    def chi2_dof(self) -> float:
        """chi2 per degree of freedom."""
        return self.chi2 / max(self.dof, 1)

    @property
    def passes(self) -> bool:
        """Reaches the noise floor (chi-square and whiteness)."""
        white = self.white_z > -Z_ACCEPT or self.chi2_dof < 0.5
        return self.chi2_dof <= chi2_threshold(self.dof) and white

    def bic(self) -> float:
        """BIC with the noise scale taken from the residual itself (n ln(chi2/n) + p ln n).

        Used only to rank models that do not reach the noise floor: there the misfit, not the
        stated sigma, is the effective noise, and a known-sigma BIC would reward overfitting.
        """
        n = self.dof + self.n_params
        return n * np.log(max(self.chi2, 1e-300) / n) + self.n_params * np.log(n)


def choose(cands: list[Candidate]) -> tuple[Candidate, bool]:
    """Pick the smallest passing candidate (lowest chi2 among equals), else the lowest BIC.

    Returns the candidate and whether it reached the noise floor.
    """
    passing = [c for c in cands if c.passes]
    if passing:
        m = min(c.n_params for c in passing)
        return min((c for c in passing if c.n_params == m), key=lambda c: c.chi2), True
    return min(cands, key=lambda c: c.bic()), False
