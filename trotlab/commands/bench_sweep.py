"""``trotlab bench sweep``: the same 8 runs in-process and on 1 and 2 local Dask workers
(the measurement is :mod:`trotlab.bench.sweep`)."""

from __future__ import annotations

import argparse
import json

from estimation.errors import InputError


def _handler(args: argparse.Namespace) -> int:
    from trotlab.bench.sweep import benchmark_sweep

    if not 0.5 <= args.duration <= 60 or args.repeats < 1:
        raise InputError("duration must be in [0.5, 60] s and repeats >= 1",
                         where="--duration/--repeats")  # fmt: skip
    res = benchmark_sweep(duration_s=args.duration, repeats=args.repeats)
    if args.json:
        print(json.dumps(res))
        return 0
    print(
        f"{res['runs']} runs of {res['duration_s']:g} s: in-process {res['direct_s']:.2f} s, "
        f"1 worker {res['one_worker_s']:.2f} s, 2 workers {res['two_workers_s']:.2f} s"
    )
    print(
        f"ratio (2-worker / 1-worker speed): {res['ratio']:.3f}   (target >= {res['target_ratio']})"
    )
    print(f"overhead per run vs in-process  : {100 * res['overhead']:+.1f} %   (target <= "
          f"{100 * res['target_overhead']:.0f} %)")  # fmt: skip
    print(f"  of which in the worker {100 * res['compute_overhead']:+.1f} %, dispatch "
          f"{1000 * res['dispatch_s_per_run']:.1f} ms per run; CPU overhead "
          f"{100 * res['overhead_cpu']:+.1f} %")  # fmt: skip
    print(f"2 workers: ratio without dispatch or tail {res['ratio_limit_busiest_worker']:.3f}, "
          f"CPU per run {100 * res['contention_cpu']:+.1f} % vs 1 worker; load "
          f"{res['load_avg'][0]:.2f} -> {res['load_avg'][1]:.2f} on {res['cpu_count']} cores")
    return 0


def register_bench(bench_subparsers: argparse._SubParsersAction) -> None:
    """Add ``trotlab bench sweep``."""
    p = bench_subparsers.add_parser(
        "sweep", help="8 runs in-process vs on 1 and 2 local Dask workers: speed-up and overhead"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--duration", type=float, default=4.0, help="simulated s per run (default 4)")
    p.add_argument("--repeats", type=int, default=1, help="timings per setting (best is kept)")
    p.set_defaults(func=_handler)
