"""LPSD timing: 300 bins of white noise, 1e6 and 1e7 samples, accelerated vs direct.

Run:  OPENBLAS_NUM_THREADS=1 /tmp/ndv/bin/python benchmarks/lpsd_bench.py
"""

from __future__ import annotations

import time

import numpy as np

from nestdesign.lti.spectra import lpsd


def main() -> None:
    for n in (10**6, 10**7):
        x = np.random.default_rng(0).standard_normal(n)
        for acc in (True, False):
            t = time.perf_counter()
            s = lpsd(x, 10.0, accelerate=acc)
            dt = time.perf_counter() - t
            print(f"n={n:.0e} accelerate={acc!s:5s} {dt:6.2f} s  mean PSD / (2 sigma^2 / fs) = {np.mean(s.psd) / 0.2:.3f}")


if __name__ == "__main__":
    main()
