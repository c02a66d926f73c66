"""Figures: presence and content checked against the analysis numbers and independent recomputation."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

from nestdesign.report import plots as plot
from nestdesign.report.plots.style import COLORS
from nestdesign.analysis import analyze
from nestdesign.cli import main
from nestdesign.spec import load_spec, load_spec_dict

ROOT = Path(__file__).resolve().parents[1]
NESTED = ROOT / "tests" / "data" / "h7_nested.yaml"


def load_nested():
    """The H7 test spec (a DWS-FSM loop inside an AOCS loop, with a pointing budget)."""
    return load_spec(NESTED)


@pytest.fixture(scope="module")
def nested():
    spec = load_nested()
    return spec, analyze(spec)


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _by_gid(fig, gid):
    out = []
    for ax in fig.axes:
        for a in ax.get_children():
            if a.get_gid() == gid:
                out.append(a)
    return out


def test_format_hz_prefixes():
    assert plot.format_hz(0.067) == "67 mHz"
    assert plot.format_hz(112.77) == "112.8 Hz"
    assert plot.format_hz(1600.0) == "1.6 kHz"
    assert plot.format_hz(19531.25, 6) == "19.5312 kHz"
    assert plot.format_hz(None) == "-"


@pytest.mark.parametrize("lname", ["h.dws", "h.aocs"])
def test_bode_annotates_the_analysis_ugf_pm_gm(nested, lname):
    spec, res = nested
    la = res.loops[lname]
    m = la.margins
    fig = plot.plot_bode(la)
    ax_m, ax_p = fig.axes
    assert "[Hz]" in ax_p.get_xlabel() and ax_p.get_xscale() == "log"
    # the UGF line and label carry the analysis number
    (ugf_line,) = _by_gid(fig, "ugf")
    assert ugf_line.get_xdata()[0] == m.ugf_hz
    (label,) = _by_gid(fig, "ugf-label")
    assert plot.format_hz(m.ugf_hz) in label.get_text()
    # independent: the plotted |L| crosses 0 dB at the annotated UGF
    mag = ax_m.get_lines()[0]
    f, db = np.asarray(mag.get_xdata()), np.asarray(mag.get_ydata())
    k = np.flatnonzero((db[:-1] > 0) & (db[1:] <= 0))[0]
    f0 = np.exp(np.interp(0.0, [db[k + 1], db[k]], [np.log(f[k + 1]), np.log(f[k])]))
    assert f0 == pytest.approx(m.ugf_hz, rel=2e-3)
    # magnitude data is 20 log10 |L|
    np.testing.assert_allclose(db, 20 * np.log10(np.abs(la.L)), rtol=1e-12)
    # PM arrow from -180 to the phase at the UGF; the plotted phase there equals PM - 180
    (pm,) = _by_gid(fig, "pm-arrow")
    assert pm.xy == pytest.approx((m.ugf_hz, m.phase_margin_deg - 180.0))
    ph_line = ax_p.get_lines()[0]
    ph_at = np.interp(np.log(m.ugf_hz), np.log(ph_line.get_xdata()), ph_line.get_ydata())
    assert ph_at == pytest.approx(m.phase_margin_deg - 180.0, abs=0.3)
    angle = np.degrees(
        np.angle(
            np.interp(np.log(m.ugf_hz), np.log(la.f_hz), la.L.real)
            + 1j * np.interp(np.log(m.ugf_hz), np.log(la.f_hz), la.L.imag)
        )
    )
    assert (angle + 180.0) % 360.0 == pytest.approx(m.phase_margin_deg, abs=0.3)
    # GM arrow from 0 dB down to -GM at the phase crossover
    (gm,) = _by_gid(fig, "gm-arrow")
    assert gm.xy[1] == pytest.approx(-m.gain_margin_db)
    assert gm.xy[0] in m.phase_crossovers_hz
    (box,) = _by_gid(fig, "margins-box")
    assert (
        f"{m.phase_margin_deg:.2f}°" in box.get_text()
        and f"{m.gain_margin_db:.2f} dB" in box.get_text()
    )


def test_bode_overlays_continuous_view_and_marks_nyquist(nested):
    _, res = nested
    la = res.loops["h.dws"]
    fig = plot.plot_bode(la)
    ax_m = fig.axes[0]
    labels = [ln.get_label() for ln in ax_m.get_lines()]
    assert any("continuous" in s for s in labels) and any("sampled" in s for s in labels)
    cont = next(ln for ln in ax_m.get_lines() if "continuous" in ln.get_label())
    np.testing.assert_allclose(cont.get_ydata(), 20 * np.log10(np.abs(la.L_continuous)), rtol=1e-12)
    assert ax_m.get_xlim()[1] == pytest.approx(la.fs_hz / 2, rel=1e-9)


def test_bode_into_given_axes_returns_their_figure(nested):
    _, res = nested
    fig, axs = plt.subplots(2, 1)
    assert plot.plot_bode(res.loops["h.dws"], axes=axs) is fig


def test_nyquist_modulus_circle_matches_closest_approach(nested):
    _, res = nested
    la = res.loops["h.dws"]
    fig = plot.plot_nyquist(la)
    (circle,) = _by_gid(fig, "modulus-circle")
    x, y = np.asarray(circle.get_xdata()), np.asarray(circle.get_ydata())
    r = np.hypot(x + 1.0, y)
    np.testing.assert_allclose(r, la.margins.modulus_margin, rtol=1e-12)
    # independent: the closest approach of the plotted curve to -1
    curve = fig.axes[0].get_lines()[0]
    d = np.min(np.hypot(np.asarray(curve.get_xdata()) + 1, np.asarray(curve.get_ydata())))
    assert d == pytest.approx(la.margins.modulus_margin, rel=5e-3)
    (crit,) = _by_gid(fig, "critical-point")
    assert list(crit.get_xdata()) == [-1] and list(crit.get_ydata()) == [0]
    ax = fig.axes[0]
    assert ax.get_xlabel() == "Re L" and ax.get_xlim()[0] < -1 < ax.get_xlim()[1]


def test_sensitivity_draws_s_and_t_and_goal_bounds(nested):
    spec, res = nested
    for lname in ("h.dws", "h.aocs"):
        la = res.loops[lname]
        goals = spec.loop(lname).goals
        fig = plot.plot_sensitivity(la, goals=goals)
        ax = fig.axes[0]
        assert "[Hz]" in ax.get_xlabel()
        s_line = ax.get_lines()[0]
        np.testing.assert_allclose(
            s_line.get_ydata(), -20 * np.log10(np.abs(1 + la.L)), rtol=1e-9, atol=1e-12
        )
        (bound,) = _by_gid(fig, "s-bound-0")
        b = goals.s_bounds[0]
        if b.f_hz is not None:
            assert list(bound.get_xdata()) == [b.f_hz] and list(bound.get_ydata()) == [b.max_db]
        else:
            assert list(bound.get_xdata()) == list(b.band_hz) and set(bound.get_ydata()) == {
                b.max_db
            }
        assert "met" in bound.get_label()


def test_sensitivity_colours_a_violated_bound_red(nested):
    spec, _ = nested
    tight = spec.loop("h.dws").goals.model_copy(
        update={
            "s_bounds": (spec.loop("h.dws").goals.s_bounds[0].model_copy(update={"max_db": -60.0}),)
        }
    )
    spec2 = spec.model_copy(
        update={
            "axes": {
                "h": spec.axes["h"].model_copy(
                    update={
                        "dws": spec.axes["h"].dws.model_copy(update={"goals": tight}),
                        "aocs": None,
                    }
                )
            }
        }
    )
    res = analyze(spec2)
    la = res.loops["h.dws"]
    assert not {g.goal: g for g in la.goals}["s_bounds[0]"].met
    fig = plot.plot_sensitivity(la, goals=tight)
    (bound,) = _by_gid(fig, "s-bound-0")
    assert bound.get_color() == COLORS["violated"] and "VIOLATED" in bound.get_label()


def test_pointing_budget_total_mask_and_worst_margin(nested):
    _, res = nested
    pb = res.pointing["h"]
    fig = plot.plot_pointing_budget(pb)
    ax = fig.axes[0]
    assert "[Hz]" in ax.get_xlabel() and "rad/√Hz" in ax.get_ylabel()
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    for name in pb.contributions:
        assert name in lines
    (total,) = _by_gid(fig, "total")
    rss = np.sqrt(sum(np.asarray(lines[n].get_ydata()) ** 2 for n in pb.contributions))
    np.testing.assert_allclose(total.get_ydata(), rss, rtol=1e-12)
    (mask,) = _by_gid(fig, "mask")
    fm = np.asarray(mask.get_xdata())
    np.testing.assert_allclose(mask.get_ydata(), 1e-7 * np.sqrt(1 + (3e-3 / fm) ** 4), rtol=1e-12)
    assert fm[0] >= pb.band_hz[0] and fm[-1] <= pb.band_hz[1]
    (worst,) = _by_gid(fig, "worst-margin")
    assert worst.get_xdata()[0] == pb.worst_margin_hz
    assert any(f"{pb.worst_margin_db:+.1f} dB" in t.get_text() for t in ax.texts)


def test_pointing_comparison_has_one_axis_per_design(nested):
    from nestdesign.report import fsm_only_budgets

    spec, res = nested
    fo = fsm_only_budgets(spec)
    fig = plot.plot_pointing_comparison(res.pointing["h"], fo["h"])
    titles = [a.get_title() for a in fig.axes]
    assert titles == ["axis h: nested design", "axis h: FSM only (AOCS open)"]
    assert fig.axes[0].get_ylim() == fig.axes[1].get_ylim()
    single = plot.plot_pointing_comparison(res.pointing["h"])
    assert len(single.axes) == 1


def test_tuning_history_marks_the_best_start():
    hist = [
        {"start": 0, "objective": 3.0, "met": False, "trace": [9.0, 5.0, 3.0]},
        {"start": 1, "objective": 1.5, "met": True, "trace": [8.0, 2.0, 1.5]},
        {"start": 2, "objective": 2.0, "status": "met"},
    ]
    fig = plot.plot_tuning_history(hist)
    ax0, ax1 = fig.axes
    pts = ax0.collections[0].get_offsets()
    assert pts.tolist() == [[0, 3.0], [1, 1.5], [2, 2.0]]
    best = ax0.collections[1].get_offsets()
    assert best.tolist() == [[1, 1.5]]
    assert len(ax1.get_lines()) == 2 and ax1.get_xlabel() == "iteration"
    # without traces: one panel
    assert len(plot.plot_tuning_history([{"objective": 1.0}]).axes) == 1
    # the tuner's records: one marker per group, the ring on the best *verified* solve of each group
    recs = [
        {"group": "h", "start": 0, "stage": "h:dws", "objective": -2.5, "verified": None},
        {"group": "h", "start": 1, "stage": "h:dws", "objective": -2.3, "verified": True},
        {"group": "v", "start": 0, "stage": "v:dws", "objective": -2.1, "verified": False},
    ]
    ax = plot.plot_tuning_history(recs).axes[0]
    assert len(ax.collections) == 3 and ax.collections[2].get_offsets().tolist() == [
        [1, -2.3],
        [2, -2.1],
    ]
    assert ax.get_xlabel() == "local solve (in run order)"


def test_write_analysis_figures_writes_pngs(nested, tmp_path):
    from dataclasses import replace

    spec, res = nested
    res = replace(res, loops={"h.dws": res.loops["h.dws"]})  # one loop is enough here (speed)
    paths = plot.write_analysis_figures(
        res, tmp_path / "fig", spec=spec, history=[{"objective": 1.0, "met": True}], dpi=40
    )
    names = sorted(p.name for p in paths)
    assert names == sorted(["h.dws.bode.png", "h.dws.nyquist.png", "h.dws.sensitivity.png",
                            "pointing.h.png", "tuning-history.png"])
    from PIL import Image

    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        with Image.open(p) as im:
            assert (
                im.size[0] >= 5.5 * 40 and len(im.getcolors(4096) or []) > 10
            )  # a drawing, not a blank
    with Image.open(tmp_path / "fig" / "h.dws.bode.png") as im:
        assert im.size == (8 * 40, int(6.4 * 40))
    assert plt.get_fignums() == []  # all closed


def test_analyze_cli_plot(tmp_path):
    rc = main(["analyze", str(ROOT / "specs" / "single-loop.yaml"), "--plot", str(tmp_path / "p")])
    assert rc == 0
    assert sorted(p.name for p in (tmp_path / "p").iterdir()) == [
        ".nestdesign-output",  # the marker of a folder nestdesign wrote (nestdesign.atomic)
        "h.dws.bode.png",
        "h.dws.nyquist.png",
        "h.dws.sensitivity.png",
    ]


def test_bode_of_a_continuous_loop_matches_the_analytic_margins():
    # L = k/s exp(-s tau): UGF = k / 2 pi, PM = 90 deg - k tau (rad), phase crossover at pi / (2 tau)
    k, tau = 2.0, 0.05
    spec = load_spec_dict(
        {
            "name": "cont",
            "axes": {
                "h": {
                    "aocs": {
                        "plant": [{"type": "delay", "delay_s": tau}],
                        "compensator": [{"type": "gain", "k": k}, {"type": "integrator"}],
                    }
                }
            },
        }
    )
    la = analyze(spec).loops["h.aocs"]
    assert la.view == "continuous" and la.L_continuous is None
    fig = plot.plot_bode(la)
    (ugf,) = _by_gid(fig, "ugf")
    assert ugf.get_xdata()[0] == pytest.approx(k / (2 * np.pi), rel=1e-6)
    (pm,) = _by_gid(fig, "pm-arrow")
    assert pm.xy[1] + 180.0 == pytest.approx(90.0 - np.degrees(k * tau), abs=1e-3)
    (gm,) = _by_gid(fig, "gm-arrow")
    w180 = np.pi / (2 * tau)
    assert gm.xy == pytest.approx((w180 / (2 * np.pi), 20 * np.log10(k / w180)), rel=1e-4)
    assert not any(t.get_text().strip() == "Nyquist" for ax in fig.axes for t in ax.texts)
    assert "continuous" in fig.axes[0].get_title()
