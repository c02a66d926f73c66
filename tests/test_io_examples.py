"""The committed synthetic examples in plants/: readable, deterministic, and noise as documented."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from nestdesign import read_response, read_response_matrix
from nestdesign.models import lab as lm

PLANTS = Path(__file__).resolve().parents[1] / "plants"
_spec = importlib.util.spec_from_file_location("_nd_make_examples", PLANTS / "make_examples.py")
mk = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = mk  # dataclasses need the module registered
_spec.loader.exec_module(mk)


def test_committed_files_are_what_the_seed_gives():
    built = mk.build(mk.DEFAULT_SEED)
    assert len(built) == 12
    for name, data in built.items():
        assert (PLANTS / name).read_bytes() == data, name
    assert mk.build(1)["dws_fsm_h.txt"] != built["dws_fsm_h.txt"]


@pytest.mark.parametrize("ex", mk.examples(), ids=lambda e: e.name)
def test_each_example_reads_back_with_documented_noise(ex):
    r = read_response(PLANTS / ex.name)
    assert r.n_points == ex.points and r.averages == ex.averages
    assert r.band_hz == pytest.approx((ex.f_start_hz, ex.f_stop_hz), rel=1e-7)
    text = (PLANTS / ex.name).read_text(encoding="latin-1")
    assert text.splitlines()[1].startswith("# SYNTHETIC measurement -- not instrument data")
    assert r.metadata["header"]["Model"] == f"{ex.model}; seed {mk.DEFAULT_SEED}, stream {[e.name for e in mk.examples()].index(ex.name)}"
    h = ex.h(r.f_hz)
    z = (r.h / h - 1) / mk.sigma(h, ex)  # ~ a + i b with a, b ~ N(0, 1) to first order
    assert np.mean(np.abs(z) ** 2) == pytest.approx(2.0, rel=0.5)


def test_dws_coupling_matrix_assembles_and_recovers_m_dws():
    m = read_response_matrix({(i, j): PLANTS / f"dws_coupling_{'hv'[i]}{'hv'[j]}.txt" for i in range(2) for j in range(2)})
    low = m.f_hz <= 30.0  # static matrix band, inner loop ~1 there
    est = np.median(m.h[low].real, axis=0)
    np.testing.assert_allclose(est, lm.M_DWS, rtol=0.03)
