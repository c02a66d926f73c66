"""Run LIGO IIRrational (``wield.iirrational`` 2.9.5) on one response; a helper of fit_bench.py.

IIRrational 2.9.5 needs NumPy < 2, so it runs in its own venv, e.g.::

    python3 -m venv /work/iirvenv
    /work/iirvenv/bin/pip install "wield.iirrational==2.9.5" wield.declarative "numpy<2" "scipy<1.13"

and is called as ``/work/iirvenv/bin/python benchmarks/iirrational_runner.py < in.json``.
Input JSON: ``{"f_hz": [...], "re": [...], "im": [...], "snr": [...] | null,
"coherence": [...] | null}``; output JSON: the fitted response at ``f_hz`` (re, im), the
numbers of zeros/poles, the delay, the fit wall and CPU time and the package versions.

2.9.5 does not import as shipped (``version.py`` star-imports ``_version`` which defines no
``__all__``, so ``__version__`` is missing): the runner registers a ``version`` module first.
This file imports nothing from nestdesign.
"""

from __future__ import annotations

import contextlib
import io
import json
import resource
import sys
import time
import types


def _load():
    mod = types.ModuleType("wield.iirrational.version")
    try:
        from importlib.metadata import version as _v

        ver = _v("wield.iirrational")
    except Exception:  # metadata missing: still runnable
        ver = "unknown"
    mod.version = mod.__version__ = ver
    sys.modules["wield.iirrational.version"] = mod
    import wield.iirrational.v2 as v2

    return v2, ver


def _cpu() -> float:
    """User + system CPU seconds of this process (all threads) and its children."""
    r, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime + c.ru_utime + c.ru_stime


def main() -> int:
    import numpy as np
    import scipy

    args = json.load(sys.stdin)
    v2, ver = _load()
    f = np.asarray(args["f_hz"], float)
    h = np.asarray(args["re"], float) + 1j * np.asarray(args["im"], float)
    kw = {}
    if args.get("coherence") is not None:
        kw["coherence"] = np.asarray(args["coherence"], float)
    elif args.get("snr") is not None:
        kw["SNR"] = np.asarray(args["snr"], float)
    t0, c0 = time.perf_counter(), _cpu()
    log = io.StringIO()
    with contextlib.redirect_stdout(log):
        res = v2.data2filter(data=h, F_Hz=f, **kw)
        fitter = res.fitter
        f_used = np.asarray(fitter.F_Hz, float)
        try:  # the model at every input frequency (IIRrational may drop points it distrusts)
            hf = np.asarray(fitter.ZPKrep.xfer_eval(f), complex)
        except Exception:  # older representations: only the points it kept
            hf = np.full(f.size, np.nan, complex)
            idx = np.searchsorted(f, f_used)
            hf[idx] = np.asarray(fitter.xfer_fit, complex)
    dt, cpu = time.perf_counter() - t0, _cpu() - c0
    out = {
        "re": hf.real.tolist(), "im": hf.imag.tolist(), "seconds": dt, "cpu_seconds": cpu,
        "f_used": f_used.tolist(),
        "n_zeros": int(len(fitter.zeros) + len(fitter.zeros_overlay)),
        "n_poles": int(len(fitter.poles) + len(fitter.poles_overlay)),
        "delay_s": float(getattr(fitter, "delay_s", 0.0) or 0.0),
        "versions": {"wield.iirrational": ver, "numpy": np.__version__,
                     "scipy": scipy.__version__, "python": sys.version.split()[0]},
    }
    json.dump(out, sys.stdout)
    return 0


if __name__ == "__main__":
    sys.exit(main())
