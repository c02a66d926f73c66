"""fit_coupling_matrix on synthetic flat 2x2 data with known truth."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from nestdesign import FitError, FitQualityWarning, FrequencyResponse
from nestdesign.fit import fit_coupling_matrix
from nestdesign.fit.coupling import polar_decomposition

F = np.geomspace(1e-3, 0.3, 80)
M2 = np.array([[-0.4997, -0.0180], [0.0189, -0.5571]])  # FSM -> hexapod (physics sheet)


def _elements(m, *, sigma=1e-3, seed=0, slope=None):
    rng = np.random.default_rng(seed)
    out = {}
    for i in range(2):
        for j in range(2):
            h = np.full(F.size, m[i, j], dtype=complex)
            if slope is not None and (i, j) == (0, 1):
                h = h * (1 + slope * np.log10(F / F[0]))
            noise = sigma * (rng.standard_normal(F.size) + 1j * rng.standard_normal(F.size))
            out[(i, j)] = FrequencyResponse(F, h + noise, variance=np.full(F.size, 2 * sigma**2))
    return out


def test_recovers_matrix_within_uncertainty_and_inverse():
    cm = fit_coupling_matrix(_elements(M2), band_hz=(1e-3, 0.1))
    assert np.all(np.abs(cm.matrix - M2) < 4 * cm.sigma)
    assert np.all(cm.sigma < 1e-3) and np.all(cm.sigma > 1e-5)
    np.testing.assert_allclose(cm.inverse @ cm.matrix, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(cm.inverse, [[-1.999, 0.064], [-0.068, -1.793]], atol=2e-3)
    assert cm.chi2_dof == pytest.approx(1.0, abs=0.25)
    assert cm.band_hz[1] <= 0.1


def test_polar_decomposition_of_a_known_rotation_and_gain():
    th = np.radians(3.0)
    rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    m = rot @ np.diag([2.0, 1.8])
    theta, gain, mismatch, refl = polar_decomposition(m)
    assert theta == pytest.approx(3.0, abs=1e-9)
    assert gain == pytest.approx(np.sqrt(3.6))
    assert mismatch == pytest.approx(0.2 / 3.8)
    assert not refl
    assert polar_decomposition(np.diag([1.0, -1.0]))[3]


def test_non_flat_data_warn_with_the_number():
    with pytest.warns(FitQualityWarning) as rec:
        fit_coupling_matrix(_elements(M2, slope=3.0))
    msgs = [str(w.message) for w in rec]
    assert any("(0, 1) is not flat" in m for m in msgs)
    assert any("chi2/dof = " in m for m in msgs)


def test_dict_without_quality_uses_scatter_and_bad_input_errors():
    rng = np.random.default_rng(1)
    el = {k: FrequencyResponse(F, M2[k] + 1e-3 * rng.standard_normal(F.size)) for k in
          [(0, 0), (0, 1), (1, 0), (1, 1)]}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cm = fit_coupling_matrix(el)
    assert cm.chi2_dof is None
    np.testing.assert_allclose(cm.sigma, 1e-3 / np.sqrt(F.size), rtol=0.3)
    with pytest.raises(FitError, match="elements"):
        fit_coupling_matrix({(0, 0): el[(0, 0)]})
    sing = {k: FrequencyResponse(F, np.ones(F.size)) for k in el}
    with pytest.raises(FitError, match="singular"):
        fit_coupling_matrix(sing)


def test_accepts_a_response_matrix_object():
    class RM:
        def __init__(self, el):
            self.el = el
            self.f_hz = F
            self.h = np.stack([[el[(i, j)].h for j in range(2)] for i in range(2)]).transpose(2, 0, 1)

        def element(self, i, j):
            return self.el[(i, j)]

    cm = fit_coupling_matrix(RM(_elements(M2, seed=3)))
    assert np.all(np.abs(cm.matrix - M2) < 4 * cm.sigma)


def _correlated_elements(m, rho, *, sigma=1e-3, rng):
    """Elements (0, 0) and (1, 0) read in one sweep of input 0 with noise correlation ``rho``;
    input 1's sweep on a different grid."""
    f1 = np.geomspace(1.1e-3, 0.3, 70)
    out = {}
    z0 = rng.standard_normal((2, F.size))
    z1 = rng.standard_normal((2, F.size))
    shared = {(0, 0): z0, (1, 0): rho * z0 + np.sqrt(1 - rho**2) * z1}
    for (i, j) in [(0, 0), (1, 0), (0, 1), (1, 1)]:
        f = F if j == 0 else f1
        z = shared[(i, j)] if j == 0 else rng.standard_normal((2, f.size))
        h = m[i, j] + sigma * (z[0] + 1j * z[1])
        out[(i, j)] = FrequencyResponse(f, h, variance=np.full(f.size, 2 * sigma**2))
    return out


def test_element_covariance_matches_the_spread_of_repeated_fits():
    # reference: the sample covariance of the estimates over 200 independent noise realisations
    rng = np.random.default_rng(3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FitQualityWarning)  # chi2/dof ~1.2 in a few of 200 realisations
        fits = [fit_coupling_matrix(_correlated_elements(M2, 0.7, rng=rng)) for _ in range(200)]
    est = np.array([cm.matrix.ravel() for cm in fits])
    emp = np.cov(est.T)
    pred = np.mean([cm.covariance for cm in fits], axis=0)
    assert pred.shape == (4, 4) and np.allclose(pred, pred.T)
    np.testing.assert_allclose(np.diag(pred), np.mean([cm.sigma.ravel() ** 2 for cm in fits], axis=0), rtol=1e-12)
    # m00 and m10 share the sweep: their predicted correlation is the noise's, and the spread agrees
    corr = pred[0, 2] / np.sqrt(pred[0, 0] * pred[2, 2])
    assert corr == pytest.approx(0.7, abs=0.03)
    assert pred[0, 2] == pytest.approx(emp[0, 2], rel=0.25)  # 200 fits: ~9 % sd of the covariance estimate
    assert emp[0, 2] / np.sqrt(emp[0, 0] * emp[2, 2]) == pytest.approx(0.7, abs=0.1)
    # different grids (separate sweeps): uncorrelated by construction; one grid, independent noise:
    # an estimated correlation that averages to ~0 (sd of one estimate ~ 1/sqrt(70))
    assert pred[0, 1] == pred[0, 3] == pred[1, 2] == pred[2, 3] == 0
    assert abs(pred[1, 3] / np.sqrt(pred[1, 1] * pred[3, 3])) < 0.03
    # the file keeps it
    import tempfile
    from pathlib import Path

    from nestdesign.plant import load_coupling_matrix

    with tempfile.TemporaryDirectory() as d:
        back = load_coupling_matrix(fits[0].save(Path(d) / "m.yaml"))
    np.testing.assert_allclose(back.covariance, fits[0].covariance, rtol=1e-12)
