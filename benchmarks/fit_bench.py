"""Benchmark of ``fit_plant`` on synthetic plants with known truth.

For each class and noise seed: our automatic fit (order and delay unknown), an *oracle*
(the same weighted output-error NLS on the true structure, started at the truth, with the true
delay as its start) and scikit-rf ``VectorFitting`` (benchmark-only dependency; given the true
numbers of real and complex poles, log-spaced initial poles; it has no delay term and no
per-point weights).  Model error = rms over the band of |H_fit / H_true - 1| against the
noise-free truth.  Run::

    OPENBLAS_NUM_THREADS=1 python benchmarks/fit_bench.py [--seeds 3] [--md benchmarks/fit_bench.md]
        [--real ../shared/realdata --iir-cache DIR [--iir-python /work/iirvenv/bin/python]]

``--real`` adds the real-data table (:mod:`fit_bench_real`): every file in ``../shared/realdata``
fitted by nestdesign and by IIRrational side by side.

(single-threaded BLAS: the problems are small, and on a shared 2-core machine threaded BLAS
only adds contention; the setting applies to every method in the run alike.)
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from nestdesign import FrequencyResponse  # noqa: E402
from nestdesign.fit import fit_plant  # noqa: E402
from nestdesign.fit.nls import refine  # noqa: E402
from nestdesign.fit.weights import data_weights  # noqa: E402
from nestdesign.lti.zpk import zpk_response  # noqa: E402

TWO_PI = 2 * np.pi


def pair(f_hz, q):
    w = TWO_PI * f_hz
    re = -w / (2 * q)
    im = np.sqrt(w * w - re * re)
    return [complex(re, im), complex(re, -im)]


@dataclass
class Case:
    name: str
    zeros: list
    poles: list
    k: float
    delay_s: float
    f_lo: float
    f_hi: float
    n: int
    coherence: object = 0.999  # scalar or callable f -> g2
    averages: int = 10
    note: str = ""
    fit_kw: dict = field(default_factory=dict)

    def freq(self):
        return np.geomspace(self.f_lo, self.f_hi, self.n)

    def g2(self, f):
        return self.coherence(f) if callable(self.coherence) else np.full(f.size, self.coherence)


def _dips(f):
    """Coherence 0.999 with two dips to 0.6 (e.g. mains and an excitation gap)."""
    g = 0.999 - 0.4 * np.exp(-0.5 * (np.log(f / 60.0) / 0.05) ** 2)
    return g - 0.39 * np.exp(-0.5 * (np.log(f / 3e3) / 0.1) ** 2)


CASES = [
    Case("fsm_resonance", [], pair(1600.0, 16.7) + [-TWO_PI * 3000.0], None, 150e-6, 1.0, 2e4, 400,
         note="2nd-order Q=16.7 FSM mode + 3 kHz amplifier pole, 150 us delay, 4.3 decades"),
    Case("hexapod", [], [-1 / 0.774], 1 / 0.774, 0.5, 1e-3, 1.0, 100,
         note="1st-order lag, 0.5 s delay, 3 decades, 100 points"),
    Case("res_antires", pair(120.0, 15.0), pair(50.0, 20.0) + pair(400.0, 30.0) + [-TWO_PI * 5e3],
         None, 20e-6, 1.0, 1e4, 1000,
         note="resonance/antiresonance/resonance (Q 20/15/30) + real pole, 20 us, 1000 points"),
    Case("nmp_zero", [TWO_PI * 200.0], [-TWO_PI * 10.0] + pair(1000.0, 2.0), None, 50e-6, 0.1, 1e4,
         300, note="right-half-plane zero at 200 Hz, 3 poles, 50 us, 5 decades"),
    Case("integrator", [-TWO_PI * 20.0], [0j, -TWO_PI * 100.0] + pair(2000.0, 5.0), None, 100e-6,
         0.01, 1e4, 500, note="free integrator (not fixed) + lag + Q=5 pair, 100 us, 6 decades"),
    Case("coherence_dips_7dec", pair(30.0, 8.0), pair(5.0, 10.0) + pair(300.0, 4.0) + pair(2e4, 1.5),
         None, 20e-6, 1e-2, 1e5, 700, coherence=_dips,
         note="6 poles / 2 zeros over 7 decades, coherence dips to 0.6 at 60 Hz and 3 kHz"),
]


def _gain(case):
    """Unit gain at the geometric band centre unless given."""
    if case.k is not None:
        return case.k
    fc = np.sqrt(case.f_lo * case.f_hi)
    return 1.0 / abs(zpk_response(case.zeros, case.poles, 1.0, [fc])[0])


def make(case, seed):
    f = case.freq()
    k = _gain(case)
    h0 = zpk_response(case.zeros, case.poles, k, f, case.delay_s)
    g2 = case.g2(f)
    sig = np.sqrt((1 - g2) / (2 * case.averages * g2))
    rng = np.random.default_rng([seed, CASES.index(case)])
    noise = sig * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size))
    resp = FrequencyResponse(f, h0 * np.exp(noise), coherence=g2, averages=case.averages,
                             name=case.name)
    return resp, h0, k


def err(h, h0):
    return float(np.sqrt(np.mean(np.abs(h / h0 - 1) ** 2)))


def oracle(case, resp, k):
    f = resp.f_hz
    w0 = TWO_PI * np.sqrt(f[0] * f[-1])
    s = 1j * TWO_PI * f / w0
    sig = data_weights(resp).sigma
    z = np.asarray(case.zeros, complex) / w0
    p = np.asarray(case.poles, complex) / w0
    fixed0 = np.abs(p) == 0  # the oracle keeps the integrator exact (true structure)
    h = resp.h / s ** (-int(fixed0.sum()))
    npz, npp = z.size, p.size
    kn = k * w0 ** (npz - npp)
    t0 = time.perf_counter()
    res = refine(s, h, sig, z, p[~fixed0], kn, tau=case.delay_s * w0,
                 tau_bounds=(0.0, 10 * max(case.delay_s, 1e-6) * w0))
    dt = time.perf_counter() - t0
    hm = zpk_response(res.zeros * w0, np.concatenate([res.poles * w0, np.zeros(int(fixed0.sum()))]),
                      res.k * w0 ** (npp - npz), f, res.tau / w0)
    return hm, dt


def skrf_fit(case, resp):
    try:
        import skrf
        from skrf.vectorFitting import VectorFitting
    except ImportError:
        return None, None
    p = np.asarray(case.poles, complex)
    n_real = int(np.sum(np.abs(p.imag) < 1e-9))
    n_cplx = int(np.sum(p.imag > 1e-9))
    nw = skrf.Network(frequency=skrf.Frequency.from_f(resp.f_hz, unit="hz"),
                      s=resp.h.reshape(-1, 1, 1))
    vf = VectorFitting(nw)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        vf.vector_fit(n_poles_real=n_real, n_poles_cmplx=n_cplx, init_pole_spacing="log",
                      enforce_dc=False)
    dt = time.perf_counter() - t0
    return vf.get_model_response(0, 0, resp.f_hz), dt


def run(seeds: int):
    rows = []
    fit_plant(make(CASES[1], 0)[0])  # warm-up (imports)
    for case in CASES:
        for seed in range(seeds):
            resp, h0, k = make(case, seed)
            c0, t0 = time.process_time(), time.perf_counter()
            with warnings.catch_warnings(record=True) as rec:
                warnings.simplefilter("always")
                m = fit_plant(resp, seed=seed, **case.fit_kw)
            cpu_ours, t_ours = time.process_time() - c0, time.perf_counter() - t0
            e_ours = err(m.response(resp.f_hz), h0)
            h_or, t_or = oracle(case, resp, k)
            e_or = err(h_or, h0)
            h_vf, t_vf = skrf_fit(case, resp)
            e_vf = err(h_vf, h0) if h_vf is not None else float("nan")
            rows.append(dict(
                case=case.name, seed=seed, n=resp.n_points, order=(m.zeros.size, m.poles.size),
                true=(len(case.zeros), len(case.poles)), delay=m.delay_s, true_delay=case.delay_s,
                err=e_ours, err_oracle=e_or, ratio=e_ours / e_or, t=t_ours, cpu=cpu_ours, t_oracle=t_or,
                err_vf=e_vf, t_vf=t_vf, reached=m.stats.reached_noise_floor,
                chi2_dof=m.stats.chi2_dof, warned=len(rec),
            ))
            r = rows[-1]
            print(f"{case.name:20s} s{seed} n={r['n']:4d} order {r['order']} (true {r['true']}) "
                  f"tau {r['delay']:.4g} ({r['true_delay']:.4g}) err {r['err']:.2e} oracle "
                  f"{r['err_oracle']:.2e} ratio {r['ratio']:.2f} cpu {r['cpu']:.2f}s wall {r['t']:.2f}s | skrf err "
                  f"{r['err_vf']:.2e} t {r['t_vf'] or float('nan'):.3f}s", flush=True)
    return rows


def markdown(rows, cmd):
    lines = [
        "# fit_plant benchmark", "",
        f"Command: `{cmd}`", "",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"numpy {np.__version__}; OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}; "
        f"load average at the end of the run: {os.getloadavg()[0]:.1f} "
        "(other helpers were sharing the machine; times include that contention).", "",
        "Model error = rms |H_fit/H_true - 1| over the band against the noise-free truth. "
        "Oracle = the same weighted NLS on the true structure started at the truth. "
        "scikit-rf VectorFitting is given the true numbers of real/complex poles "
        "(log-spaced start, no delay term, no per-point weights).", "",
        "| class | seed | points | order found (nz, np) | true | delay found / true | error | oracle | ratio | CPU [s] | wall [s] | skrf error | skrf wall [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['case']} | {r['seed']} | {r['n']} | {r['order']} | {r['true']} | "
            f"{r['delay']:.4g} / {r['true_delay']:.4g} | {r['err']:.2e} | {r['err_oracle']:.2e} | "
            f"{r['ratio']:.2f} | {r['cpu']:.2f} | {r['t']:.2f} | {r['err_vf']:.2e} | "
            f"{float('nan') if r['t_vf'] is None else r['t_vf']:.3f} |")
    worst = max(r["ratio"] for r in rows)
    cmax = max(r["cpu"] for r in rows)
    lines += ["", f"Worst error ratio to the oracle: **{worst:.2f}** (target <= 1.5). "
              f"Slowest fit: **{cmax:.2f} s CPU** (process_time; target < 1 s for <= 1000 "
              "points; wall time tracks CPU only on an idle machine).", ""]
    for c in CASES:
        lines.append(f"- `{c.name}`: {c.note}")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--md", default=None, help="write the markdown table here")
    ap.add_argument("--real", default=None, help="realdata folder: add the real-data table")
    ap.add_argument("--iir-cache", default=None, help="folder of cached IIRrational results")
    ap.add_argument("--iir-python", default=None,
                    help="python of the IIRrational venv (runs files missing from the cache)")
    ap.add_argument("--no-synthetic", action="store_true", help="only the real-data table")
    a = ap.parse_args(argv)
    rows = [] if a.no_synthetic else run(a.seeds)
    real = None
    if a.real:
        from fit_bench_real import markdown_real, run_real

        real = run_real(Path(a.real), Path(a.iir_cache) if a.iir_cache else None, a.iir_python)
    if a.md:
        cmd = "OPENBLAS_NUM_THREADS=1 python benchmarks/fit_bench.py " + " ".join(argv or sys.argv[1:])
        from nestdesign.atomic import atomic_write_text

        text = markdown(rows, cmd.strip()) if rows else f"# fit_plant benchmark\n\nCommand: `{cmd.strip()}`\n"
        if real is not None:
            text += "\n" + markdown_real(real)
        atomic_write_text(a.md, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
