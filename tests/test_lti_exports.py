"""``nestdesign.lti`` exports its submodules' names lazily; importing one submodule stays light."""

from __future__ import annotations

import importlib
import subprocess
import sys

import nestdesign.lti as lti


def test_lazy_export_table_is_every_submodules_all():
    for mod, names in lti._EXPORTS.items():
        sub = importlib.import_module(f"nestdesign.lti.{mod}")
        assert tuple(sub.__all__) == names, mod
        for name in names:
            assert getattr(lti, name) is getattr(sub, name)
    assert len(lti.__all__) == len(set(lti.__all__))
    assert set(lti.__all__) <= set(dir(lti))


_LOADED = "import sys, nestdesign.spec.load, nestdesign.analysis, nestdesign.tuning, nestdesign.commands.tune; "


def _printed(module: str, use: str) -> list[str]:
    """What a fresh interpreter prints: is ``module`` loaded after the analysis/tuner imports, what
    ``use`` prints (it needs the module), and is it loaded then."""
    code = (f"{_LOADED}print({module!r} in sys.modules); import numpy as np; {use}; "
            f"print({module!r} in sys.modules)")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()


def test_spec_side_imports_do_not_load_scipy_signal():
    # the spec, the loop analysis and the tuner never touch scipy.signal (~1.5 s to import);
    # the spectra, which need it, still import it when used
    use = ("from nestdesign.lti import welch_asd; "
           "print(welch_asd(np.random.default_rng(0).standard_normal(4096), 10.0) is not None)")
    assert _printed("scipy.signal", use) == ["False", "True", "True"]


def test_analysis_and_tuner_imports_do_not_load_scipy_optimize():
    # scipy.optimize (~0.2 s) is only needed by the scalar refinement paths, the lsq discretisation
    # and the fitters; the scalar path still finds it when used
    use = ("from nestdesign.lti import refine_extrema; f = np.geomspace(1, 10, 20); "
           "print(round(refine_extrema(lambda x: (x - 3.3) ** 2, f, (f - 3.3) ** 2)[0], 6))")
    assert _printed("scipy.optimize", use) == ["False", "3.3", "True"]
