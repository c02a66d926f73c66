"""CPU seconds of one cold call of each stage's engine, for comparing two checkouts on a loaded machine.

CPU time (this process and its finished children, ``getrusage``) moves far less with the load of
other jobs than wall time does.  The script runs against either package layout (before the issue 11
move, ``nestdesign.spectra``/``nestdesign.simulate``; after it, ``nestdesign.lti.spectra``/
``nestdesign.sim``), so an old checkout can be timed in the same run::

    git worktree add /tmp/old c53b058; REPO=$PWD
    for what in lpsd sim fit tune; do for tree in /tmp/old $REPO; do
        (cd $tree && OPENBLAS_NUM_THREADS=1 PYTHONPATH=$tree python $REPO/benchmarks/cpu_bench.py $what)
    done; done

``lpsd``: 1e6 samples of white noise, 300 bins, accelerated and direct; ``sim``: 24 h of axis h at
10 kHz, events engine, nonlinear hexapod, synthesised noise (cold: the closed loop is built in the
call); ``fit``: the four example plants in ``plants/`` (order and delay found automatically);
``tune``: ``specs/grace-fo-nested-tune.yaml`` with 4 starts.
"""
import resource, sys, time, warnings
import numpy as np
warnings.simplefilter("ignore")
what = sys.argv[1]
def cpu():
    a = resource.getrusage(resource.RUSAGE_SELF); b = resource.getrusage(resource.RUSAGE_CHILDREN)
    return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime
def timed(fn):
    c, w = cpu(), time.perf_counter(); out = fn(); return cpu() - c, time.perf_counter() - w, out
if what == "lpsd":
    try:
        from nestdesign.lti.spectra import lpsd
    except ImportError:
        from nestdesign.spectra import lpsd
    x = np.random.default_rng(0).standard_normal(10**6)
    c1, w1, _ = timed(lambda: lpsd(x, 10.0)); c2, w2, _ = timed(lambda: lpsd(x, 10.0, accelerate=False))
    print(f"lpsd 1e6 accelerated cpu {c1:.3f} s (wall {w1:.2f}); direct cpu {c2:.3f} s (wall {w2:.2f})")
elif what == "sim":
    try:
        from nestdesign.sim.jitter import JitterModel, synthesize_jitter
        from nestdesign.sim.core import paper_axis_config, simulate_axis
    except ImportError:
        from nestdesign.jitter import JitterModel, synthesize_jitter
        from nestdesign.simulate import paper_axis_config, simulate_axis
    cfg = paper_axis_config("h", fs_dws_hz=10_000.0)
    dur = 24 * 3600
    jit = synthesize_jitter(JitterModel(), dur + 10, np.random.default_rng(1))
    c, w, _ = timed(lambda: simulate_axis(cfg, jit, dur, engine="events", noise="synth", rng=np.random.default_rng(2)))
    print(f"sim 24 h events (cold) cpu {c:.3f} s (wall {w:.2f})")
elif what == "tune":
    import nestdesign
    from nestdesign import load_spec
    spec = load_spec("specs/grace-fo-nested-tune.yaml")
    c, w, r = timed(lambda: nestdesign.tune(spec, starts=4))
    print(f"tune starts=4 (cold) cpu {c:.2f} s (wall {w:.2f}) status {r.status}")
elif what == "fit":
    from nestdesign import read_response
    from nestdesign.fit import fit_plant
    import glob
    files = sorted(glob.glob("plants/*_[hv].txt"))
    resps = [read_response(f) for f in files]
    c, w, ms = timed(lambda: [fit_plant(r) for r in resps])
    print(f"fit {len(files)} example plants (cold) cpu {c:.2f} s (wall {w:.2f})")
