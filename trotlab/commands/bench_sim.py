"""``trotlab bench sim``: bare ``mj_step`` loop vs the full scenario loop, and the estimate-fed
closed loop, measured in one run (the measurements are :mod:`trotlab.bench.sim` and
:mod:`trotlab.bench.in_loop`)."""

from __future__ import annotations

import argparse
import json

from estimation.errors import InputError

from ._options import as_options


def _handler(args: argparse.Namespace) -> int:
    from trotlab.bench.in_loop import benchmark_in_loop
    from trotlab.bench.sim import benchmark_loops

    if not args.duration > 0 or args.repeats < 1:
        raise InputError("duration must be > 0 and repeats >= 1", where="--duration/--repeats")
    with as_options({"variant": "--variant"}):
        res = benchmark_loops(duration_s=args.duration, repeats=args.repeats, variant=args.variant)
    if not args.no_in_loop:
        res.update(benchmark_in_loop(duration_s=args.duration, repeats=args.repeats))
    if args.json:
        print(json.dumps(res))
        return 0
    print(f"model variant     : {res['variant']} (physics step {1e3 * res['physics_dt_s']:g} ms)")
    print(f"bare mj_step loop : {res['bare_steps_per_s']:10.0f} steps/s")
    print(f"trot, no truth    : {res['trot_physics_steps_per_s']:10.0f} steps/s")
    print(f"full scenario loop: {res['full_steps_per_s']:10.0f} steps/s")
    print(f"ratio (loop only) : {res['ratio']:10.3f}")
    print(
        f"sensors {1e3 * res['sensors_s']:.1f} ms + log {1e3 * res['log_write_s']:.1f} ms"
        f" per run → {res['full_with_sensors_log_steps_per_s']:.0f} steps/s"
    )
    print(
        f"ratio with sensors and logging: {res['ratio_with_sensors_log']:.3f}"
        f"   (target >= {res['target_ratio']})"
    )
    print(
        "ratio with sensors and logging vs the trot's own physics: "
        f"{res['ratio_with_sensors_log_vs_trot_physics']:.3f}"
    )
    if not args.no_in_loop:
        print(
            f"in the loop ({res['in_loop_scenario']}, estimate-fed, {res['in_loop_variant']}): "
            f"{res['in_loop_steps_per_s']:.0f} steps/s, ratio_in_loop "
            f"{res['ratio_in_loop']:.3f} (target >= {res['target_ratio_in_loop']}), "
            f"real-time factor {res['in_loop_realtime_factor']:.1f} on one core"
        )
    return 0


def register_bench(bench_subparsers: argparse._SubParsersAction) -> None:
    """Add ``trotlab bench sim``."""
    p = bench_subparsers.add_parser(
        "sim", help="steps/s of bare mj_step vs the full cheetah_run loop, and their ratio"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--duration", type=float, default=3.0, help="simulated s per measurement")
    p.add_argument("--repeats", type=int, default=3, help="alternating measurements per loop")
    p.add_argument(
        "--variant",
        default=None,
        metavar="NAME",
        help="robot model variant (default: cheetah_run's, velcro; rigid = the shipped model)",
    )
    p.add_argument(
        "--no-in-loop",
        action="store_true",
        help="skip the closed loop with the in-loop IMU and estimator (ratio_in_loop)",
    )
    p.set_defaults(func=_handler)
