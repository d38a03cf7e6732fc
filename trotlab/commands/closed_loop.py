"""``trotlab closed-loop``: one closed-loop run, or the report over seeds (wiring only).

trotlab closed-loop SCENARIO --feedback open|truth|estimate [--seed N] [--json] [-o run.mcap]
trotlab closed-loop report --seeds 0-19 -o DIR [--scenarios a,b] [--feedbacks open,truth]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from estimation.errors import InputError

from ._checks import add_force_option, check_number, check_output_file, check_output_folder
from ._seeds import seed_list

REPORT = "report"


def _scenario_names() -> tuple[str, ...]:
    from sim.closed_loop.scenarios import scenario_names

    return scenario_names()


def _list(text: str, known: tuple[str, ...], where: str) -> list[str]:
    items = [x.strip() for x in text.split(",") if x.strip()]
    bad = [x for x in items if x not in known]
    if not items or bad:
        raise InputError(
            f"unknown {where.lstrip('-')} {', '.join(bad) or repr(text)}",
            where=where,
            fix=f"choose from: {', '.join(known)}",
        )
    return items


def _run_one(args: argparse.Namespace) -> int:
    from estimation.serialization import dumps_json
    from sim.closed_loop.run import run_closed_loop

    report_only = (("--seeds", args.seeds), ("--scenarios", args.scenarios),
                   ("--feedbacks", args.feedbacks), ("--scheduler", args.scheduler))  # fmt: skip
    for flag, value in report_only:
        if value is not None:
            raise InputError(f"{flag} is an option of 'closed-loop report'", where=flag,
                             fix="run one scenario with --feedback and --seed")  # fmt: skip
    if args.seed < 0:
        raise InputError(f"must be a non-negative integer, got {args.seed}", where="--seed")
    if args.duration is not None:
        check_number(args.duration, "--duration", low=0.0, high=120.0, low_open=True, unit="s")
    if args.output is not None:
        check_output_file(args.output, suffixes=(".mcap",), force=args.force)
    result = run_closed_loop(args.scenario, args.feedback, args.seed, duration_s=args.duration)
    if args.output is not None:
        from trotlab.experiments.closed_loop.log import write_closed_loop_log

        write_closed_loop_log(args.output, result)
    doc = result.document()
    if args.json:
        print(dumps_json(doc, indent=2))
    else:
        s = result.scores
        print(
            f"{result.scenario} [{result.feedback}, seed {result.seed}, {result.variant.name}]: "
            f"speed RMSE {s.speed_tracking_rmse_mps:.3f} m/s, tilt RMS "
            f"{s.trunk_tilt_rms_deg:.2f}°, "
            + (f"FELL at {s.fall_time_s:.2f} s" if s.fell else "no fall")
        )
        if args.output is not None:
            print(f"log: {args.output}")
    return 0


def _report(args: argparse.Namespace) -> int:
    from sim.closed_loop.feedback import FEEDBACK_MODES
    from trotlab.experiments.closed_loop.report import run_cells, write_report
    from trotlab.experiments.sweep.engine import connect

    from ._progress import LazyProgress

    if args.output is None:
        raise InputError("needs an output folder", where="-o/--output", fix="give -o DIR")
    out = check_output_folder(args.output, force=args.force)
    seeds = seed_list(args.seeds or "0-19", "--seeds")
    scenarios = (
        _list(args.scenarios, _scenario_names(), "--scenarios")
        if args.scenarios
        else list(_scenario_names())
    )
    modes = _list(args.feedbacks or ",".join(FEEDBACK_MODES), FEEDBACK_MODES, "--feedbacks")
    if args.duration is not None:
        check_number(args.duration, "--duration", low=0.0, high=120.0, low_open=True, unit="s")
    n = len(scenarios) * len(modes) * len(seeds)
    with (
        LazyProgress("closed-loop", "run", total=n) as bar,
        connect(args.scheduler, None) as client,
    ):
        records = run_cells(
            client, scenarios, modes, seeds, lambda d, t: bar.update(d, t), args.duration
        )
    path, _ = write_report(
        Path(out), records, seeds, modes, overwrite=args.force,
        speed_figure="speed_steps" in scenarios, duration_s=args.duration,
    )  # fmt: skip
    print(f"report: {path}")
    return 0


def _handler(args: argparse.Namespace) -> int:
    if args.scenario == REPORT:
        return _report(args)
    if args.scenario not in _scenario_names():
        raise InputError(
            f"unknown closed-loop scenario '{args.scenario}'",
            where="SCENARIO",
            fix=f"choose one of: {', '.join(_scenario_names())}, or 'report'",
        )
    return _run_one(args)


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "closed-loop",
        help="simulation in the loop: speed hold + attitude reflex with open/truth/estimate "
        "feedback (one run, or 'report' over seeds)",
        description="Runs a closed-loop scenario (speed_steps, slope_run, slope_run_5deg, "
        "push_run, rough_run) with the controllers fed by nothing (open), the simulator's "
        "truth, or the in-loop estimate; 'report' runs every scenario × feedback over seeds "
        "on Dask and writes a table and figures.",
    )
    p.add_argument("scenario", metavar="SCENARIO", help="a closed-loop scenario, or 'report'")
    p.add_argument("--feedback", default="truth", choices=("open", "truth", "estimate"),
                   help="what the controllers see (default truth)")  # fmt: skip
    p.add_argument("--seed", type=int, default=0, help="seed of the run (default 0)")
    p.add_argument(
        "--duration", type=float, default=None, help="simulated time, s (report: of every run)"
    )
    p.add_argument("--json", action="store_true", help="print the run's record as JSON")
    p.add_argument(
        "-o", "--output", default=None, help="run: an MCAP log (render shows it); report: a folder"
    )
    p.add_argument("--seeds", default=None, help="report: seeds, e.g. 0-19 (default)")
    p.add_argument("--scenarios", default=None, help="report: comma list (default all)")
    p.add_argument(
        "--feedbacks", default=None, help="report: feedback modes (default open,truth,estimate)"
    )
    p.add_argument("--scheduler", default=None, help="report: tcp://HOST:PORT of a Dask scheduler")
    add_force_option(p)
    p.set_defaults(func=_handler)
