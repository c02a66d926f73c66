"""Robustness: plant draws from the fit covariance, Monte-Carlo statistics, engines, spec keys.

References: the fit's own linearised 1-sigma of gain and delay (``fit/core._root_sigmas``, stored
in the plant file) for the drawn plants; the covariance matrix itself for the drawn parameter
vectors; brute-force binomial tails for the yield interval; the serial engine for the dask and
process-pool engines (same numbers for any worker count); a worker killed mid-run.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.stats import binom

from nestdesign.cli import main
from nestdesign.errors import NestDesignError, SpecError
from nestdesign.plant import load_plant
from nestdesign.robust.engine import batches, run_draws
from nestdesign.robust.evaluate import Job
from nestdesign.robust.montecarlo import envelope_grids, montecarlo
from nestdesign.robust.stats import clopper_pearson, summarize, wilson
from nestdesign.robust.uncertainty import FitSampler, build_uncertainty
from nestdesign.spec import load_spec, load_spec_dict

ROOT = Path(__file__).resolve().parents[1]
PLANTS = ROOT / "plants"


def small_spec_text(extra_block: str = "uncertainty: fit", k: float = 0.4) -> str:
    return f"""
schema: nestdesign-spec
schema_version: 1
name: small
axes:
  h:
    aocs:
      fs_hz: 2.384185791015625
      plant:
        - {{type: model, path: {PLANTS / 'hexapod_h.yaml'}, measurement: {PLANTS / 'hexapod_h.txt'}, {extra_block}}}
      compensator:
        - {{type: gain, k: {k}}}
        - {{type: integrator}}
      goals: {{ugf_hz: [0.05, 0.09], pm_min_deg: 40}}
"""


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    p = tmp_path_factory.mktemp("robust") / "small.yaml"
    p.write_text(small_spec_text())
    return load_spec(p)


# ------------------------------------------------------------------------ draws
@pytest.mark.parametrize("name", ["hexapod_h", "dws_fsm_h"])
def test_fit_draws_reproduce_fit_covariance(name):
    m = load_plant(PLANTS / f"{name}.yaml")
    s = FitSampler.of(m, name)
    fc = m.fit_covariance
    # the nominal parameter vector rebuilds the stored model exactly
    f = np.geomspace(*m.band_hz, 60)
    assert np.max(np.abs(s.from_vector(fc.x).response(f) / m.response(f) - 1)) < 1e-10
    rng = np.random.default_rng(7)
    X = np.array([fc.x + s.factor @ rng.standard_normal(fc.x.size) for _ in range(20000)])
    C = np.cov(X.T)
    sd, sd_fit = np.sqrt(np.diag(C)), np.sqrt(np.diag(fc.matrix))
    assert np.max(np.abs(sd / sd_fit - 1)) < 0.03  # 20000 draws: sd of the sd estimate ~0.5 %
    corr = C / np.outer(sd, sd)
    corr_fit = fc.matrix / np.outer(sd_fit, sd_fit)
    assert np.max(np.abs(corr - corr_fit)) < 0.03
    # drawn plants: gain and delay spread = the fit's own linearised 1-sigma (stored in the file)
    plants = [s.draw(rng) for _ in range(3000)]
    assert np.std([p.k for p in plants]) == pytest.approx(m.k_sigma, rel=0.06)
    assert np.std([p.delay_s for p in plants]) == pytest.approx(m.delay_sigma_s, rel=0.06)


def test_draws_depend_on_seed_and_index_only(small):
    unc = build_uncertainty(small)
    a = [unc.draw(3, i) for i in (5, 1, 9)]
    b = {i: unc.draw(3, i) for i in (9, 5, 1)}
    for ps in a:
        pa = ps.plants[next(iter(ps.plants))]
        pb = b[ps.index].plants[next(iter(ps.plants))]
        assert pa.k == pb.k and pa.delay_s == pb.delay_s and np.array_equal(pa.poles, pb.poles)
    assert unc.draw(3, 1).parameters != unc.draw(4, 1).parameters
    assert unc.draw(3, 1).parameters != unc.draw(3, 2).parameters


def test_ranges_stay_in_their_bounds(tmp_path):
    p = tmp_path / "r.yaml"
    p.write_text(small_spec_text("uncertainty: {gain: {rel: 0.1}, delay_s: {abs: 0.05}, f_hz: {rel: 0.02}}"))
    spec = load_spec(p)
    unc = build_uncertainty(spec)
    m = load_plant(PLANTS / "hexapod_h.yaml")
    g = np.array([unc.draw(0, i).plants[unc.plants[0].path].k for i in range(400)])
    d = np.array([unc.draw(0, i).plants[unc.plants[0].path].delay_s for i in range(400)])
    f = np.array([abs(unc.draw(0, i).plants[unc.plants[0].path].poles[0]) for i in range(400)])
    assert np.all(np.abs(g / m.k - 1) <= 0.1) and np.ptp(g) > 0.15 * m.k  # uniform: fills the range
    assert np.all(np.abs(d - m.delay_s) <= 0.05 + 1e-15)
    assert np.all(np.abs(f / abs(m.poles[0]) - 1) <= 0.02 + 1e-12)


def test_matrix_fit_draws_have_the_fitted_sigma(tmp_path):
    spec = load_spec(ROOT / "specs" / "grace-fo-nested.yaml")
    unc = build_uncertainty(spec)
    um = {m.name: m for m in unc.matrices}["m_dws"]
    rng = np.random.default_rng(1)
    M = np.array([um.draw(rng) for i in range(2000)])
    assert np.allclose(M.std(axis=0) / um.sigma, 1, atol=0.07)
    assert np.allclose(M.mean(axis=0), um.nominal, atol=4 * um.sigma.max() / np.sqrt(2000) * 3)


# ------------------------------------------------------------------------ statistics
@pytest.mark.parametrize("k,n", [(0, 10), (3, 10), (95, 100), (100, 100), (970, 1000)])
def test_clopper_pearson_is_the_exact_binomial_tail(k, n):
    lo, hi = clopper_pearson(k, n)
    if k > 0:  # P(X >= k | lo) = 2.5 %
        assert binom.sf(k - 1, n, lo) == pytest.approx(0.025, rel=1e-6)
        assert lo == pytest.approx(brentq(lambda p: binom.sf(k - 1, n, p) - 0.025, 1e-12, 1 - 1e-12), abs=1e-9)
    else:
        assert lo == 0.0
    if k < n:  # P(X <= k | hi) = 2.5 %
        assert binom.cdf(k, n, hi) == pytest.approx(0.025, rel=1e-6)
    else:
        assert hi == 1.0
    wl, wh = wilson(k, n)
    assert wl <= k / n <= wh and lo <= wl + 0.05 and wh <= hi + 0.05


def test_summary_quantiles_and_worst():
    v = np.arange(100, dtype=float)[::-1]  # index i has value 99 - i
    s = summarize(v, list(range(100)), 50.0, "phase_margin_deg", {i: {"i": i} for i in range(100)})
    # inverted-CDF quantiles of 0..99: the smallest value with at least q of the sample at or below
    assert s["median"] == 49.0 and s["q01"] == 0.0 and s["q99"] == 98.0 and s["q05"] == 4.0
    assert s["worst"] == {"value": 0.0, "index": 99, "parameters": {"i": 99}}
    s = summarize(np.array([1.0, 2.5, 0.5, np.nan]), [0, 1, 2, 3], 1.0, "ugf_hz", {})
    assert s["worst"]["index"] == 1 and s["n_undefined"] == 1  # UGF: farthest from nominal in log f



# ------------------------------------------------------------------------ engines
def test_batches_cover_every_index_once():
    parts = batches(range(103), 2)
    # ~8 batches per worker: ceil(103 / 16) = 7 draws each, 15 batches
    assert sum(parts, []) == list(range(103)) and [len(p) for p in parts] == [7] * 14 + [5]
    assert batches(range(5), 2, batch_size=2) == [[0, 1], [2, 3], [4]]


def _job(spec, seed=11):
    grid, _ = envelope_grids(spec)
    return Job(spec, build_uncertainty(spec), seed, {}, grid)


def _same(a, b):
    assert sorted(a) == sorted(b)
    for i in a:
        assert a[i].metrics == b[i].metrics, i
        assert a[i].hard_goals_met == b[i].hard_goals_met
        for k in a[i].L:
            assert np.array_equal(a[i].L[k], b[i].L[k])


@pytest.fixture(scope="module")
def cluster():
    pytest.importorskip("distributed")
    from nestdesign.robust.engine import owned_local_cluster

    # the engine's own cluster: its close is bounded even after test_a_killed_worker_loses_no_draw
    # (a nanny whose worker was killed could make a plain LocalCluster.close wait forever)
    with owned_local_cluster(2) as c:
        yield c


def test_same_numbers_on_any_engine_and_worker_count(small, cluster):
    job = _job(small)
    serial, info = run_draws(job, range(6), engine="serial", progress=False)
    assert info.workers == 1
    dask2, info2 = run_draws(job, range(6), engine="dask", scheduler=cluster.scheduler_address, progress=False,
                             batch_size=1)
    assert info2.workers == 2 and info2.batches == 6
    _same(serial, dask2)
    procs, _ = run_draws(job, range(6), engine="processes", workers=2, progress=False, batch_size=3)
    _same(serial, procs)


def test_a_killed_worker_loses_no_draw(small, cluster, monkeypatch):
    from distributed import Client

    import nestdesign.robust.engine as engine

    job = _job(small, seed=5)
    n = 24
    with Client(cluster) as client:
        pids = list(client.run(os.getpid).values())
    seen = []
    collect = engine._collect

    def collect_and_kill(results, batch_out):
        if not seen:  # the first batch is back, 23 are still queued or running: kill a worker
            os.kill(pids[0], 9)
        seen.append(len(batch_out))
        return collect(results, batch_out)

    monkeypatch.setattr(engine, "_collect", collect_and_kill)
    res, info = run_draws(job, range(n), engine="dask", scheduler=cluster.scheduler_address, batch_size=1,
                          progress=False)
    assert sum(seen) == n and sorted(res) == list(range(n))
    with Client(cluster) as client:  # the nanny restarted the killed worker
        assert pids[0] not in client.run(os.getpid).values()
    ref, _ = run_draws(job, range(n), engine="serial", progress=False)
    _same(ref, res)


def test_missing_dask_is_a_clear_error(small, monkeypatch):
    import builtins

    real = builtins.__import__

    def fake(name, *a, **k):  # a venv without the [dask] extra: no distributed, no psutil
        if name.partition(".")[0] in ("distributed", "psutil"):
            raise ImportError(f"no {name}")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", fake)
    with pytest.raises(NestDesignError, match=r"pip install 'nestdesign\[dask\]'.*--engine processes"):
        run_draws(_job(small), range(2), engine="dask", workers=1, progress=False)
    from nestdesign.robust.engine import local_scheduler  # the robust tune's shared cluster

    with pytest.raises(NestDesignError, match=r"pip install 'nestdesign\[dask\]'"):
        with local_scheduler("dask", 1, None):
            pass


# ------------------------------------------------------------------------ montecarlo, CLI
def test_montecarlo_document(small):
    r = montecarlo(small, 30, seed=2, engine="serial")
    d = r.to_dict()
    assert d["schema"] == "nestdesign-montecarlo" and d["n"] == 30 and d["seed"] == 2
    s = d["loops"]["h.aocs"]["phase_margin_deg"]
    vals = np.array(d["values"]["h.aocs"]["phase_margin_deg"])
    assert s["median"] == np.quantile(vals, 0.5, method="inverted_cdf")
    assert s["worst"]["value"] == vals.min() and vals[s["worst"]["index"]] == vals.min()
    assert s["worst"]["parameters"] == r.outcomes[s["worst"]["index"]].parameters
    # the nominal entry is the analysis of the spec's own files
    from nestdesign.analysis import analyze

    nom = analyze(small, raw=False).loops["h.aocs"].margins
    assert s["nominal"] == pytest.approx(nom.phase_margin_deg, abs=1e-9)
    k = sum(d["hard_goals_met"])
    assert d["yield"]["value"] == k / 30 and d["yield"]["k"] == k
    assert d["yield"]["ci_low"] <= d["yield"]["value"] <= d["yield"]["ci_high"]
    env = d["envelopes"]["h.aocs"]
    assert np.all(np.array(env["mag_min"]) <= np.array(env["mag_q50"]))
    assert np.all(np.array(env["mag_q50"]) <= np.array(env["mag_max"]))


def test_cli_montecarlo_then_report_robustness_section(small, tmp_path, capsys):
    out = tmp_path / "mc"
    rc = main(["montecarlo", small.source_path, "-n", "3", "--engine", "serial", "--no-progress", "-o", str(out)])
    assert rc == 0
    assert (out / "montecarlo.json").is_file() and (out / "figures" / "mc_bode_h.aocs.png").is_file()
    assert "yield" in capsys.readouterr().out
    rep = tmp_path / "rep"
    assert main(["report", small.source_path, "--no-raw", "--montecarlo", str(out / "montecarlo.json"),
                 "-o", str(rep)]) == 0
    page = (rep / "index.html").read_text()
    assert "id='robustness'" in page and "3 plant draws" in page and (rep / "figures" / "mc_histograms.png").is_file()
    bad = tmp_path / "bad.json"
    bad.write_text('{"schema": "nestdesign-analysis"}')
    assert main(["report", small.source_path, "--montecarlo", str(bad), "-o", str(tmp_path / "r2")]) == 2
    assert "schema: found 'nestdesign-analysis', expected 'nestdesign-montecarlo'" in capsys.readouterr().err


def test_cli_interrupt_leaves_no_montecarlo_json(small, tmp_path, monkeypatch):
    import nestdesign.robust.montecarlo as mc

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(mc, "run_draws", boom)
    out = tmp_path / "mc"
    rc = main(["montecarlo", small.source_path, "-n", "6", "--engine", "serial", "-o", str(out)])
    assert rc == 130 and not (out / "montecarlo.json").exists()


def test_cli_montecarlo_without_uncertainty_is_a_user_error(tmp_path, capsys):
    p = tmp_path / "plain.yaml"
    p.write_text(small_spec_text("name: x"))
    rc = main(["montecarlo", str(p), "-n", "3", "--engine", "serial", "-o", str(tmp_path / "o")])
    assert rc == 2 and "no plant block or matrix declares an uncertainty" in capsys.readouterr().err


# ------------------------------------------------------------------------ spec keys
@pytest.mark.parametrize("block,msg", [
    ("uncertainty: fitt", "axes.h.aocs.plant.0.uncertainty: expected 'fit' or a mapping of ranges"),
    ("uncertainty: {gain: {rel: 0.1, abs: 2}}", "uncertainty.gain: give exactly one of rel"),
    ("uncertainty: {f_hz: {rel: -0.1}}", "uncertainty.f_hz.rel: found -0.1, expected a value > 0"),
    ("uncertainty: {wobble: {rel: 0.1}}", "uncertainty.wobble: unknown key"),
    ("uncertainty: {}", "says nothing is uncertain"),
])
def test_spec_uncertainty_errors_name_file_and_key(tmp_path, block, msg):
    p = tmp_path / "bad.yaml"
    p.write_text(small_spec_text(block))
    with pytest.raises(SpecError, match=str(p).replace(".", r"\.") + ".*" + msg.replace("(", r"\(").replace(")", r"\)")):
        load_spec(p)


def test_spec_uncertainty_only_on_model_blocks_and_robust_tuning_keys():
    d = {"axes": {"h": {"dws": {"plant": [{"type": "gain", "k": 1.0, "uncertainty": "fit"}]}}}}
    with pytest.raises(SpecError, match="plant.0.uncertainty: found uncertainty on a 'gain' block, expected it on model blocks only"):
        load_spec_dict(d, where="s.yaml")
    d = {"axes": {"h": {"dws": {"plant": [{"type": "gain", "k": 1.0}]}}},
         "tuning": {"robust": {"samples": 0, "yield": 1.5}}}
    with pytest.raises(SpecError, match="tuning.robust.samples.*tuning.robust.yield"):
        load_spec_dict(d, where="s.yaml")
    d["tuning"] = {"robust": {"samples": 8, "yield": 0.9}}
    r = load_spec_dict(d, where="s.yaml").tuning.robust
    assert (r.samples, r.yield_, r.source) == (8, 0.9, "draws")


def test_uncertainty_fit_without_covariance_names_the_block(tmp_path):
    import yaml

    d = yaml.safe_load((PLANTS / "hexapod_h.yaml").read_text())
    d.pop("fit_covariance")
    (tmp_path / "p.yaml").write_text(yaml.safe_dump(d))
    spec_text = small_spec_text().replace(str(PLANTS / "hexapod_h.yaml"), str(tmp_path / "p.yaml"))
    (tmp_path / "s.yaml").write_text(spec_text)
    with pytest.raises(SpecError, match=r"axes\.h\.aocs\.plant\.0: uncertainty: fit needs the fit's covariance"):
        build_uncertainty(load_spec(tmp_path / "s.yaml"))


# ------------------------------------------------------------------------ robust tuning
def test_robust_tune_meets_every_scenario_and_raises_the_yield(tmp_path):
    from nestdesign.robust.tuning import robust_tune

    text = small_spec_text(k="{value: 0.3, min: 0.05, max: 2.0}").replace(
        "goals: {ugf_hz: [0.05, 0.09], pm_min_deg: 40}", "goals: {ugf_hz: [0.05, 0.07], pm_min_deg: 40}")
    text += "tuning:\n  objective: {type: max_low_freq_gain}\n  starts: 1\n"
    text += "  robust: {samples: 12, yield: 0.9, seed: 4, verify_samples: 60}\n"
    p = tmp_path / "rt.yaml"
    p.write_text(text)
    spec = load_spec(p)
    r = robust_tune(spec, engine="serial", jobs=1, raw=False)
    # the nominal optimum sits on the UGF limit: about half the draws cross it
    assert r.nominal.status == "met" and r.yield_nominal["value"] < 0.9
    assert r.scenarios_met and r.rounds >= 1 and r.robust.status == "met"
    lo, hi = r.backoff["h.aocs"]["ugf_hz"]
    assert lo == 0.05 and hi < 0.07
    assert r.yield_robust["value"] >= 0.9 and r.status == "met"
    # independent check of one scenario: the robust design analysed on draw 0 of the scenario seed
    from nestdesign.analysis import analyze

    ps = build_uncertainty(spec).draw(4, 0)
    la = analyze(spec, params=r.robust.params, raw=False, plants=ps.plants).loops["h.aocs"]
    assert la.hard_goals_met and la.margins.ugf_hz <= 0.07
    d = r.to_dict()
    assert d["schema"] == "nestdesign-robust-tuning" and d["verification"]["samples"] == 60
    # the round history: the nominal design fails scenarios, the last design meets them all and its
    # augmentation draws (seed + 2, never the verification's seed + 1) reach the aim 1 - (1 - 0.9)/2
    h = d["history"]
    assert h[0]["scenarios_failed"] > 0 and h[-1]["scenarios_failed"] == 0
    assert h[-1]["augment_yield"]["n"] == 64 and h[-1]["augment_yield"]["value"] >= 0.95
    assert d["verification"]["seed"] == 5 and d["design_s"] + d["verify_s"] == pytest.approx(d["wall_s"])


# ------------------------------------------------------------------------ speed path, raw sweeps, back-off
def test_a_draw_on_the_nominal_sibling_equals_a_fresh_analysis(small):
    # the fast path (controllers and nominal files shared, no FSM-only budget) gives the numbers
    # of a plain analyze() of the drawn plant set
    from nestdesign.analysis import analyze
    from nestdesign.robust.evaluate import COUPLING_TOL, evaluate, metrics_of

    unc = build_uncertainty(small)
    job = Job(small, unc, 3, {}, {})
    for i in range(3):
        ps = unc.draw(3, i)
        ref, _ = metrics_of(analyze(small, raw=False, continuous=False, plants=ps.plants, matrices=ps.matrices,
                                    coupling_tol=COUPLING_TOL))
        got = evaluate(job, ps).metrics
        for g in ref:
            for k in ref[g]:
                assert got[g][k] == ref[g][k] or (np.isnan(got[g][k]) and np.isnan(ref[g][k])), (i, g, k)
    import pickle

    assert "system" in job.__dict__ and "system" not in pickle.loads(pickle.dumps(job)).__dict__


def _shifted_sweep(src: Path, dst: Path, gain_db: float) -> Path:
    """A copy of an SR785 text sweep with every magnitude raised by ``gain_db`` (a second sweep
    of the same plant, on another day)."""
    out = []
    for line in src.read_text().splitlines():
        if line.startswith(("+", "-")) and len(line.split()) == 3:
            f, db, ph = line.split()
            out.append(f"{f}    {float(db) + gain_db:+.7e}    {ph}")
        else:
            out.append(line)
    dst.write_text("\n".join(out) + "\n")
    return dst


def test_raw_sweeps_are_judged_on_the_raw_view_with_the_sweep_in_place(tmp_path):
    from nestdesign.analysis import analyze
    from nestdesign.robust.evaluate import evaluate

    alt = _shifted_sweep(PLANTS / "hexapod_h.txt", tmp_path / "hexapod_h_day2.txt", 20 * np.log10(1.3))
    p = tmp_path / "raw.yaml"
    p.write_text(small_spec_text(f"uncertainty: {{sweeps: raw}}, measurements: [{alt}]"))
    spec = load_spec(p)
    unc = build_uncertainty(spec)
    assert unc.plants[0].n_sweeps == 2 and unc.describe()["plants"][unc.plants[0].path]["sweeps"] == 2
    sets = unc.scenarios_over_measurements()
    assert len(sets) == 2 and not sets[0].measurements and list(sets[1].measurements) == [spec.loop("h.aocs").plant[0].measurement]
    out = evaluate(Job(spec, unc, 0, {}, {}), sets[1])
    # reference: the same loop with the day-2 file as its measurement, raw view of a plain analysis
    q = tmp_path / "ref.yaml"
    q.write_text(small_spec_text().replace(str(PLANTS / "hexapod_h.txt"), str(alt)))
    ref = analyze(load_spec(q), raw=True).loops["h.aocs"].margins_raw
    assert out.error is None
    assert out.metrics["h.aocs"]["ugf_hz"] == pytest.approx(ref.ugf_hz, rel=1e-12)
    assert out.metrics["h.aocs"]["phase_margin_deg"] == pytest.approx(ref.phase_margin_deg, abs=1e-9)
    nominal = analyze(spec, raw=False).loops["h.aocs"].margins
    assert out.metrics["h.aocs"]["ugf_hz"] > 1.1 * nominal.ugf_hz  # 30 % more gain: a higher crossover
    # draws pick either sweep, reproducibly; the raw one carries the sweep's file name
    picks = [unc.draw(0, i) for i in range(40)]
    raw_picks = [ps for ps in picks if ps.measurements]
    assert 5 < len(raw_picks) < 35
    assert all(ps.parameters[unc.plants[0].path]["raw"] == str(alt) for ps in raw_picks)
    with pytest.raises(SpecError, match=r"sweeps: raw needs measurements"):
        p.write_text(small_spec_text("uncertainty: {sweeps: raw}"))
        build_uncertainty(load_spec(p))


def test_prediction_shortfall_covers_its_probability():
    # reference: the empirical coverage of the bound of one more normal draw from n = 16 draws
    from nestdesign.robust.tuning import prediction_shortfall

    rng = np.random.default_rng(0)
    q, n, trials = 0.99, 16, 4000
    hits = 0
    for _ in range(trials):
        x = rng.normal(0.3, 2.0, n + 1)
        hits += x[-1] <= prediction_shortfall(list(x[:-1]), [], q)
    # the exact coverage of a Student-t prediction bound is q; binomial sd sqrt(q(1-q)/trials) = 0.0016
    assert abs(hits / trials - q) < 0.006
    assert prediction_shortfall([0.1, 0.2], [], 0.99) == 0.2  # n < 3: the worst seen
    assert prediction_shortfall([0.0, 0.0, 0.0], [5.0], 0.99) == 5.0  # a selected failure counts as seen
    assert prediction_shortfall([-1.0, -2.0, -1.5], [], 0.9) == 0.0  # never negative


def test_matrix_draws_follow_the_fitted_element_covariance(tmp_path):
    # a matrix file with the element covariance (elements m00 and m10 read in one sweep) is drawn
    # from it; the reference is the stored covariance itself
    import yaml

    d = yaml.safe_load((PLANTS / "matrix1_dws.yaml").read_text())
    s = np.array(d["sigma"], dtype=float).ravel()
    corr = np.eye(4)
    corr[0, 2] = corr[2, 0] = 0.8
    corr[1, 3] = corr[3, 1] = -0.5
    d["covariance"] = (corr * np.outer(s, s)).tolist()
    (tmp_path / "m.yaml").write_text(yaml.safe_dump(d))
    spec_d = load_spec(ROOT / "specs" / "grace-fo-nested.yaml").to_yaml_dict()
    spec_d["matrices"]["m_dws"]["path"] = str(tmp_path / "m.yaml")
    spec = load_spec_dict(spec_d, where="s.yaml")
    um = {m.name: m for m in build_uncertainty(spec).matrices}["m_dws"]
    rng = np.random.default_rng(2)
    M = np.array([um.draw(rng).ravel() for _ in range(6000)])
    C = np.cov(M.T)
    np.testing.assert_allclose(np.sqrt(np.diag(C)) / s, 1, atol=0.04)
    got = C / np.outer(np.sqrt(np.diag(C)), np.sqrt(np.diag(C)))
    assert np.max(np.abs(got - corr)) < 0.04  # sd of a correlation estimate from 6000 draws <= 0.013
    # without the key (older files) the elements stay independent with the fitted sigma
    del d["covariance"]
    (tmp_path / "m.yaml").write_text(yaml.safe_dump(d))
    um0 = {m.name: m for m in build_uncertainty(load_spec_dict(spec_d, where="s.yaml")).matrices}["m_dws"]
    assert um0.covariance is None
    M0 = np.array([um0.draw(rng).ravel() for _ in range(6000)])
    C0 = np.corrcoef(M0.T)
    assert np.max(np.abs(C0 - np.eye(4))) < 0.05


def test_shipped_matrices_carry_their_fitted_element_covariance():
    # plants/matrix*.yaml as `python plants/fit_examples.py` writes them: the 4x4 covariance of the
    # estimated elements, its diagonal the fitted sigma^2, positive definite
    import yaml

    for name in ("matrix1_dws", "matrix2_fsm_from_hex"):
        d = yaml.safe_load((PLANTS / f"{name}.yaml").read_text())
        cov, s = np.array(d["covariance"], dtype=float), np.array(d["sigma"], dtype=float).ravel()
        np.testing.assert_allclose(np.sqrt(np.diag(cov)), s, rtol=1e-9)
        np.testing.assert_allclose(cov, cov.T, rtol=0, atol=1e-15 * np.max(np.abs(cov)))
        assert np.all(np.linalg.eigvalsh(cov) > 0)
    um = {m.name: m for m in build_uncertainty(load_spec(ROOT / "specs" / "grace-fo-nested.yaml")).matrices}
    assert um["m_dws"].covariance is not None and um["matrix2"].covariance is not None


@pytest.mark.slow
def test_robust_tune_of_the_shipped_example_reaches_its_yield():
    # issue 16's done-when on specs/grace-fo-nested-robust.yaml (~90 s wall, ~170 CPU s on 2 workers):
    # the robust design's Monte-Carlo yield on 200 fresh draws reaches 0.95 where the nominal one's
    # does not; the verification draws (seed 2) are none of the scenarios (seed 1) or augmentation
    # draws (seed 3)
    from nestdesign.robust.tuning import robust_tune

    spec = load_spec(ROOT / "specs" / "grace-fo-nested-robust.yaml")
    r = robust_tune(spec, engine="dask", workers=2)
    assert r.status == "met" and r.scenarios_met
    assert r.yield_robust["value"] >= 0.95 > r.yield_nominal["ci_high"]
    assert r.verify_seed == 2 and r.history[-1]["augment_yield"]["value"] >= 0.975


def test_process_pool_workers_get_one_blas_thread(monkeypatch):
    # the environment a spawned worker starts with (read by BLAS when numpy loads), restored after
    from nestdesign.robust import engine

    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "8")
    monkeypatch.delenv("MKL_NUM_THREADS", raising=False)
    with engine._single_thread_env():
        assert all(os.environ[k] == "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"))
    assert os.environ["OPENBLAS_NUM_THREADS"] == "8" and "MKL_NUM_THREADS" not in os.environ


def test_cli_montecarlo_takes_quiet_like_tune_and_run():
    from nestdesign.cli import build_parser

    for cmd in (["montecarlo", "s.yaml", "-n", "3"], ["tune", "s.yaml"], ["run", "s.yaml"]):
        args = build_parser(cmd[0]).parse_args([*cmd, "--quiet", "-o", "out"])
        assert (args.no_progress if cmd[0] == "montecarlo" else args.quiet) is True
    assert build_parser("montecarlo").parse_args(["montecarlo", "s.yaml", "-n", "3", "-o", "o"]).no_progress is False


def test_owned_cluster_close_is_bounded_and_kills_what_is_left(monkeypatch):
    # a close that does not finish (as after a killed worker, when a nanny may wait forever) must not
    # hang the run: the processes the cluster started are killed and the context exits
    pytest.importorskip("distributed")
    import psutil
    from distributed import Client

    from nestdesign.robust import engine

    before = {p.pid for p in psutil.Process().children(recursive=True)}  # e.g. the module's cluster
    with engine.owned_local_cluster(1) as c:
        with Client(c) as client:
            pids = list(client.run(os.getpid).values())
        started = [p.pid for p in psutil.Process().children(recursive=True)
                   if p.pid not in before and "resource_tracker" not in " ".join(p.cmdline())]

        def hung_close(timeout=None):
            raise TimeoutError(f"closing took longer than {timeout} s")

        monkeypatch.setattr(c, "close", hung_close)
    assert pids and set(pids) <= set(started)
    for pid in started:
        try:
            assert psutil.Process(pid).wait(timeout=10) is not None or not psutil.pid_exists(pid)
        except psutil.NoSuchProcess:
            pass
    monkeypatch.undo()
    type(c).close(c, timeout=10)  # the in-process scheduler, its workers gone
