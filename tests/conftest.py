"""Test-session set-up.

Two pytest-xdist workers share the machine's two cores; a multi-threaded BLAS in each would
oversubscribe them (fits then run about 2x slower), so BLAS is single-threaded here.  This must
run before numpy is first imported.
"""

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")


#: met designs of this session and their loops confirmed by independent poles
MET_CHECKED = {"designs": 0, "loops": 0, "skipped": []}


def _confirm_met_designs() -> None:
    """Meta check (issue 17): every ``tune`` in the test session that returns ``met`` has each of
    its rational and multirate-stage loops confirmed stable by independent closed-loop poles
    (:func:`stability_oracle.assert_met_designs_stable`, python-control + scipy only)."""
    import functools

    import nestdesign.tuning as tuning_pkg
    import nestdesign.tuning.core as tuning_core
    from nestdesign.spec import load_spec
    from stability_oracle import assert_met_designs_stable

    original = tuning_core.tune

    @functools.wraps(original)
    def tune(spec, *args, **kwargs):
        result = original(spec, *args, **kwargs)
        if getattr(result, "status", None) == "met":
            s = spec if hasattr(spec, "loop_names") else load_spec(spec)
            MET_CHECKED["designs"] += 1
            MET_CHECKED["loops"] += assert_met_designs_stable(s, result.params, MET_CHECKED["skipped"])
        return result

    tuning_core.tune = tuning_pkg.tune = tune


_confirm_met_designs()


def pytest_terminal_summary(terminalreporter) -> None:
    if MET_CHECKED["designs"]:
        terminalreporter.write_line(
            f"met designs confirmed by independent closed-loop poles: {MET_CHECKED['designs']} designs, "
            f"{MET_CHECKED['loops']} loops (tests/stability_oracle.py, tests/multirate_oracle.py)")
        if MET_CHECKED["skipped"]:
            names = sorted(set(MET_CHECKED["skipped"]))
            terminalreporter.write_line(f"  not checkable independently ({len(MET_CHECKED['skipped'])}): "
                                        + ", ".join(names))
