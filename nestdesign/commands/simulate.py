"""``nestdesign simulate SPEC``: multirate time-domain verification with jitter, noise and TTL."""

from __future__ import annotations

import time
from pathlib import Path

from nestdesign.atomic import atomic_directory, check_output_folder
from nestdesign.commands._common import add_spec_arguments, fmt, load_spec_from_args, nonneg_int, pos_int, write_json
from nestdesign.errors import SimulationError
from nestdesign.report.plots.sim import save_figures
from nestdesign.sim.core import CONFIGS, configs_for, parse_duration, simulate
from nestdesign.sim.measure import SweptSine, measure_loop, write_measurement

#: longest simulated time span accepted (bounded work: the outer loop's samples and memory scale with it)
MAX_DURATION_S = 10 * 86400.0

NAME = "simulate"
HELP = "time-domain simulation of the nested loops (jitter, noise, hexapod nonlinearity, TTL)"
DESCRIPTION = (
    "Simulate every axis of SPEC (DWS-FSM loop at its controller rate, CIC decimation, AOCS and "
    "hexapod with nonlinearity, GRACE-FO-like jitter) and write OUT/simulation.json and figures. "
    "SPEC may be 'paper' for the paper's loops on the physics-sheet plants."
)


def add_arguments(p) -> None:
    add_spec_arguments(p)
    p.add_argument("--duration", default=None, help="length, e.g. 24h, 90min, 600s (default: the spec's)")
    p.add_argument("--config", choices=list(CONFIGS), default="both",
                   help="loops to run; 'both' runs FSM-only and nested on the same jitter and noise, "
                        "'all' adds zero-jitter (nested, jitter simulator static)")
    p.add_argument("--decoupled", action="store_true",
                   help="simulate each axis alone (Matrix2 by its diagonal) instead of both through the 2x2 matrices")
    p.add_argument("--seed", type=nonneg_int, default=None, help="random seed (default: the spec's)")
    p.add_argument("--seeds", type=pos_int, default=1, metavar="N",
                   help="run N noise/jitter realisations (seeds SEED..SEED+N-1); metrics as median and 16-84 %%")
    p.add_argument("--workers", type=pos_int, default=None, metavar="N",
                   help="processes for the --seeds realisations (default: as many as cores, at most N seeds)")
    p.add_argument("--inner-rate", type=float, default=None, metavar="HZ",
                   help="override the DWS loop rate (controllers re-discretised)")
    p.add_argument("--engine", choices=["events", "fullrate"], default="events",
                   help="exact event superposition (fast) or every inner sample (verification)")
    p.add_argument("--noise", choices=["synth", "fullrate", "off"], default="synth",
                   help="sensor noise synthesised at the output rate, full-rate white, or off")
    p.add_argument("--linear", action="store_true", help="switch the hexapod nonlinearity off")
    p.add_argument("--coefficients", metavar="coefficients.json", default=None,
                   help="run the exported discrete controllers (nestdesign export) instead of the spec's")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--measure", action="append", default=None, metavar="LOOP",
                   help="instead of the run: simulated SR785 swept-sine open-loop measurement of LOOP "
                        "(e.g. h.dws, v.aocs; repeatable), written to OUT/measure_<LOOP>.txt")
    p.add_argument("--measure-band", nargs=2, type=float, default=None, metavar=("F1", "F2"),
                   help="sweep limits in Hz (default: fs/2000..fs/20 for a DWS loop, fs/250..fs/8 for AOCS)")
    p.add_argument("--measure-points", type=int, default=60, help="number of sweep frequencies (default 60)")
    p.add_argument("--measure-amplitude", type=float, default=1e-6, help="injection amplitude in rad (default 1e-6)")
    p.add_argument("--settle-cycles", type=int, default=15, help="cycles discarded per frequency (default 15)")
    p.add_argument("--integration-cycles", type=int, default=20, help="cycles demodulated per frequency (default 20)")
    p.add_argument("-o", "--out", required=True, metavar="OUT", help="output folder")


def run(args) -> int:
    check_output_folder(args.out)  # refuse a user's folder before any work

    if args.spec == "paper":
        spec = "paper"
        duration = args.duration or "24h"
        seed = 0 if args.seed is None else args.seed
        mask = (100e-9, 3e-3)
        if args.overrides:

            raise SimulationError("--set needs a spec file, not 'paper'")
    else:

        spec = load_spec_from_args(args)
        duration = args.duration or spec.simulation.duration_s
        seed = spec.simulation.seed if args.seed is None else args.seed
        pt = spec.requirements.pointing
        mask = (pt.mask.level_rad_rthz, pt.mask.f_c_hz) if pt is not None else (100e-9, 3e-3)
    if args.measure:
        return _measure(spec, args)
    duration_s = parse_duration(duration)
    if duration_s > MAX_DURATION_S:
        raise SimulationError(
            f"duration {duration!r} = {duration_s:.6g} s: longer than the {MAX_DURATION_S:.0f} s "
            f"({MAX_DURATION_S / 86400:g} d) a simulation run accepts; split it into shorter runs"
        )
    t0 = time.perf_counter()
    res = simulate(spec, duration_s=duration_s, config=args.config, seed=seed,
                   engine=args.engine, noise=args.noise, inner_rate_hz=args.inner_rate, nonlinear=not args.linear,
                   coefficients=args.coefficients, decoupled=args.decoupled, seeds=args.seeds,
                   workers=args.workers)
    elapsed = time.perf_counter() - t0
    out = Path(args.out)
    doc = res.to_json_dict()
    doc["provenance"]["elapsed_s"] = round(elapsed, 3)
    with atomic_directory(out) as tmp:  # the folder is replaced as a whole: no stale figures
        write_json(tmp / "simulation.json", doc)
        if not args.no_figures:
            save_figures(res, tmp, mask_level_rad_rthz=mask[0], f_c_hz=mask[1])
    for ax, m in doc["axes"].items():
        print(f"{ax}: pointing std fsm-only {fmt(m['pointing_std_fsm_only_rad'], '.3e')} rad, nested "
              f"{fmt(m['pointing_std_nested_rad'], '.3e')} rad, improvement "
              f"{fmt(m['pointing_improvement_db'], '.2f')} dB; TTL suppression <6 mHz "
              f"{fmt(m['ttl_suppression_below_6mhz'], '.3g')}x, <0.45 mHz {fmt(m['ttl_suppression_below_0p45mhz'], '.3g')}x; "
              f"SAA peak {fmt(m['saa_peak_rad'] * 1e6, '.3g')} urad")
    for ax, st in ((doc.get("seeds") or {}).get("axes") or {}).items():
        g = st.get("pointing_improvement_db")
        if g:
            print(f"{ax}: over {g['n']} seeds, improvement median {g['median']:.2f} dB, 16-84 % "
                  f"[{g['p16']:.2f}, {g['p84']:.2f}] dB")
    tt = doc.get("ttl_total") or {}
    if tt.get("ttl_nested_max_m_rthz") is not None:
        cross = tt.get("ttl_crossover_hz")
        print(f"TTL (total LPS): suppression <6 mHz {fmt(tt.get('ttl_suppression_below_6mhz'), '.3g')}x, <0.45 mHz "
              f"{fmt(tt.get('ttl_suppression_below_0p45mhz'), '.3g')}x; nested max "
              f"{tt['ttl_nested_max_m_rthz'] * 1e12:.3g} pm/rtHz; crossover "
              + ("none" if cross is None else f"{cross * 1e3:.3g} mHz"))
    print(f"wrote {out / 'simulation.json'} ({elapsed:.1f} s)")
    return 0


def _measure(spec, args) -> int:
    cfgs = configs_for(spec, args.inner_rate)
    out = Path(args.out)
    jobs = []
    for name in args.measure:
        ax, _, kind = name.partition(".")
        if ax not in cfgs or kind not in ("dws", "aocs"):
            raise SimulationError(
                f"--measure {name!r}: expected <axis>.dws or <axis>.aocs with axis one of {sorted(cfgs)}"
            )
        cfg = cfgs[ax]
        fs = cfg.fs_dws_hz if kind == "dws" else cfg.fs_aocs_hz
        band = args.measure_band or ((fs / 2000, fs / 20) if kind == "dws" else (fs / 250, fs / 8))
        sweep = SweptSine(band[0], band[1], args.measure_points, args.measure_amplitude,
                          args.settle_cycles, args.integration_cycles)
        jobs.append((name, cfg, kind, sweep))
    done = []
    with atomic_directory(out) as tmp:  # all validated before; the folder replaced as a whole
        for name, cfg, kind, sweep in jobs:
            t0 = time.perf_counter()
            m = measure_loop(cfg, kind, sweep)
            write_measurement(m, tmp / f"measure_{name}.txt")
            done.append((out / f"measure_{name}.txt", sweep, time.perf_counter() - t0))
    for path, sweep, dt in done:
        print(f"wrote {path} ({sweep.points} points {sweep.f_start_hz:.4g}-{sweep.f_stop_hz:.4g} Hz, "
              f"{dt:.1f} s)")
    return 0
