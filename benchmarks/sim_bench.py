"""Benchmark: 24 h of one axis of the nested-loop simulation vs peers on the same closed loop.

Run:  /tmp/ndv/bin/python benchmarks/sim_bench.py [--hours 24] [--fs 10000]
      python benchmarks/sim_bench.py --full-chain specs/grace-fo-nested.yaml   (issue 15 target)

Measured in the same run (inner-loop samples per second, and the ratio to our engine):

* ours, ``engine="events"`` (exact superposition), nonlinear hexapod, noise synthesised at the
  output rate: the full 24 h (8.64e8 inner samples at 10 kHz);
* ours, ``engine="events"`` with full-rate white noise (sample-path mode), 1 h;
* ours, ``engine="fullrate"`` (every inner sample through sosfilt with carried state), 120 s;
* python-control ``forced_response`` on the same linear closed DWS loop (alpha -> pointing), 2e5 samples;
* a per-sample Python loop over the same closed loop (DF2T sections), 1e5 samples;
* ``scipy.signal.lfilter`` on the linear closed loop (transfer-function form), 2e7 samples -- the
  bound for anything that touches every inner sample; ``sosfilt`` too.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
from scipy import signal

from nestdesign.sim.jitter import JitterModel, synthesize_jitter
from nestdesign.sim.core import SimCache, paper_axis_config, simulate_axis


def _timeit(fn, repeat: int = 1) -> float:
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def per_sample_loop(sos: np.ndarray, x: np.ndarray) -> np.ndarray:
    rows = [tuple(float(v) for v in r) for r in sos]
    z = [[0.0, 0.0] for _ in rows]
    y = np.empty(x.size)
    for n, xn in enumerate(x.tolist()):
        v = xn
        for (b0, b1, b2, _a0, a1, a2), zz in zip(rows, z, strict=True):
            o = b0 * v + zz[0]
            zz[0] = b1 * v - a1 * o + zz[1]
            zz[1] = b2 * v - a2 * o
            v = o
        y[n] = v
    return y


def _cpu_and_wall(fn) -> tuple[float, float]:
    """(CPU seconds of this process, wall seconds) of one call: on a shared machine the CPU time is
    the figure that transfers (BENCHMARKS.md)."""
    c, w = time.process_time(), time.perf_counter()
    fn()
    return time.process_time() - c, time.perf_counter() - w


def full_chain(hours: float, spec: str) -> None:
    """Issue 15 target: 24 h, both axes coupled, FSM-only + nested + zero-jitter, whole chain
    (jitter synthesis, noise synthesis, coupled event engine, QPR2 read-out, LPSD spectra, metrics),
    against ``run_fullrate`` (every inner sample) on the same spec in the same run, as inner
    samples per CPU second (wall seconds beside)."""
    from nestdesign.sim.core import configs_for, simulate

    dur = hours * 3600
    t, t_wall = _cpu_and_wall(lambda: simulate(spec, duration_s=dur, config="all", seed=0))
    cfgs = configs_for(spec)
    n_inner = sum(c.fs_dws_hz for c in cfgs.values()) * dur * 3  # 2 axes x 3 configurations
    from dataclasses import replace

    # the reference needs white noise (full-rate mode): same loop, environment off
    cfg = replace(cfgs["h"], environment_asd=None).with_noise(lambda f: np.full(np.shape(f), 3e-9),
                                                             lambda f: np.full(np.shape(f), 3e-9))
    d_ref = 60.0
    jit = synthesize_jitter(JitterModel(), d_ref + 10, np.random.default_rng(1))
    t_ref, t_ref_wall = _cpu_and_wall(lambda: simulate_axis(cfg, jit, d_ref, engine="fullrate", noise="fullrate",
                                                            rng=np.random.default_rng(2)))
    rate_ref = d_ref * cfg.fs_dws_hz / t_ref
    print(f"load {os.getloadavg()[0]:.2f}; OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}")
    print(f"ours: simulate({spec!r}, {hours:g} h, config='all', coupled): {t:.2f} CPU s ({t_wall:.2f} s wall) for "
          f"{n_inner:.3g} inner samples ({n_inner / t:.3g} samples per CPU s)")
    print(f"run_fullrate (h axis, {d_ref:g} s, full-rate white noise): {t_ref:.2f} CPU s ({t_ref_wall:.2f} s wall), "
          f"{rate_ref:.3g} samples per CPU s -> the same {hours:g} h x 2 axes x 3 configurations would take "
          f"{n_inner / rate_ref:.0f} CPU s; ratio {n_inner / rate_ref / t:.0f}x")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--hours", type=float, default=24.0)
    ap.add_argument("--fs", type=float, default=10_000.0)
    ap.add_argument("--full-chain", metavar="SPEC", default=None,
                    help="time simulate(SPEC, config='all') coupled against run_fullrate instead")
    args = ap.parse_args()
    if args.full_chain:
        full_chain(args.hours, args.full_chain)
        return
    fs = args.fs
    cfg = paper_axis_config("h", fs_dws_hz=fs)  # nonlinear hexapod, physics-sheet noise
    dur = args.hours * 3600
    jit = synthesize_jitter(JitterModel(), dur + 10, np.random.default_rng(1))
    rows = []

    def ours():
        simulate_axis(cfg, jit, dur, engine="events", noise="synth", rng=np.random.default_rng(2))

    ours()  # warm-up (also builds the closed loop once)
    t = _timeit(ours, 2)
    n_ours = dur * fs
    rows.append(("ours: events engine, nonlinear, synth noise", n_ours, t))

    white = cfg.with_noise(lambda f: np.full(np.shape(f), 3e-9), lambda f: np.full(np.shape(f), 3e-9))
    d1 = min(3600.0, dur)
    t = _timeit(lambda: simulate_axis(white, jit, d1, engine="events", noise="fullrate", rng=np.random.default_rng(2)))
    rows.append(("ours: events engine, full-rate white noise", d1 * fs, t))

    d2 = 120.0
    t = _timeit(lambda: simulate_axis(white, jit, d2, engine="fullrate", noise="fullrate", rng=np.random.default_rng(2)))
    rows.append(("ours: fullrate engine (sosfilt per AOCS interval)", d2 * fs, t))

    loop = SimCache().loop(cfg)
    rng = np.random.default_rng(3)
    import control

    b, a = signal.sos2tf(loop.Sa)
    sys_d = control.tf(b, a, 1.0 / fs)
    n_pc = 200_000
    x = rng.standard_normal(n_pc)
    tt = np.arange(n_pc) / fs
    t = _timeit(lambda: control.forced_response(sys_d, T=tt, U=x))
    rows.append(("python-control forced_response (linear closed loop)", n_pc, t))

    n_py = 100_000
    t = _timeit(lambda: per_sample_loop(loop.Sa, x[:n_py]))
    rows.append(("per-sample Python loop (linear closed loop)", n_py, t))

    n_lf = 20_000_000
    xl = rng.standard_normal(n_lf)
    t = _timeit(lambda: signal.lfilter(b, a, xl), 2)
    rows.append(("scipy.signal.lfilter (linear closed loop, tf form)", n_lf, t))
    t = _timeit(lambda: signal.sosfilt(loop.Sa, xl), 2)
    rows.append(("scipy.signal.sosfilt (linear closed loop, SOS form)", n_lf, t))

    ref = rows[0][1] / rows[0][2]
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cpus, "
          f"load {os.getloadavg()[0]:.2f}; OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}")
    print(f"{'what':58s} {'samples':>12s} {'time [s]':>9s} {'samples/s':>11s} {'ours / it':>9s}")
    for name, n, t in rows:
        rate = n / t
        print(f"{name:58s} {n:12.4g} {t:9.3f} {rate:11.3e} {ref / rate:9.3g}")


if __name__ == "__main__":
    main()
