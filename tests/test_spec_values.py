"""Every spec value is validated at the boundary (issue 17.3, 17.5, 13.3): numbers, ranges, bands,
root lists, bounds and seeds; each bad value is one line in the project's own wording, exit 2."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from nestdesign import SpecError
from nestdesign.cli import main
from nestdesign.spec import load_spec, load_spec_dict

ROOT = Path(__file__).resolve().parents[1]
SINGLE = ROOT / "specs" / "single-loop.yaml"
PYDANTIC_WORDS = ("Value error", "Input should", "validation error", "pydantic", "For further information")

# (--set assignment, expected fragment of the one-line message)
BAD = [
    ("axes.h.dws.goals.ugf_hz=[null, 115]", "goals.ugf_hz: found [None, 115], expected [min, max] in Hz"),
    ("axes.h.dws.goals.ugf_hz=[150, 80]", "goals.ugf_hz: found a reversed range [150, 80]"),
    ("axes.h.dws.goals.ugf_hz=abc", "goals.ugf_hz: found 'abc', expected a frequency in Hz"),
    ("axes.h.dws.plant.0.poles_hz=[null]", "plant.0.poles_hz.0: found None, expected a number (Hz) or {f_hz, q}"),
    ("axes.h.dws.plant.0.poles_hz=['abc']", "plant.0.poles_hz.0: found 'abc', expected a number (Hz)"),
    ("axes.h.dws.plant.0.poles_hz=[{f_hz: 1, q: {}}]", "plant.0.poles_hz.0.q: found {}, expected a quality factor"),
    ("axes.h.dws.plant.0.poles_hz=[{f_hz: -1, q: 2}]", "plant.0.poles_hz.0.f_hz: found -1, expected a frequency"),
    ("axes.h.dws.plant.0.poles_hz=[1e300]", "plant.0.poles_hz.0: found 1e+300, expected 0 or"),
    ("axes.h.dws.plant.0.poles_hz=5", "plant.0.poles_hz: found 5, expected a list of roots"),
    ("axes.h.dws.plant.0.k=0", "plant.0.k: found 0, expected a non-zero gain"),
    ("axes.h.dws.compensator.2.q=0", "compensator.2.q: found 0, expected a quality factor Q in [0.0001, 1e+06]"),
    ("axes.h.dws.compensator.0.k={1: 2}", "compensator.0.k: found {1: 2}, expected a number or {value, min, max, tune}"),
    ("axes.h.dws.compensator.0.k=1e300", "compensator.0.k: found 1e+300, expected a non-zero gain with 1e-30 <= |k|"),
    ("axes.h.dws.compensator.0.k=.nan", "compensator.0.k: found nan, expected a finite number"),
    ("axes.h.dws.compensator.0.k=true", "compensator.0.k: found True, expected a non-zero gain"),
    ("axes.h.dws.compensator.0.k={value: 1e9, min: 50, max: 5000}",
     "compensator.0.k.value: found 1000000000.0, expected a start value within [min, max] = [50.0, 5000.0]"),
    ("axes.h.dws.compensator.0.k={value: 100, min: 500, max: 50}", "compensator.0.k.min: found min 500 above max 50"),
    ("axes.h.dws.compensator.1.n=2.5", "compensator.1.n: found 2.5, expected an integer in [0, 4]"),
    ("axes.h.dws.goals.s_peak_max_db=-1e308", "goals.s_peak_max_db: found -1e+308, expected a value >= -400"),
    ("axes.h.dws.goals.s_bounds=[{band_hz: [1.0, 0.5], max_db: -3}]",
     "goals.s_bounds.0.band_hz: found a reversed band [1, 0.5], expected [low, high] with low < high"),
    ("axes.h.dws.goals.s_bounds=[{band_hz: [2, 2], max_db: -3}]", "found an empty band [2, 2]"),
    ("axes.h.dws.goals.s_bounds=[{band_hz: [-1, 2], max_db: -3}]", "goals.s_bounds.0.band_hz.0: found -1, expected a value > 0"),
    ("tuning.objective.band_hz=[1.0, 0.5]", "tuning.objective.band_hz: found a reversed band"),
    ("tuning.seed=-1", "tuning.seed: found -1, expected a value >= 0"),
    ("tuning.seed=1e30", "tuning.seed: found 1e+30, expected an integer"),
    ("simulation.seed=99999999999999999999", "simulation.seed: found 99999999999999999999, expected a value <= 4294967295"),
    ("axes.h.dws.fs_hz=.inf", "axes.h.dws.fs_hz: found inf, expected a finite number"),
    ("axes.h.dws.fs_hz=0", "axes.h.dws.fs_hz: found 0, expected a value > 0"),
    ("axes.h.dws.f_max_hz=20000", "axes.h.dws.f_max_hz: found 20000, expected at most the Nyquist frequency"),
    ("axes.h.dws.computation_delay_samples=1e6", "computation_delay_samples: found 1000000.0, expected a value <= 100"),
    ("axes.h.dws.plant.0.delay_s=1e300", "plant.0.delay_s: found 1e+300, expected a delay in s in [0, 10000]"),
    ("axes.h.dws.plant.0.delay_s=10", "axes.h.dws.plant: found a total delay of 10 s"),
    ("axes.h.dws.fs_hzz=1", "axes.h.dws.fs_hzz: unknown key, expected one of ["),
    ("axes.h.dws.goals.pm_min_deg=120", "goals.pm_min_deg: found 120, expected a value <= 90"),
    ("axes.h.dws.hold=foh", "axes.h.dws.hold: found 'foh', expected one of zoh or none"),
    ("axes.h.dws.plant=[]", "axes.h.dws.plant: found an empty plant chain"),
    ("axes={}", "axes: found no axis, expected at least one"),
    ("axes.h.dws.compensator.0=5", "compensator.0: found 5, expected a mapping"),
    ("axes.h.dws.compensator.0.uncertainty=fit",
     "compensator.0.uncertainty: found key 'uncertainty', which compensator block 'gain' does not use"),
]


def _cli_line(capsys, assignment: str) -> tuple[int, str]:
    rc = main(["analyze", str(SINGLE), "--set", assignment])
    err = capsys.readouterr().err.strip()
    return rc, err


@pytest.mark.parametrize("assignment, expected", BAD, ids=[b[0] for b in BAD])
def test_bad_value_is_one_clean_line_and_exit_2(capsys, assignment, expected):
    with pytest.raises(SpecError) as exc:
        load_spec(SINGLE, overrides=[assignment])
    msg = str(exc.value)
    assert msg.startswith(f"{SINGLE}: "), msg
    assert expected in msg, msg
    assert not any(w in msg for w in PYDANTIC_WORDS), msg
    assert "\n" not in msg
    rc, err = _cli_line(capsys, assignment)
    assert rc == 2
    assert len(err.splitlines()) == 1 and expected in err and "Traceback" not in err, err


def test_empty_path_is_refused_not_read_as_the_spec_folder(tmp_path):
    # found by the spec fuzzer: path '' became the spec's folder, then IsADirectoryError in analyze
    d = yaml.safe_load((ROOT / "specs" / "grace-fo-nested.yaml").read_text())
    d["axes"]["h"]["dws"]["plant"][0]["path"] = ""
    p = tmp_path / "e.yaml"
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(SpecError, match=r"axes\.h\.dws\.plant\.0\.path: found '', expected a file path"):
        load_spec(p)


def test_exponent_numbers_are_numbers():
    # PyYAML (YAML 1.1) reads 1e2 as a string; the spec reads it as 100
    spec = load_spec(SINGLE, overrides=["axes.h.dws.goals.ugf_hz=1e2", "axes.h.dws.compensator.0.k=7E2",
                                        "axes.h.dws.fs_hz=1.953125e4"])
    loop = spec.loop("h.dws")
    assert loop.goals.ugf_hz.bounds() == pytest.approx((99.0, 101.0))
    assert loop.compensator[0].params["k"] == 700.0
    assert loop.fs_hz == 19531.25
    # plain dict input (no YAML) with numeric strings is read the same way
    d = yaml.safe_load(SINGLE.read_text())
    d["axes"]["h"]["dws"]["goals"]["ugf_hz"] = "1e2"
    assert load_spec_dict(d).loop("h.dws").goals.ugf_hz.target == 100.0


def test_limits_are_inclusive_and_sane_values_pass():
    spec = load_spec(SINGLE, overrides=["axes.h.dws.computation_delay_samples=100",
                                        "axes.h.dws.goals.s_peak_max_db=400", "tuning.seed=4294967295",
                                        "axes.h.dws.compensator.0.k={value: 50, min: 50, max: 5000}"])
    assert spec.loop("h.dws").computation_delay_samples == 100
    assert spec.tuning.seed == 2**32 - 1


def test_resonant_gain_of_zero_is_refused_not_a_division_by_zero():
    d = yaml.safe_load(SINGLE.read_text())
    d["axes"]["h"]["dws"]["compensator"].append({"type": "resonant_gain", "f_hz": 10.0, "q": 3.0, "gain": 0})
    with pytest.raises(SpecError, match=r"compensator\.3\.gain: found 0, expected a ratio in \[1e-12, 1e\+12\]"):
        load_spec_dict(d, where="x.yaml")


def test_notch_depth_zero_is_an_ideal_notch():
    d = yaml.safe_load(SINGLE.read_text())
    d["axes"]["h"]["dws"]["compensator"].append({"type": "notch", "f_hz": 500.0, "q": 2.0, "depth": 0})
    from nestdesign.analysis.loops import NestedSystem

    ns = NestedSystem(load_spec_dict(d))
    c = ns.compensator("h.dws")
    assert np.min(np.abs(c.zeros.real)) == 0.0  # zeros on the imaginary axis at 500 Hz
    assert np.max(np.abs(c.zeros.imag)) == pytest.approx(2 * np.pi * 500.0)
