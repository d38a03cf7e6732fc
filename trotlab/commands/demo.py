"""``trotlab demo``: simulate a trot, run the estimators, write a log and a short report."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import Any

from estimation.outputs import atomic_folder

from ._checks import add_force_option, check_output_folder
from ._progress import LazyProgress


def _moved(res: Any, stage: Path, out: Path) -> Any:
    """The demo's result with its paths in the final folder instead of ``DIR.partial``."""

    def at(path: Path) -> Path:
        return out / path.relative_to(stage)

    return dataclasses.replace(
        res,
        out_dir=out,
        log_path=at(res.log_path),
        report_md=at(res.report_md),
        report_html=at(res.report_html),
        figures={k: at(p) for k, p in res.figures.items()},
    )


def _handler(args: argparse.Namespace) -> int:
    from estimation.serialization import dumps_json
    from trotlab.experiments.demo import DEMO_STEPS, run_demo

    out = check_output_folder(args.output, force=args.force)
    # Built in DIR.partial/; DIR (an older demo with --force) is replaced only once complete.
    with (
        atomic_folder(out, overwrite=args.force) as stage,
        LazyProgress("demo", "step", total=len(DEMO_STEPS)) as bar,
    ):
        res = run_demo(
            stage,
            seed=args.seed,
            duration_s=args.duration,
            progress=lambda label: bar.update(label=label),
        )
    res = _moved(res, stage, out)
    h = res.headline
    if args.json:
        doc = {"log": res.log_path, "report": res.report_md, **vars(h)}
        print(dumps_json(doc, indent=2, unknown="raise"))
        return 0
    print(f"log:     {res.log_path}")
    print(f"report:  {res.report_md}  (and {res.report_html.name})")
    print(f"figures: {res.out_dir / 'figures'}")
    print(
        f"trot:    {h.distance_m:.2f} m in {h.duration_s:g} s, "
        f"{h.mean_speed_mps:.2f} m/s, fell={h.fell}"
    )
    print(
        f"attitude RMSE vs truth: EKF roll {h.ekf_roll_rmse_deg:.2f}° pitch "
        f"{h.ekf_pitch_rmse_deg:.2f}°; gyro only roll {h.gyro_only_roll_rmse_deg:.2f}° "
        f"pitch {h.gyro_only_pitch_rmse_deg:.2f}°"
    )
    print(
        "forward acceleration corr vs truth: "
        + ", ".join(f"{k} {v:.2f}" for k, v in h.fwd_acc_corr.items())
    )
    print(f"speed by integration: {h.speed_error_end_mps:.2f} m/s off at the end")
    print(
        f"beyond the report, legged filter: speed RMSE forward {h.legged_forward_rmse_mps:.3f} "
        f"up {h.legged_up_rmse_mps:.3f} m/s, {h.legged_speed_error_end_mps:.2f} m/s off at the "
        f"end; roll {h.legged_roll_rmse_deg:.2f}° pitch {h.legged_pitch_rmse_deg:.2f}°"
    )
    print(f"time:    {h.wall_time_s:.1f} s")
    return 0


def seed_arg(text: str) -> int:
    """argparse type of ``--seed`` (also used by ``trotlab reproduce``): an integer ≥ 0."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"seed must be a non-negative integer, got {text!r}")
    return value


def _duration(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number of seconds, got {text!r}") from None
    if not 2.0 <= value <= 120.0:
        raise argparse.ArgumentTypeError(f"must be between 2 and 120 s, got {text!r}")
    return value


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "demo",
        help="simulate a trot, estimate, write a log and a short report (the main job)",
        description="One cheetah_run with the report's IMU and MoCap, the attitude EKF, "
        "gyro-only integration, the locomotion Kalman filter and its baselines; writes "
        "DIR/trot.mcap, DIR/report.md, DIR/report.html and DIR/figures/.",
    )
    p.add_argument("-o", "--output", default="trotlab-demo", metavar="DIR",
                   help="output folder (default: ./trotlab-demo)")  # fmt: skip
    p.add_argument("--seed", type=seed_arg, default=0, help="scenario seed (default 0)")
    p.add_argument("--duration", type=_duration, default=10.0, help="simulated seconds (10)")
    p.add_argument("--json", action="store_true", help="print the headline numbers as JSON")
    add_force_option(p)
    p.set_defaults(func=_handler)
