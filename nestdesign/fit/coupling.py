"""Frequency-flat 2x2 coupling matrices (Matrix1 QPR -> FSM, Matrix2 FSM -> hexapod).

Each element is a real static gain ``m_ij`` estimated by weighted least squares over the band:
``m = sum(w Re h) / sum(w)`` with ``w = 1 / (sigma |h|)^2`` (sigma per quadrature, :mod:`.weights`) when the data carry quality
figures (uniform otherwise); its 1-sigma is ``1/sqrt(sum w)`` inflated by sqrt(chi2/dof) when
the scatter exceeds the stated noise, or the standard error of the mean without quality figures.

Two elements measured on the same frequency grid (one sweep reading both outputs of a driven
input) can share noise; their covariance is ``rho sum(sqrt(w_a w_b)) / (W_a W_b)`` (each factor
inflated like its sigma), with ``rho`` the correlation of the normalised real residuals
``Re(h - m) sqrt(w)`` over the common points (the sample covariance of ``Re h`` over ``n`` without
quality figures); elements on different grids are uncorrelated.  The 4x4 ``covariance`` (row-major
elements) is what ``uncertainty: fit`` draws from.

The matrix is decomposed as ``M = R(theta) S`` (polar decomposition via the SVD, S symmetric
positive definite): rotation angle theta, mean gain sqrt|det M|, gain mismatch
(s1 - s2)/(s1 + s2) of the singular values, and whether det M < 0 (a reflection).
"""

from __future__ import annotations

import warnings
from typing import Any, Mapping

import numpy as np
from numpy.typing import NDArray

from nestdesign.errors import FitError, FitQualityWarning
from nestdesign.fit.order import chi2_threshold
from nestdesign.fit.weights import data_weights
from nestdesign.plant import CouplingMatrix
from nestdesign.provenance import provenance_record
from nestdesign.response import FrequencyResponse

__all__ = ["fit_coupling_matrix", "polar_decomposition", "element_covariance", "FLAT_TOLERANCE"]

#: Largest departure of any element from the flat estimate, relative to the largest element,
#: accepted without a warning.
FLAT_TOLERANCE = 0.05


def polar_decomposition(m: NDArray) -> tuple[float, float, float, bool]:
    """(rotation_deg, gain, gain_mismatch, reflection) of a real 2x2 matrix."""
    u, sv, vt = np.linalg.svd(m)
    r = u @ vt
    theta = float(np.degrees(np.arctan2(r[1, 0], r[0, 0])))
    gain = float(np.sqrt(abs(np.linalg.det(m))))
    mismatch = float((sv[0] - sv[1]) / (sv[0] + sv[1])) if sv.sum() > 0 else 0.0
    return theta, gain, mismatch, bool(np.linalg.det(m) < 0)


def _elements(response_matrix: Any) -> dict[tuple[int, int], FrequencyResponse]:
    if isinstance(response_matrix, Mapping):
        elems = dict(response_matrix)
    elif hasattr(response_matrix, "element") and hasattr(response_matrix, "h"):
        h = np.asarray(response_matrix.h)
        if h.ndim != 3 or h.shape[1:] != (2, 2):
            raise FitError(f"fit_coupling_matrix: expected a 2x2 response matrix, got shape {h.shape[1:]}")
        elems = {(i, j): response_matrix.element(i, j) for i in range(2) for j in range(2)}
    else:
        raise FitError(
            "fit_coupling_matrix: expected a ResponseMatrix or a {(i, j): FrequencyResponse} "
            f"dict, got {type(response_matrix).__name__}"
        )
    need = {(0, 0), (0, 1), (1, 0), (1, 1)}
    if set(elems) != need:
        raise FitError(
            f"fit_coupling_matrix: need exactly the elements {sorted(need)}, got {sorted(elems)}"
        )
    for k, r in elems.items():
        if not isinstance(r, FrequencyResponse):
            raise FitError(f"fit_coupling_matrix: element {k} is a {type(r).__name__}, "
                           "expected FrequencyResponse")
    return elems


def fit_coupling_matrix(
    response_matrix: Any,
    band_hz: tuple[float, float] | None = None,
    *,
    name: str = "",
) -> CouplingMatrix:
    """Estimate a frequency-flat real 2x2 coupling matrix with uncertainty and decomposition.

    Parameters
    ----------
    response_matrix : ResponseMatrix or dict
        ``h[k, i, j]`` = output i per input j (a :class:`nestdesign.io.ResponseMatrix`), or
        ``{(i, j): FrequencyResponse}``.
    band_hz : (fmin, fmax), optional
        Band in which the coupling is flat (Hz); default the whole data.
    name : str
        Label stored with the result.

    Returns
    -------
    CouplingMatrix

    Raises
    ------
    FitError
        Wrong shape, too few points, or a singular estimate (no decoupling inverse).

    Warns
    -----
    FitQualityWarning
        An element departs from the flat estimate by more than :data:`FLAT_TOLERANCE` of the
        largest element, or its chi2/dof exceeds the noise floor (value and element named).
    """
    elems = _elements(response_matrix)
    m = np.zeros((2, 2))
    sig = np.zeros((2, 2))
    resid: dict[tuple[int, int], NDArray] = {}
    parts: dict[tuple[int, int], tuple[NDArray, NDArray, NDArray | None, float]] = {}  # f, Re resid, w, inflation
    chi2s: list[tuple[float, int]] = []
    bands = []
    for (i, j), r in sorted(elems.items()):
        rb = r if band_hz is None else r.band(*band_hz)
        if rb.n_points < 3:
            raise FitError(f"{rb._label()}: element ({i}, {j}) has {rb.n_points} points in band; need 3")
        bands.append(rb.band_hz)
        h = rb.h
        if rb.relative_sigma() is not None:
            sq = data_weights(rb, floor=0.0, outliers=False).sigma  # per-quadrature relative
            w = 1.0 / np.maximum(sq * np.abs(h), 1e-300) ** 2
            est = float(np.sum(w * h.real) / np.sum(w))
            chi2 = float(np.sum(w * np.abs(h - est) ** 2))
            dof = 2 * h.size - 1
            chi2s.append((chi2 / dof, dof))
            sig[i, j] = np.sqrt(1.0 / np.sum(w) * max(1.0, chi2 / dof))
            parts[(i, j)] = (rb.f_hz, h.real - est, w, float(np.sqrt(max(1.0, chi2 / dof))))
        else:
            est = float(np.mean(h.real))
            sig[i, j] = float(np.std(h.real, ddof=1) / np.sqrt(h.size))
            parts[(i, j)] = (rb.f_hz, h.real - est, None, 1.0)
        m[i, j] = est
        resid[(i, j)] = h - est
    scale = float(np.max(np.abs(m)))
    if scale == 0 or abs(np.linalg.det(m)) < 1e-12 * scale**2:
        raise FitError(f"fit_coupling_matrix: estimated matrix {m.tolist()} is singular; no "
                       "decoupling inverse exists (check the element order and the band)")
    flat = np.zeros((2, 2))
    for (i, j), rr in resid.items():
        flat[i, j] = float(np.max(np.abs(rr)) / scale)
        if flat[i, j] > FLAT_TOLERANCE:
            warnings.warn(
                f"coupling element ({i}, {j}) is not flat in the band: departs from {m[i, j]:.4g} "
                f"by up to {flat[i, j]:.3g} of the largest element (tolerance {FLAT_TOLERANCE})",
                FitQualityWarning, stacklevel=2,
            )
    chi2_dof = None
    if len(chi2s) == 4:
        tot = sum(c * d for c, d in chi2s)
        dof = sum(d for _, d in chi2s)
        chi2_dof = tot / dof
        if chi2_dof > chi2_threshold(dof):
            warnings.warn(
                f"coupling matrix: data scatter exceeds the stated noise, chi2/dof = {chi2_dof:.3g} "
                "(not flat, or the quality figures are optimistic)", FitQualityWarning, stacklevel=2,
            )
    cov = element_covariance(parts, sig)
    theta, gain, mismatch, refl = polar_decomposition(m)
    lo = max(b[0] for b in bands)
    hi = min(b[1] for b in bands)
    sources = {f"{i}{j}": (r.source.to_dict() if r.source else None) for (i, j), r in elems.items()}
    prov = provenance_record(None, {"band_hz": None if band_hz is None else list(band_hz)}, None)
    prov["sources"] = sources
    return CouplingMatrix(
        matrix=m, sigma=sig, band_hz=(lo, hi), rotation_deg=theta, gain=gain,
        gain_mismatch=mismatch, reflection=refl, inverse=np.linalg.inv(m), flatness=flat,
        chi2_dof=chi2_dof, provenance=prov, name=name, covariance=cov,
    )


def element_covariance(parts: Mapping[tuple[int, int], tuple[NDArray, NDArray, NDArray | None, float]],
                       sigma: NDArray) -> NDArray:
    """The 4x4 covariance of the estimated elements (module docstring).

    Parameters
    ----------
    parts : mapping
        Per element ``(i, j)``: its in-band frequencies, real residuals ``Re h - m``, weights (None
        without quality figures) and sigma inflation ``sqrt(max(1, chi2/dof))``.
    sigma : ndarray (2, 2)
        The elements' 1-sigma (the diagonal).

    Returns
    -------
    ndarray (4, 4)
        Row-major element order ``(m00, m01, m10, m11)``.
    """
    keys = [(0, 0), (0, 1), (1, 0), (1, 1)]
    cov = np.diag([float(sigma[k]) ** 2 for k in keys])
    for a in range(4):
        for b in range(a + 1, 4):
            fa, ra, wa, ia = parts[keys[a]]
            fb, rb, wb, ib = parts[keys[b]]
            if fa.shape != fb.shape or not np.array_equal(fa, fb) or fa.size < 3:
                continue
            if wa is None or wb is None:
                c = float(np.sum(ra * rb) / (ra.size - 1) / ra.size)
            else:
                za, zb = ra * np.sqrt(wa), rb * np.sqrt(wb)
                den = float(np.sqrt(np.sum(za**2) * np.sum(zb**2)))
                rho = float(np.sum(za * zb) / den) if den > 0 else 0.0
                c = rho * float(np.sum(np.sqrt(wa * wb))) / float(np.sum(wa) * np.sum(wb)) * ia * ib
            cov[a, b] = cov[b, a] = c
    return cov
