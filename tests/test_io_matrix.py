"""read_response_matrix: exact common grid, interpolation onto the overlap, errors."""

from __future__ import annotations

import numpy as np
import pytest

from nestdesign import FrequencyResponse, MeasurementFormatError, read_response, read_response_matrix

from _fixtures import DATA, fixtures

M = np.array([[2.0, -0.1], [0.05, 1.5]])


def _resp(f, i, j, **kw):
    return FrequencyResponse(f, M[i, j] * fixtures.model(f), name=f"e{i}{j}", **kw)


def test_common_grid_files_and_responses():
    f = read_response(DATA / "tf5.dat").f_hz  # the file's own 8-digit grid
    elems = {(0, 0): DATA / "tf5.dat", (0, 1): _resp(f, 0, 1), (1, 0): _resp(f, 1, 0), (1, 1): _resp(f, 1, 1)}
    m = read_response_matrix(elems)
    assert m.shape == (2, 2) and m.h.shape == (fixtures.N, 2, 2) and not m.interpolated
    np.testing.assert_allclose(m.h[:, 0, 0], fixtures.model(f), rtol=1e-6)
    np.testing.assert_allclose(m.h[:, 1, 1], 1.5 * fixtures.model(f), rtol=1e-14)
    assert m.source(0, 0).path.endswith("tf5.dat")
    assert len(m.element(0, 0).normalized_variance_channels) == 2
    assert m.relative_sigma(1, 1) is None
    with pytest.raises(KeyError):
        m.element(2, 0)


def test_exact_grid_required_without_interpolate():
    f = fixtures.grid()
    g = f * (1 + 1e-6)
    elems = {(0, 0): _resp(f, 0, 0), (0, 1): _resp(f, 0, 1), (1, 0): _resp(g, 1, 0), (1, 1): _resp(f, 1, 1)}
    with pytest.raises(MeasurementFormatError, match=r"element \(1, 0\).*interpolate=True"):
        read_response_matrix(elems)
    exact = read_response_matrix({k: _resp(f, *k) for k in elems})
    assert not exact.interpolated
    np.testing.assert_allclose(exact.at(3), M * fixtures.model(f[3]), rtol=1e-14)


def test_interpolation_onto_overlap_in_log_f_mag_phase():
    f = np.geomspace(1.0, 100.0, 201)
    coarse = np.geomspace(0.5, 80.0, 400)
    nv = np.linspace(1e-4, 2e-4, 400)
    elems = {(0, 0): _resp(f, 0, 0), (0, 1): _resp(coarse, 0, 1, normalized_variance=nv),
             (1, 0): _resp(f, 1, 0), (1, 1): _resp(f, 1, 1)}
    m = read_response_matrix(elems, interpolate=True)
    assert m.interpolated
    assert m.f_hz[0] == 1.0 and m.f_hz[-1] <= 80.0
    np.testing.assert_array_equal(m.f_hz, f[f <= 80.0])
    # smooth model, dense source grid: log-mag / phase interpolation error is tiny
    np.testing.assert_allclose(m.h[:, 0, 1], -0.1 * fixtures.model(m.f_hz), rtol=2e-4)
    assert m.element(0, 1).metadata["interpolated_from_points"] == 400
    assert m.element(0, 1).normalized_variance.shape == m.f_hz.shape


def test_missing_element_and_no_overlap():
    f = fixtures.grid()
    with pytest.raises(MeasurementFormatError, match=r"missing \[\(1, 1\)\]"):
        read_response_matrix({(0, 0): _resp(f, 0, 0), (0, 1): _resp(f, 0, 1), (1, 0): _resp(f, 1, 0)})
    far = f * 1e4
    with pytest.raises(MeasurementFormatError, match="do not overlap"):
        read_response_matrix({(0, 0): _resp(f, 0, 0), (0, 1): _resp(far, 0, 1)}, interpolate=True)
    with pytest.raises(MeasurementFormatError, match="not a \\(row, column\\)"):
        read_response_matrix({"a": _resp(f, 0, 0)})
