"""Stability of the multirate AOCS stage (an outer loop at 2.38 Hz around the 19.5 kHz DWS loops,
coupled by Matrix2) against the independent lifted model of :mod:`multirate_oracle` (issue 17).

The analysis' verdict (per-loop Nyquist counts plus the stage's generalised Nyquist count on
``det(I + L)``, :mod:`nestdesign.analysis.stage_stability`) must agree with the eigenvalues of the
lifted closed loop -- exported SOS, exact fast-rate plants, the inner loops exact at their rate,
the CIC decimator as its 32,765-tap FIR -- on the shipped nested spec and on unstable variants.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from multirate_oracle import (
    brute_force_outputs,
    lifted_outputs,
    lifted_stage,
    multirate_stage_poles,
    multirate_unstable_count,
    stage_open_loop_response,
)
from nestdesign.analysis import analyze
from nestdesign.analysis.loops import NestedSystem
from nestdesign.spec import load_spec

SPEC = Path(__file__).resolve().parents[1] / "specs" / "grace-fo-nested.yaml"
K_H, K_V = 0.4456, 0.3972  # the shipped AOCS gains
#: AOCS gain factor (both axes) at which the lifted model's spectral radius crosses 1 (bisected)
CRITICAL = 2.3912


def _spec(factor: float):
    return load_spec(SPEC, overrides=[f"axes.h.aocs.compensator.0.k={K_H * factor}",
                                      f"axes.v.aocs.compensator.0.k={K_V * factor}"])


def _analysis(spec):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return analyze(spec, raw=False, continuous=False)


def test_lifted_model_is_the_analysed_loop():
    """Below fs/10 the lifted model's open loop (broken at one axis, the other closed) is the
    analysis' sampled-view L to 1e-3; near Nyquist they differ by the aliasing the view neglects."""
    spec = _spec(1.0)
    system = NestedSystem(spec, {})
    f = np.array([0.003, 0.01, 0.03, 0.067, 0.2])
    for axis in ("h", "v"):
        lifted = stage_open_loop_response(spec, "aocs", axis, f)
        analysed = system.loop_response(f"{axis}.aocs", f, view="sampled").L
        assert np.max(np.abs(lifted / analysed - 1)) < 1e-3


def test_lifting_matches_a_sample_by_sample_simulation():
    """The lifted map's algebra (FIR spanning 4 outer periods, the command switching inside a fast
    step, the controller closure) against a direct simulation of every 19.5 kHz sample: the
    decimator readings after command kicks on both axes agree to 1e-10 (measured 2e-13)."""
    ls = lifted_stage(_spec(3.0), "aocs")
    d = np.zeros((8, 2))
    d[0, 0], d[3, 1] = 1.0, -0.5
    lifted = lifted_outputs(ls, d)
    assert np.max(np.abs(brute_force_outputs(ls, d) - lifted)) < 1e-10 * np.max(np.abs(lifted))


def test_shipped_nested_spec_is_stable_by_lifted_poles():
    spec = _spec(1.0)
    rho = float(np.max(np.abs(multirate_stage_poles(spec, "aocs"))))
    assert 0.85 < rho < 0.95  # measured 0.9046
    res = _analysis(spec)
    assert res.loops["h.aocs"].margins.stable and res.loops["v.aocs"].margins.stable


def test_critical_gain_of_the_lifted_model():
    assert float(np.max(np.abs(multirate_stage_poles(_spec(CRITICAL * 0.999), "aocs")))) < 1.0
    assert float(np.max(np.abs(multirate_stage_poles(_spec(CRITICAL * 1.001), "aocs")))) > 1.0


@pytest.mark.parametrize("factor", [0.1, 1.0, CRITICAL * 0.97, CRITICAL * 1.03, 3.0, 10.0, 30.0])
def test_analysis_verdict_agrees_with_lifted_poles(factor):
    """Stable and unstable variants (the AOCS gain scaled on both axes): every loop of the stage
    is stable in ``analyze`` exactly when the lifted closed loop has no pole on or outside the
    unit circle, and the stage's count ``Z`` equals the number of such poles."""
    spec = _spec(factor)
    n_bad = multirate_unstable_count(spec, "aocs")
    system = NestedSystem(spec, {})
    res = _analysis(spec)
    verdicts = [res.loops[f"{a}.aocs"].margins.stable for a in ("h", "v")]
    assert verdicts == [n_bad == 0] * 2, (factor, n_bad, verdicts)
    from nestdesign.analysis.core import analyze_loop

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        analyze_loop(system, "h.aocs", raw=False, continuous=False)
    assert system.stage_verdicts[("aocs", "sampled")].unstable_poles == n_bad


def _rhp_spec(a_hz: float):
    """The hexapod with an unstable factor ``(s + a)/(s - a)`` (|.| = 1, one RHP pole per axis at
    ``a_hz``), unit high-frequency gain, its 0.1 s delay: stabilised by the shipped loops up to
    a ~ 0.02 Hz, not at 0.03 Hz and above (the 1 s of delay in the AOCS chain)."""
    w = 2 * np.pi * 0.2055
    blk = f"{{type: zpk, zeros_hz: [{a_hz}], poles_hz: [-{a_hz}, 0.2055], k: {w}, delay_s: 0.0996}}"
    return load_spec(SPEC, overrides=[f"axes.{ax}.aocs.plant.1={blk}" for ax in ("h", "v")])


@pytest.mark.parametrize("a_hz,expect_stable", [(0.002, True), (0.02, True), (0.03, False), (0.05, False)])
def test_rhp_plant_in_the_multirate_stage(a_hz, expect_stable):
    """Open-loop unstable stage (P = 2): the per-loop count of a coupled stage has no P, so the
    stage's det(I + L) count (P = 2 from the blocks) decides; it agrees with the lifted poles,
    stable and unstable, with Z equal to the number of lifted poles outside the unit circle."""
    spec = _rhp_spec(a_hz)
    n_bad = multirate_unstable_count(spec, "aocs")
    assert (n_bad == 0) == expect_stable
    res = _analysis(spec)
    for a in ("h", "v"):
        m = res.loops[f"{a}.aocs"].margins
        assert m.stable == expect_stable and m.stability_method == "stage det(I + L)", m.stability_detail
    from nestdesign.analysis.core import analyze_loop

    system = NestedSystem(spec, {})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        analyze_loop(system, "h.aocs", raw=False, continuous=False)
    sv = system.stage_verdicts[("aocs", "sampled")]
    assert sv.open_loop_rhp_poles == 2 and sv.unstable_poles == n_bad


@pytest.mark.parametrize("factor", [1.0, CRITICAL * 1.03])
def test_raw_view_of_the_coupled_stage_gets_the_stage_verdict(factor):
    """The raw-data view (measured hexapod FRDs) of both AOCS loops is stable exactly when the
    lifted model is: just above the critical gain v.aocs alone used to read stable on raw data."""
    spec = _spec(factor)
    n_bad = multirate_unstable_count(spec, "aocs")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = analyze(spec, continuous=False)
    assert [res.loops[f"{a}.aocs"].margins_raw.stable for a in ("h", "v")] == [n_bad == 0] * 2
