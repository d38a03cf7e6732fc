"""``trotlab reproduce``: the 2012 report's methodology on simulated runs (wiring only)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from estimation.errors import InputError
from estimation.outputs import atomic_folder

from ._checks import add_force_option, check_output_folder
from ._options import as_options
from ._seeds import seed_list
from .demo import seed_arg


def _flat(stats: Any) -> dict[str, Any]:
    """Table 6.3 as ``{filter: {metric: mean, "std": {metric: std}}}``."""
    out = {}
    for f in ("lowpass", "median", "kalman"):
        s = getattr(stats, f)
        means = {m: getattr(s, m).mean for m in ("corr", "snr_db", "rmse")}
        out[f] = {**means, "std": {m: getattr(s, m).std for m in ("corr", "snr_db", "rmse")}}
    return out


def _tables_json(summary: Any) -> dict[str, Any]:
    """The ``--json`` document: the report's tables as numbers, and the claims."""
    from trotlab.experiments.reproduce.claims import evaluate_claims

    doc = {
        "table_6_3": _flat(summary.table_6_3_mocap),
        "table_6_3_vs_truth": _flat(summary.table_6_3_truth),
        "table_6_2": summary.table_6_2,
        "orient_run": summary.orient_run,
        "table_3_1": summary.table_3_1,
        "table_6_4": summary.table_6_4_mocap,
        "table_6_4_vs_truth": summary.table_6_4_truth,
        "gyro_bias": summary.gyro_bias,
        "speed": summary.speed,
        "beyond": summary.beyond,
        "gyro_error_sources": summary.gyro_error_sources,
        "sensor": summary.sensor,
        "claims": [c.as_dict() for c in evaluate_claims(summary)],
        "meta": summary.meta,
    }
    if summary.ablations:
        doc["ablations"] = summary.ablations
    return doc


def _over_seeds(args: argparse.Namespace, seeds: list[int], out: Path) -> int:
    """``--seeds``: one reproduction per seed on Dask, claims judged over the seeds."""
    from estimation.serialization import dumps_json
    from trotlab.experiments.reproduce.over_seeds import (
        judge_over_seeds,
        over_seeds_report,
        run_seeds,
    )
    from trotlab.experiments.sweep.engine import connect

    from ._progress import LazyProgress

    with LazyProgress("reproduce", "seed", total=len(seeds)) as bar, \
            connect(args.scheduler, None) as client:  # fmt: skip
        summaries = run_seeds(client, seeds, args.quick, lambda d, t: bar.update(d, t))
    results = judge_over_seeds(summaries)
    doc = [{"key": r.key, "verdict": str(r.verdict), "share_holds": r.share_holds,
            "headline": r.headline, "mean": r.stats.mean, "ci": [r.stats.low, r.stats.high],
            "report": r.report, "per_seed": {str(k): str(v) for k, v in r.per_seed.items()}}
           for r in results]  # fmt: skip
    # Built in DIR.partial/; DIR (an older report with --force) is replaced only once complete.
    with atomic_folder(out, overwrite=args.force) as stage:
        over_seeds_report(results, seeds, args.quick, stage / "report_seeds.md")
        (stage / "claims_seeds.json").write_text(dumps_json(doc, indent=2))
    path = out / "report_seeds.md"
    print(dumps_json(doc, indent=2) if args.json else f"report: {path}")
    return 0


def _handler(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from estimation.serialization import dumps_json
    from trotlab.experiments.reproduce.config import ReproduceConfig
    from trotlab.experiments.reproduce.pipeline import run_reproduction
    from trotlab.experiments.reproduce.report import write_reproduction

    seeds = seed_list(args.seeds, "--seeds") if args.seeds is not None else None
    if args.scheduler is not None and seeds is None:
        raise InputError("--scheduler needs --seeds", "--scheduler", "add --seeds A-B")
    out = check_output_folder(args.output, force=args.force)
    if seeds is not None:
        if args.variant is not None or args.imu != "seed_2012":
            raise InputError(
                "--variant and --imu are not supported with --seeds yet",
                "--variant/--imu",
                "judge over seeds on the default robot and IMU, or run one seed with them",
            )
        return _over_seeds(args, seeds, out)
    with as_options({"variant": "--variant", "IMU preset": "--imu"}):
        cfg = ReproduceConfig.make(
            seed=args.seed,
            quick=args.quick,
            ablations=args.ablations,
            variant=args.variant,
            imu_preset=args.imu,
        )
    n_steps = 5 + cfg.n_cheetah_runs + (7 if cfg.ablations else 0)
    # Built in DIR.partial/; DIR (an older report with --force) is replaced only once complete.
    with atomic_folder(out, overwrite=args.force) as stage:
        with tqdm(total=n_steps, desc="reproduce", file=sys.stderr, unit="step",
                  leave=False) as bar:  # fmt: skip

            def tick(label: str) -> None:
                bar.set_postfix_str(label[:40])
                bar.update(1)

            rep = run_reproduction(cfg, progress=tick)
        paths = {k: out / p.relative_to(stage) for k, p in write_reproduction(rep, stage).items()}
    if args.json:
        print(dumps_json(_tables_json(rep.summary), indent=2, unknown="raise"))
    else:
        print(f"report:  {paths['report_md']}")
        print(f"html:    {paths['report_html']}")
        print(f"figures: {out / 'figures'} ({len(list((out / 'figures').glob('*.png')))} PNGs)")
        print(f"time:    {rep.summary.meta.runtime_s:.1f} s")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "reproduce",
        help="re-run the 2012 report's methodology in simulation and write a report",
        description="Calibration, orient_run and six cheetah_runs through the report's chain "
        "(its Figure 6.2); writes DIR/report.md, DIR/report.html, DIR/figures/*.png and "
        "DIR/summary.json with our numbers beside the report's.",
    )
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="output directory")
    p.add_argument("--quick", action="store_true", help="3 cheetah_runs, fewer still recordings")
    p.add_argument("--seed", type=seed_arg, default=0, help="root seed (default 0)")
    p.add_argument("--json", action="store_true", help="print the tables as JSON on stdout")
    p.add_argument("--ablations", action="store_true", help="also run the ablation table")
    p.add_argument(
        "--variant",
        default=None,
        metavar="NAME",
        help="robot model of the cheetah_runs (default: cheetah_run's, velcro; rigid = the "
        "shipped model)",
    )
    p.add_argument(
        "--imu",
        default="seed_2012",
        metavar="PRESET",
        help="IMU preset of every simulated recording (default seed_2012; report_2012 = the same "
        "chips stamped as the report's driver logged them, 1.5 %% slow)",
    )
    p.add_argument(
        "--seeds",
        default=None,
        metavar="A-B",
        help="judge the claims over these seeds (one reproduction each, on Dask)",
    )
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="with --seeds: the Dask scheduler (default: a local cluster)")  # fmt: skip
    add_force_option(p)
    p.set_defaults(func=_handler)
