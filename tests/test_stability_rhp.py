"""Stability verdicts with open-loop unstable poles, sampled and continuous, against independent poles.

Every verdict is compared with closed-loop poles computed in :mod:`stability_oracle` (python-control
and scipy on an independently built discrete model), never with nestdesign's own pole code.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

from nestdesign.analysis import analyze, compute_margins
from nestdesign.analysis.loops import NestedSystem
from nestdesign.analysis.open_loop_poles import open_loop_unstable_poles, sampled_loop_model
from nestdesign.lti.grid import loop_grid
from nestdesign.lti.sampled_poles import SampledLoopModel
from nestdesign.lti.stability import DiscreteZpk
from nestdesign.lti.zpk import Zpk
from nestdesign.spec import load_spec
from nestdesign.units import TWO_PI
from stability_oracle import independent_closed_loop_poles, independent_unstable_count

FS = 19531.25  # 80 MHz / 2^12


def _spec(tmp_path: Path, *, compensator, poles_hz, fs_hz=FS, zeros_hz=(), k=27723600.0,
          delay_s=3.478e-4, name="rhp") -> object:
    loop = {
        "plant": [{"type": "zpk", "poles_hz": list(poles_hz), "zeros_hz": list(zeros_hz), "k": k,
                   "delay_s": delay_s}],
        "compensator": compensator,
        "goals": {"ugf_hz": [50.0, 200.0], "pm_min_deg": 30, "gm_min_db": 4},
    }
    if fs_hz is not None:
        loop.update(fs_hz=fs_hz, computation_delay_samples=0.5)
    doc = {"schema": "nestdesign-spec", "schema_version": 1, "name": name, "description": "test",
           "axes": {"h": {"dws": loop}}}
    p = tmp_path / f"{name}.yaml"
    p.write_text(yaml.safe_dump(doc))
    return load_spec(p)


RHP_PLANT = [-0.01, {"f_hz": 838.0, "q": 0.9615}]  # +0.01 Hz pole (negative Hz = RHP) and the FSM pair
INTEGRATING = [{"type": "gain", "k": 700.0}, {"type": "integrator"}, {"type": "lowpass", "f_hz": 3000.0}]
PI = [{"type": "gain", "k": 628.0}, {"type": "pi", "f_zero_hz": 10.0}, {"type": "lowpass", "f_hz": 3000.0}]


def _analyze(spec):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return analyze(spec, raw=False).loops["h.dws"]


@pytest.mark.parametrize("fs_hz", [FS, None], ids=["sampled", "continuous"])
def test_issue_reproducer_rhp_pole_integrating_compensator_is_unstable(tmp_path, fs_hz):
    spec = _spec(tmp_path, compensator=INTEGRATING, poles_hz=RHP_PLANT, fs_hz=fs_hz)
    n_ind = independent_unstable_count(spec, "h.dws")
    assert n_ind >= 1  # the independent model: unstable
    la = _analyze(spec)
    m = la.margins
    assert m.stable is False and m.open_loop_rhp_poles == 1 and m.open_loop_poles_known
    stable_goal = next(g for g in la.goals if g.goal == "stable")
    assert not la.goals_met and not stable_goal.met and stable_goal.hard
    # the count: Z = P - N equals the independent number of unstable closed-loop poles
    assert m.open_loop_rhp_poles - m.encirclements == n_ind
    if fs_hz is not None:
        assert m.stability_method == "both"
        assert max(abs(np.asarray(m.closed_loop_poles))) > 1.0


@pytest.mark.parametrize("fs_hz", [FS, None], ids=["sampled", "continuous"])
def test_rhp_pole_stabilised_by_pi_is_stable_only_with_P_counted(tmp_path, fs_hz):
    spec = _spec(tmp_path, compensator=PI, poles_hz=RHP_PLANT, fs_hz=fs_hz)
    assert independent_unstable_count(spec, "h.dws") == 0
    la = _analyze(spec)
    m = la.margins
    assert m.stable is True and m.stability_method == "both"
    # stable only because the RHP pole is counted: one ccw encirclement, P = 1 (P = 0 would give Z = -1)
    assert m.open_loop_rhp_poles == 1 and m.encirclements == 1
    assert la.goals_met


def test_exact_sampled_poles_match_the_independent_model(tmp_path):
    for comp in (PI, INTEGRATING):
        spec = _spec(tmp_path, compensator=comp, poles_hz=RHP_PLANT)
        ref, discrete = independent_closed_loop_poles(spec, "h.dws")
        assert discrete
        model = sampled_loop_model(NestedSystem(spec), "h.dws")
        ours = model.closed_loop_poles()
        assert ours.size == ref.size
        for r in ref:  # every independent pole has a partner within 1e-6 (z-plane)
            assert np.min(np.abs(ours - r)) < 1e-6 * max(1.0, abs(r))


@pytest.mark.parametrize("gain", [30.0, 628.0, 20000.0])
def test_rhp_loop_gain_sweep_verdict_matches_independent_poles(tmp_path, gain):
    # too little gain cannot hold the RHP pole, too much destabilises through the delay
    comp = [{"type": "gain", "k": gain}, {"type": "pi", "f_zero_hz": 10.0}, {"type": "lowpass", "f_hz": 3000.0}]
    spec = _spec(tmp_path, compensator=comp, poles_hz=RHP_PLANT)
    n_ind = independent_unstable_count(spec, "h.dws")
    m = _analyze(spec).margins
    assert m.stable is (n_ind == 0)
    assert m.open_loop_rhp_poles - m.encirclements == n_ind


@pytest.mark.parametrize("k", [1.0, 60.0, 2000.0])
def test_conditionally_stable_sampled_loop(tmp_path, k):
    # L = k (s + w1)^2 / s^3 x lowpass: unstable at low gain (phase below -180 where |L| > 1),
    # stable in a middle range, unstable again at high gain through the sampling delay
    comp = [{"type": "gain", "k": k}, {"type": "lowpass", "f_hz": 300.0}]
    spec = _spec(tmp_path, compensator=comp, poles_hz=[0.0, 0.0, 0.0], zeros_hz=[1.0, 1.0],
                 k=1.0, delay_s=0.0, fs_hz=1000.0)
    n_ind = independent_unstable_count(spec, "h.dws")
    m = _analyze(spec).margins
    assert m.stable is (n_ind == 0)
    assert m.integrators == 3
    if k == 60.0:
        assert n_ind == 0 and len(m.phase_crossovers_hz) >= 2  # two phase crossovers
    else:
        assert n_ind > 0


def test_open_loop_pole_count_names_its_sources(tmp_path):
    spec = _spec(tmp_path, compensator=PI, poles_hz=[-0.01, -0.02, {"f_hz": 838.0, "q": 0.9615}])
    c = open_loop_unstable_poles(NestedSystem(spec), "h.dws", view="sampled")
    assert c.count == 2 and c.sources == (("plant.0 (zpk)", 2),) and "2 open-loop" in c.describe()


def test_disagreement_between_grid_and_poles_reports_unstable():
    # the grid says stable (L = 0.5/(z - 0.5)); the "model" given is a different, unstable loop
    fs = 1000.0
    f = loop_grid(1e-2, None, nyquist_hz=fs / 2)
    good = DiscreteZpk([], [0.5], 0.5, fs)
    wrong = DiscreteZpk([], [0.5], 3.0, fs)  # closed-loop pole at z = -2.5
    with pytest.warns(Warning, match="disagree"):
        m = compute_margins(f, good.response(f), L_func=good.response, rational=wrong, discrete_fs_hz=fs)
    assert m.stable is False and m.stability_method == "disagree"
    assert "Nyquist count says stable" in m.stability_detail and "unstable (1 poles)" in m.stability_detail


def test_raw_frd_only_says_P_is_unknown():
    f = loop_grid(1e-2, 1e3)
    L = Zpk([], [-1.0], 2.0).response(f)
    m = compute_margins(f, L)
    assert m.stable is True and not m.open_loop_poles_known
    assert "P assumed 0" in m.stability_method and "unknown" in m.stability_detail
    assert m.to_dict()["open_loop_poles_known"] is False


def test_slow_rhp_pole_below_the_grid_is_counted():
    # a continuous loop whose RHP pole (0.01 Hz) lies far below the analysis grid (from 1 Hz)
    a = TWO_PI * 0.01
    model = Zpk([-TWO_PI * 10.0], [a, 0.0, -TWO_PI * 3000.0], 628.0 * TWO_PI * 3000.0)
    f = loop_grid(1.0, 1e5)
    m = compute_margins(f, model.response(f), rational=model, integrators=1)
    char = np.polyadd(np.real(np.poly(model.poles)), model.k * np.real(np.poly(model.zeros)))
    assert bool(np.max(np.roots(char).real) < 0) is m.stable is True
    assert m.open_loop_rhp_poles == 1 and m.encirclements == 1 and m.stability_method == "both"


def test_sampled_loop_model_random_plants_against_scipy():
    rng = np.random.default_rng(17)
    fs = 1000.0
    import control

    from stability_oracle import _sampled_plant, _zpk_sys
    for _ in range(12):
        poles = list(rng.uniform(-300, 60, 2)) + [-TWO_PI * 100 * (1 + rng.random())]
        plant = Zpk([], poles, float(rng.uniform(1e3, 1e5)), float(rng.uniform(0, 3.5)) / fs)
        zc, pc, kc = [0.5], [float(rng.uniform(-0.9, 0.99))], float(rng.uniform(0.01, 2))
        ours = SampledLoopModel(plant, np.array(zc, complex), np.array(pc, complex), kc, fs, 0.0)
        pd = _sampled_plant(_zpk_sys(plant.zeros, plant.poles, plant.k), plant.delay_s, fs)
        ref = control.poles(control.feedback(control.tf([kc, -kc * zc[0]], [1, -pc[0]], 1 / fs) * pd, 1))
        got = ours.closed_loop_poles()
        assert got.size == ref.size
        for r in ref:
            assert np.min(np.abs(got - r)) < 1e-6 * max(1, abs(r))
        assert ours.open_loop_unstable_poles() == sum(p > 0 for p in poles) + (abs(pc[0]) > 1)
        assert math.isfinite(float(np.max(np.abs(got))))


def _tunable(comp):
    out = [dict(b) for b in comp]
    out[0] = {"type": "gain", "k": {"value": comp[0]["k"], "min": 10.0, "max": 5000.0}}
    return out


@pytest.mark.parametrize("comp, can_meet", [(INTEGRATING, False), (PI, True)], ids=["integrating", "pi"])
def test_tune_never_returns_an_unstable_rhp_loop_met(tmp_path, comp, can_meet):
    from nestdesign import tune
    from stability_oracle import assert_met_designs_stable

    spec = _spec(tmp_path, compensator=_tunable(comp), poles_hz=RHP_PLANT)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = tune(spec, starts=2, seed=0)
    if r.status == "met":
        assert can_meet  # the integrating compensator cannot hold the RHP pole: never met
        assert assert_met_designs_stable(spec, r.params) == 1  # confirmed by independent poles
    else:
        assert not can_meet, r.status
        assert not r.goal("h.dws", "stable").met


def test_shipped_specs_verdicts_match_independent_poles():
    root = Path(__file__).resolve().parents[1]
    checked = 0
    for path in sorted((root / "specs").glob("*.yaml")):
        spec = load_spec(path)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = analyze(spec, raw=False)
        for lname, la in res.loops.items():
            n = independent_unstable_count(spec, lname)
            if n is None:  # inner closed loops / decimators: no independent rational model
                continue
            assert la.margins.stable is (n == 0), (path.name, lname, n, la.margins.stability_detail)
            assert la.margins.stability_method == "both", (path.name, lname)
            checked += 1
    assert checked >= 4  # single-loop, fsm-only h/v, nested h/v dws
