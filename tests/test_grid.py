"""Analysis grids and refinement helpers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nestdesign.errors import AnalysisError
from nestdesign.lti.grid import (
    check_grid,
    densify,
    feature_frequencies,
    loop_grid,
    refine_crossings,
    refine_extrema,
)
from nestdesign.lti.zpk import Zpk

TWO_PI = 2 * math.pi


class _Counted:
    """``fn`` on an array of frequencies, counting the calls (the batched searches promise few)."""

    def __init__(self, fn):
        self.fn, self.calls = fn, 0

    def __call__(self, x):
        self.calls += 1
        return self.fn(np.asarray(x, dtype=float))


def test_loop_grid_log_spacing_and_exact_ends():
    f = loop_grid(0.013, 770.0, points_per_decade=50)
    assert f[0] == 0.013 and f[-1] == 770.0
    assert np.all(np.diff(f) > 0)
    decades = math.log10(770.0 / 0.013)
    assert f.size == math.ceil(decades * 50) + 1
    r = f[1:] / f[:-1]
    assert np.allclose(r, r[0], rtol=1e-9)
    assert r[0] <= 10 ** (1 / 50) + 1e-12


def test_loop_grid_ends_exactly_at_nyquist():
    fs = 2.384
    f = loop_grid(1e-5, None, nyquist_hz=fs / 2)
    assert f[-1] == fs / 2 and f[0] == 1e-5
    f2 = loop_grid(1e-5, 0.5, nyquist_hz=fs / 2)  # a lower f_max still reaches Nyquist
    assert f2[-1] == fs / 2
    with pytest.raises(AnalysisError, match="exceeds nyquist"):
        loop_grid(1e-5, 2.0, nyquist_hz=fs / 2)
    with pytest.raises(AnalysisError, match="f_max_hz"):
        loop_grid(1e-5, None)
    with pytest.raises(AnalysisError, match="bounds"):
        loop_grid(10.0, 1.0)
    with pytest.raises(AnalysisError, match="points_per_decade"):
        loop_grid(1.0, 10.0, points_per_decade=1)


def test_loop_grid_feature_clusters():
    f0, q = 1000.0, 500.0
    base = loop_grid(1.0, 1e4)
    f = loop_grid(1.0, 1e4, features_hz=[(f0, q), 50.0], refine=81)
    assert np.all(np.diff(f) > 0)
    hb = f0 / (2 * q)  # half-power half-bandwidth, 1 Hz
    n_in = np.sum(np.abs(f - f0) <= hb)
    assert np.sum(np.abs(base - f0) <= hb) <= 1
    assert n_in >= 20
    # the cluster spans +-10 half-bandwidths and is densest at the centre
    inside = f[np.abs(f - f0) <= 10 * hb * (1 + 1e-9)]
    assert inside.min() == pytest.approx(f0 - 10 * hb)
    assert inside.max() == pytest.approx(f0 + 10 * hb)
    gaps = np.diff(inside)
    assert gaps[len(gaps) // 2] < gaps[0]
    # a bare frequency gets a broad cluster (Q = 20), a low-Q one stays positive
    assert np.sum(np.abs(f - 50.0) <= 50.0 / 40) >= 20
    g = loop_grid(1.0, 1e4, features_hz=[(3.0, 0.5)])
    assert g.min() == 1.0 and np.all(np.diff(g) > 0)
    with pytest.raises(AnalysisError, match="features_hz"):
        loop_grid(1.0, 10.0, features_hz=[(-1.0, 3.0)])
    with pytest.raises(AnalysisError, match="features_hz"):
        loop_grid(1.0, 10.0, features_hz=[(1.0, 2.0, 3.0)])


def test_feature_frequencies_from_zpk():
    w = TWO_PI * 10.0
    q = 50.0
    p = w * (-1 / (2 * q) + 1j * math.sqrt(1 - 1 / (4 * q * q)))
    model = Zpk(zeros=[-TWO_PI * 3.0], poles=[p, np.conj(p), -1.0, 0.0], k=1.0)
    feats = feature_frequencies(model)
    assert len(feats) == 1
    assert feats[0][0] == pytest.approx(10.0, rel=1e-12)
    assert feats[0][1] == pytest.approx(q, rel=1e-12)


def test_check_grid_messages():
    with pytest.raises(AnalysisError, match=r"f_hz\[1\] = 0.0"):
        check_grid([1.0, 0.0, 2.0])
    with pytest.raises(AnalysisError, match="strictly increasing"):
        check_grid([1.0, 2.0, 2.0])
    with pytest.raises(AnalysisError, match="1-D"):
        check_grid([[1.0, 2.0]])


def test_refine_crossings_brent_and_interpolation():
    f = np.geomspace(1.0, 100.0, 21)
    target = 3.7

    def g(x):
        return math.log(x) - math.log(target)

    v = np.log(f) - math.log(target)
    got = refine_crossings(g, f, v)
    assert got == pytest.approx([target], rel=1e-13)
    # without func: linear in ln f is interpolated exactly
    assert refine_crossings(None, f, v) == pytest.approx([target], rel=1e-12)
    # a nonlinear function: Brent is exact, interpolation is not
    h = lambda x: math.sin(3 * math.log(x))  # noqa: E731
    vh = np.sin(3 * np.log(f))
    roots = refine_crossings(h, f, vh)
    ref = np.exp(np.arange(0, 5) * math.pi / 3)  # the first one is the grid start, an exact zero
    assert roots == pytest.approx(ref, rel=1e-12)
    assert np.max(np.abs(refine_crossings(None, f, vh) / ref - 1)) > 1e-6
    # accept filter and exact zeros on the grid
    above = refine_crossings(h, f, vh, accept=lambda x: x > 10)
    assert above == pytest.approx(ref[ref > 10], rel=1e-12)
    z = np.array([1.0, 0.0, -1.0])
    assert refine_crossings(None, np.array([1.0, 2.0, 3.0]), z) == pytest.approx([2.0])


def test_refine_crossings_vectorized_is_brent_bit_for_bit():
    # many brackets of a nonlinear function (and a bracket whose model values do not change sign):
    # the batched Brent iteration returns exactly the roots scipy's brentq finds one by one,
    # with one call of the function per iteration for all brackets
    f = np.geomspace(1.0, 1e4, 57)

    @_Counted
    def h(x):
        u = np.log(x)
        return np.sin(7.0 * u + 0.3 * u**2) * np.exp(-0.1 * u) + 1e-3 * np.cos(40.0 * u)

    v = h(f)
    v_bad = v.copy()
    j = int(np.flatnonzero((np.sign(v[:-2]) == np.sign(v[1:-1])) & (np.sign(v[1:-1]) == np.sign(v[2:])))[0]) + 1
    v_bad[j] = -v[j]  # the grid says "two crossings", the model's ends do not: both interpolated
    for vals in (v, v_bad):
        scalar = refine_crossings(lambda x: float(h(np.array([x]))[0]), f, vals, xtol=1e-13)
        h.calls = 0
        batched = refine_crossings(h, f, vals, xtol=1e-13, vectorized=True)
        assert len(scalar) >= 20 and np.array_equal(batched, scalar)
        assert h.calls <= 12  # the ends plus ~10 iterations, whatever the number of brackets
    # the accept filter and the no-model path are the scalar ones
    above = refine_crossings(h, f, v, vectorized=True, accept=lambda x: x > 100.0)
    assert above.size and np.all(above > 100.0)
    assert np.array_equal(refine_crossings(None, f, v, vectorized=True), refine_crossings(None, f, v))


def test_refine_extrema():
    f = np.geomspace(1.0, 100.0, 30)
    fmin = 2.5

    def q(x):
        return (math.log(x) - math.log(fmin)) ** 2 + 1.0

    v = np.array([q(x) for x in f])
    fx, vx = refine_extrema(q, f, v)
    assert fx == pytest.approx(fmin, rel=1e-8) and vx == pytest.approx(1.0, abs=1e-14)
    fg, vg = refine_extrema(None, f, v)  # grid only: the grid minimum, never below the truth
    assert fg in f and vg > 1.0
    fM, vM = refine_extrema(lambda x: -q(x), f, -v, kind="max")
    assert fM == pytest.approx(fmin, rel=1e-8) and vM == pytest.approx(-1.0, abs=1e-14)
    with pytest.raises(AnalysisError, match="kind"):
        refine_extrema(None, f, v, kind="median")


def test_refine_extrema_vectorized_agrees_with_scalar_search():
    # two local minima (the deeper one between grid points) and a sharp resonance peak:
    # the batched bracket search finds the same extrema as bounded scalar minimisation
    f = np.geomspace(1.0, 1000.0, 60)

    @_Counted
    def q(x):
        u = np.log(x)
        return (u - math.log(3.3)) ** 2 * (u - math.log(170.0)) ** 2 + 0.5 - 0.2 * np.exp(-((u - 5.1) / 0.03) ** 2)

    v = q(f)
    q.calls = 0
    fv, vv = refine_extrema(q, f, v, vectorized=True)
    n_vec = q.calls
    fs, vs = refine_extrema(lambda x: float(q(np.array([x]))[0]), f, v)
    assert n_vec <= 16  # a few batched calls (all candidates in each)
    assert vv == pytest.approx(vs, abs=1e-12) and fv == pytest.approx(fs, rel=1e-6)
    # brute force on a fine grid: the refined minimum is at least as low
    fine = np.geomspace(1.0, 1000.0, 2_000_001)
    assert vv <= float(np.min(q(fine))) + 1e-12
    fM, vM = refine_extrema(lambda x: -q(x), f, -v, kind="max", vectorized=True)
    assert vM == pytest.approx(-vv, abs=1e-12)


def test_refine_extrema_shared_equals_separate_searches_with_one_call_per_round():
    # |1+L|, |T| and |S - 1/2| of a lightly damped loop: the shared search gives each target
    # exactly what its own vectorized search gives, with a third of the response calls
    from nestdesign.lti.grid import refine_extrema_shared

    @_Counted
    def L(f):
        assert np.all(np.diff(f) >= 0)  # handed over in increasing order
        s = 1j * f / 10.0
        return 3.0 / (s * (1 + s) * (1 + 0.05 * s + (0.02 * s) ** 2))

    f = np.geomspace(0.1, 5000.0, 300)
    h = L(f)
    targets = [(lambda x: np.abs(1 + x), np.abs(1 + h), "min"), (lambda x: np.abs(x / (1 + x)), np.abs(h / (1 + h)), "max"),
               (lambda x: np.abs(1 / (1 + x) - 0.5), np.abs(1 / (1 + h) - 0.5), "max")]
    L.calls = 0
    shared = refine_extrema_shared(L, f, targets, xatol=1e-9)
    n_shared = L.calls
    L.calls = 0
    alone = [refine_extrema(lambda x, g=g: g(L(x)), f, v, kind=k, xatol=1e-9, vectorized=True) for g, v, k in targets]
    assert shared == alone  # bit-identical
    assert 3 * n_shared == L.calls
    # an independent check of the |1+L| minimum: a brute-force fine grid
    fine = np.geomspace(0.1, 5000.0, 2_000_001)
    assert shared[0][1] <= float(np.min(np.abs(1 + L(fine)))) + 1e-12


def test_densify_finds_sharp_resonance():
    f0, q = 1234.5, 2000.0
    w0 = TWO_PI * f0

    def L(f):
        s = 1j * TWO_PI * np.asarray(f, dtype=float)
        return 0.5 * w0**2 / (s**2 + s * w0 / q + w0**2) * (100.0 / (s + 100.0))

    f = loop_grid(1.0, 1e4, points_per_decade=100)
    fd, hd = densify(L, f, L(f))
    assert np.all(np.diff(fd) > 0) and fd.size > f.size
    assert np.allclose(hd, L(fd))
    dense = np.linspace(f0 - 5, f0 + 5, 200_001)
    true = np.max(np.abs(L(dense)))
    assert np.max(np.abs(hd)) == pytest.approx(true, rel=0.02)
    assert np.max(np.abs(L(f))) < 0.5 * true  # the base grid alone misses the peak


def test_interp_response_is_exact_for_power_laws_and_pure_delays():
    """Log-magnitude and unwrapped phase linear in log f: exact for k f^n with phase linear in log f,
    and it follows a delay's phase through many turns (a real/imag interpolation would not)."""
    from nestdesign.lti.interp import interp_response

    f = np.geomspace(1.0, 1000.0, 31)
    fn = np.geomspace(1.5, 900.0, 17)
    h = 3.0 * f**-2 * np.exp(1j * 0.4 * np.log(f))
    np.testing.assert_allclose(interp_response(f, h, fn), 3.0 * fn**-2 * np.exp(1j * 0.4 * np.log(fn)), rtol=1e-12)
    fd = np.linspace(1.0, 100.0, 2000)  # dense enough that the phase steps stay below pi
    d = np.exp(-2j * np.pi * fd * 0.05)  # 5 turns over the band
    got = interp_response(fd, d, np.array([50.25]))
    assert abs(got[0] - np.exp(-2j * np.pi * 50.25 * 0.05)) < 1e-3
