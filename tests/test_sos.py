"""SOS built from z-plane roots: response, gain distribution, exact integrators, delays, errors."""

import numpy as np
import pytest
import scipy.signal as sg

from nestdesign.errors import ExportError
from nestdesign.lti.sos import group_roots, sos_response, sos_to_zpk, zpk_to_sos

FS = 1000.0
F = np.geomspace(0.01, 499.0, 300)


def _example():
    # integrator, a resonant pole pair, a real pole, a complex zero pair, a real zero
    z = np.array([0.95 * np.exp(0.3j), 0.95 * np.exp(-0.3j), 0.7])
    p = np.array([1.0, 0.99 * np.exp(0.05j), 0.99 * np.exp(-0.05j), 0.2])
    return z, p, 3.7


def test_response_matches_scipy_freqz_zpk():
    z, p, k = _example()
    sos = zpk_to_sos(z, p, k, fs_hz=FS)
    ref = sg.freqz_zpk(z, p, k, worN=F, fs=FS)[1]  # positive powers of z: true relative degree
    np.testing.assert_allclose(sos_response(sos, F, FS), ref, rtol=1e-10)
    np.testing.assert_allclose(sg.sosfreqz(sos, worN=F, fs=FS)[1], ref, rtol=1e-10)


def test_strictly_proper_keeps_its_delay():
    z, p, k = np.array([0.5]), np.array([0.9, 0.3, -0.2]), 2.0
    sos = zpk_to_sos(z, p, k)
    ref = sg.freqz_zpk(z, p, k, worN=F, fs=FS)[1]
    np.testing.assert_allclose(sos_response(sos, F, FS), ref, rtol=1e-12)
    # impulse response starts two samples late (relative degree 2)
    y = sg.sosfilt(sos, np.r_[1.0, np.zeros(9)])
    assert y[0] == 0 and y[1] == 0 and y[2] == pytest.approx(2.0)


def _peaks(sos):
    grid = np.geomspace(FS * 1e-7, FS / 2, 400)
    zi = np.exp(-2j * np.pi * grid / FS)
    out = []
    for row in sos:
        n_int = int(1.0 + row[4] + row[5] == 0.0)  # integrators are measured by their Nyquist gain
        out.append(np.max(np.abs(sos_response(row[None], grid, FS) * ((1 - zi) / 2) ** n_int)))
    return np.array(out)


def test_gain_distributed_equal_peaks_unlike_scipy():
    z, p, k = _example()
    peaks = _peaks(zpk_to_sos(z, p, k, fs_hz=FS))
    assert peaks.max() / peaks.min() == pytest.approx(1.0, rel=1e-9)
    ref = _peaks(sg.zpk2sos(z, np.asarray(p), k))
    assert ref.max() / ref.min() > 10  # scipy puts the whole gain in one section


def test_integrator_section_coefficients_stay_small():
    # 703.5/s at 19.5 kHz next to a 4 kHz low-pass: no section needs |b| > 1
    T = 1 / 19531.25
    p = np.exp(2j * np.pi * 4000 * T * np.array([1, -1]) * 0.7) * 0.6
    sos = zpk_to_sos([-1.0, -1.0, -1.0], np.r_[1.0, p], 703.5 * T / 2 * 0.1)
    assert np.max(np.abs(sos[:, :3])) < 1.0


def test_integrator_exact_at_z_equal_one():
    z, p, k = _example()
    sos = zpk_to_sos(z, p, k)
    integ = [row for row in sos if 1.0 + row[4] + row[5] == 0.0]
    assert len(integ) == 1  # exactly zero, not 1e-17


def test_round_trip_roots():
    z, p, k = _example()
    z2, p2, k2 = sos_to_zpk(zpk_to_sos(z, p, k))
    np.testing.assert_allclose(np.sort_complex(z2), np.sort_complex(z), atol=1e-12)
    np.testing.assert_allclose(np.sort_complex(p2), np.sort_complex(p), atol=1e-12)
    assert k2 == pytest.approx(k, rel=1e-12)


def test_pairing_nearest_zero_goes_with_nearest_pole():
    z = np.array([0.98 * np.exp(0.05j), 0.98 * np.exp(-0.05j), -0.5, -0.6])
    p = np.array([0.99 * np.exp(0.05j), 0.99 * np.exp(-0.05j), 0.1, 0.2])
    secs = group_roots(z, p, order="up")
    last_z, last_p = secs[-1]  # poles closest to the circle last
    assert np.all(np.abs(last_p) == pytest.approx(0.99))
    assert np.all(np.abs(last_z) == pytest.approx(0.98))
    first_z, _ = group_roots(z, p, order="down")[0]
    assert np.all(np.abs(first_z) == pytest.approx(0.98))


def test_errors():
    with pytest.raises(ExportError, match="non-causal"):
        zpk_to_sos([0.1, 0.2], [0.3], 1.0)
    with pytest.raises(ExportError, match="conjugate"):
        zpk_to_sos([], [0.5 + 0.5j], 1.0)
    with pytest.raises(ExportError, match="gain"):
        zpk_to_sos([], [0.5], 0.0)
    with pytest.raises(ExportError, match="pairing"):
        zpk_to_sos([], [0.5], 1.0, pairing="magic")
    with pytest.raises(ExportError, match="shape"):
        sos_response(np.ones((2, 5)), F, FS)


try:
    from hypothesis import given, settings
    from hypothesis import strategies as st
except ImportError:  # pragma: no cover
    given = None

if given is not None:
    _root = st.tuples(st.floats(0.0, 0.999), st.floats(0.0, np.pi), st.booleans())

    @settings(max_examples=60, deadline=None)
    @given(st.lists(_root, max_size=4), st.lists(_root, min_size=1, max_size=5),
           st.floats(1e-3, 1e3), st.booleans())
    def test_random_cascades_match_freqz_zpk(zs, ps, k, integ):
        def roots(spec):
            out = []
            for r, th, cplx in spec:
                if cplx and 1e-3 < th < np.pi - 1e-3:
                    out += [r * np.exp(1j * th), r * np.exp(-1j * th)]
                else:
                    out.append(r * np.cos(th))
            return np.array(out, complex)

        p = roots(ps)
        if integ:
            p = np.append(p, 1.0)
        zs = list(zs)
        while len(roots(zs)) > len(p):  # keep the controller proper
            zs.pop()
        z = roots(zs)
        sos = zpk_to_sos(z, p, k)
        f = np.geomspace(1.0, 499.0, 60)
        ref = sg.freqz_zpk(z, p, k, worN=f, fs=FS)[1]
        np.testing.assert_allclose(sos_response(sos, f, FS), ref, rtol=1e-8)
        if integ:
            assert any((1.0 + r[4]) + r[5] == 0.0 for r in sos)
