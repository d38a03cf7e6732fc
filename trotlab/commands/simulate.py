"""``trotlab simulate``: run a registered scenario, print its summary, save its ground truth."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from estimation.errors import InputError
from estimation.outputs import atomic_file, claim_output
from estimation.serialization import to_jsonable

from ._checks import add_force_option, check_output_file
from ._options import SCENARIO_OPTIONS, as_options


def _jsonable(value: Any) -> Any:
    """JSON-ready copy: NaN/inf → None; arrays and other objects that have no JSON form (e.g.
    series some scenarios attach to their summary) are dropped."""
    return to_jsonable(value, unknown="drop")


def _write_npz(result: Any, path: Path, overwrite: bool = False) -> None:
    """Every array field of the ground truth under its own name, plus ``joint_names`` and
    ``metadata_json`` (seed, scenario, all parameters); written atomically."""
    truth = result.truth
    arrays = {name: value for name, value in vars(truth).items() if isinstance(value, np.ndarray)}
    arrays["joint_names"] = np.array(truth.joint_names)
    arrays["metadata_json"] = np.array(json.dumps(_jsonable(result.metadata())))
    # A file object, not a name: numpy would append ".npz" to "<name>.partial".
    with atomic_file(path, overwrite=overwrite) as partial, open(partial, "xb") as f:
        np.savez_compressed(f, **arrays)


# Output formats by file suffix; another format is one more entry here.
WRITERS: dict[str, Callable[[Any, Path, bool], None]] = {".npz": _write_npz}


def _write_mcap(result: Any, path: Path, overwrite: bool = False) -> None:
    """MCAP log with the default (seed_2012) IMU and, for MoCap run types, the MoCap."""
    write_mcap_output(result, path, overwrite=overwrite)


WRITERS[".mcap"] = _write_mcap


def check_output(path: Path, force: bool = False) -> None:
    """Raise :class:`InputError` now if ``path`` has no writer or cannot be written (a
    directory, a missing parent directory, an existing file without ``--force``), before a
    long simulation."""
    check_output_file(path, suffixes=tuple(WRITERS), force=force)


def write_output(result: Any, path: Path, force: bool = False) -> None:
    """Save a scenario result to ``path``; the suffix picks the writer in ``WRITERS``.

    Raises:
        InputError: unsupported suffix, unwritable path, or an existing file (or
            ``.partial``) without ``force``.
    """
    check_output(path, force)
    try:
        WRITERS[path.suffix.lower()](result, path, force)
    except OSError as exc:
        raise InputError(f"cannot write output ({exc.strerror})", where=str(path)) from None


def _imu_params(args: argparse.Namespace) -> Any:
    """IMU parameters from ``--imu``, ``--imu-config`` and ``--imu-rate``."""
    from sim.imu_params import load_imu_params, preset

    with as_options():
        params = load_imu_params(args.imu_config, args.imu) if args.imu_config else preset(args.imu)
    if args.imu_rate is not None:
        with as_options({"imu.rate_hz": "--imu-rate"}):
            params = params.replace(rate_hz=float(args.imu_rate))
    return params


def write_mcap_output(
    result: Any,
    path: Path,
    imu_params: Any = None,
    *,
    overwrite: bool = False,
    leg_sensors: Any = None,
) -> dict:
    """Simulate the sensors on ``result``, write the MCAP log, return its channel list.

    Each channel entry has ``topic``, ``type``, ``count`` and ``rate_hz`` measured from the
    stamps of the written log (for block channels: the rows' rate), read back with
    :func:`~estimation.logio.inspect_log` (bounded memory). ``overwrite`` replaces an
    existing log and removes an unfinished ``.partial`` first (else both are refused).
    """
    from estimation.logio import inspect_log
    from sim.imu_params import preset
    from sim.scenarios import StreamedResult
    from sim.sensors import simulate_sensors, simulate_streamed_sensors, write_run_log

    params = imu_params if imu_params is not None else preset("seed_2012")
    if isinstance(result, StreamedResult):
        sensors = simulate_streamed_sensors(result, params)
    else:
        sensors = simulate_sensors(result, params)
    claim_output(path, overwrite=overwrite)
    write_run_log(path, result, sensors, leg_sensors=leg_sensors)
    info = inspect_log(path)
    return {
        "channels": [
            {"topic": c.topic, "type": c.datatype, "count": c.count, "rate_hz": c.rate_hz}
            for c in info.channels.values()
        ],
        "imu_preset": params.name,
        "imu_rate_hz": params.rate_hz,
    }


def _variant(args: argparse.Namespace) -> Any:
    """The model variant of ``--variant`` and ``--mount`` (None: the scenario's default)."""
    if args.variant is None and args.mount is None:
        return None
    from sim.scenarios import get_scenario
    from sim.variant_spec import variant_preset, with_mount

    with as_options({"variant": "--variant", "mount": "--mount"}):
        base = args.variant or get_scenario(args.scenario).default_variant
        chosen = variant_preset(base)
        return chosen if args.mount is None else with_mount(chosen, args.mount)


def _leg_sensors(args: argparse.Namespace) -> Any:
    """The leg sensors of ``--encoders`` and ``--touch`` (None without either)."""
    if args.encoders is None and not args.touch:
        return None
    import math

    from sim.leg_sensors import LegSensorParams

    noise = None if args.encoders is None else math.radians(float(args.encoders))
    with as_options({"LegSensorParams.encoder_noise_rad": "--encoders"}):
        return LegSensorParams(encoder_noise_rad=noise, touch=bool(args.touch))


def _parse_sweep(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InputError(
            f"bad frequency list '{text}'", where="--sweep", fix="give e.g. 2.0,2.5,3.0"
        ) from None
    if not values or any(not (0.0 < v <= 20.0) for v in values):
        raise InputError(f"frequencies must be in (0, 20] Hz, got '{text}'", where="--sweep")
    return values


_SUMMARY_KEYS = (
    "distance_m",
    "mean_speed_mps",
    "gait_freq_hz",
    "roll_amp_deg",
    "pitch_amp_deg",
    "accel_z_peak_hz",
    "accel_x_peak_hz",
    "accel_z_2f_share",
    "accel_x_2f_share",
    "pantograph_error_max_deg",
    "fell",
)


def _sweep(args: argparse.Namespace) -> int:
    """``--sweep``: one run per gait frequency, speed vs frequency."""
    from sim.scenarios import sweep_frequency

    with as_options():
        results = sweep_frequency(
            args.scenario,
            _parse_sweep(args.sweep),
            seed=args.seed,
            duration_s=args.duration,
            config=args.config,
            variant=_variant(args),
        )
    rows = [
        {
            **{k: r.summary[k] for k in ("cpg_frequency_hz", *_SUMMARY_KEYS)},
            "realtime_factor": r.realtime_factor,
        }
        for r in results
    ]
    if args.json:
        print(json.dumps(_jsonable(rows)))
    else:
        print("freq_hz  speed_mps  roll_deg  pitch_deg  accel_z_hz  fell")
        for r in rows:
            print(
                f"{r['cpg_frequency_hz']:7.2f}  {r['mean_speed_mps']:9.3f}  "
                f"{r['roll_amp_deg']:8.2f}  {r['pitch_amp_deg']:9.2f}  "
                f"{r['accel_z_peak_hz']:10.2f}  {r['fell']}"
            )
    return 0


def _handler(args: argparse.Namespace) -> int:
    from sim.scenarios import StreamedResult, run_scenario, stream_scenario

    if args.sweep is not None:
        return _sweep(args)
    if args.output is not None:
        check_output(Path(args.output), args.force)
        if Path(args.output).suffix.lower() == ".mcap":
            _imu_params(args)  # reject a bad preset, file or rate before the simulation
    legs = _leg_sensors(args)  # a bad value stops before the simulation too
    if legs is not None and (args.output is None or Path(args.output).suffix.lower() != ".mcap"):
        raise InputError(
            "leg sensors are written to an MCAP log", "--encoders/--touch", "add -o LOG.mcap"
        )
    out = Path(args.output) if args.output is not None else None
    result: Any = None
    with as_options({**SCENARIO_OPTIONS, "variant": "--variant/--mount"}):
        options: dict[str, Any] = {
            "seed": args.seed,
            "duration_s": args.duration,
            "config": args.config,
            "variant": _variant(args),
        }
        legs = _leg_sensors(args)
        if out is not None and out.suffix.lower() == ".mcap" and legs is None:
            # A log needs no whole-run truth in memory: where the scenario can, its truth is
            # spooled to disk and streamed into the log (the same bytes, bounded memory).
            # Leg sensors are simulated from the whole truth: then the run is kept in memory.
            result = stream_scenario(args.scenario, **options)
        if result is None:
            result = run_scenario(args.scenario, **options)
    log_info: dict[str, Any] = {}
    try:
        if out is not None and out.suffix.lower() == ".mcap":
            log_info = write_mcap_output(
                result, out, _imu_params(args), overwrite=args.force, leg_sensors=legs
            )
        elif out is not None:
            write_output(result, out, args.force)
    finally:
        if isinstance(result, StreamedResult):
            result.spool.close()
    # Wall-clock figures go to the summary printed here, never into the log.
    summary = {**result.summary, "realtime_factor": result.realtime_factor, **log_info}
    if args.output is not None:
        summary["output"] = str(args.output)
    if args.json:
        print(json.dumps(_jsonable(summary)))
    else:
        keys = ("scenario", "seed", "duration_s", "model_variant", *_SUMMARY_KEYS)
        for key in (*keys, "realtime_factor"):
            if key not in summary:
                continue
            value = summary[key]
            text = f"{value:.3f}" if isinstance(value, float) else str(value)
            print(f"{key:>26}: {text}")
        if "output" in summary:
            print(f"{'output':>26}: {summary['output']}")
        for ch in summary.get("channels", []):
            print(f"{ch['topic']:>26}: {ch['count']} messages, {ch['rate_hz']:.2f} Hz")
    if summary.get("mujoco_warnings"):
        sys.stderr.write(f"trotlab: warning: MuJoCo warnings {summary['mujoco_warnings']}\n")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``trotlab simulate`` to the CLI."""
    p = subparsers.add_parser(
        "simulate",
        help="run a simulated scenario (e.g. cheetah_run) and save its ground truth",
        description="Run a registered scenario; print a summary; save ground truth with -o.",
    )
    p.add_argument("scenario", help="scenario name, e.g. cheetah_run")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--duration", type=float, default=None, help="simulated time in s")
    p.add_argument(
        "-o", "--output", default=None, help="output file: .mcap (log with sensors) or .npz"
    )
    p.add_argument(
        "--imu",
        default="seed_2012",
        help="IMU preset for .mcap output: seed_2012 (default), report_2012 (the seed chips "
        "stamped by sample index, as the report's driver logged them), better, ideal",
    )
    p.add_argument("--imu-rate", type=float, default=None, help="IMU output rate, Hz (50-1000)")
    p.add_argument(
        "--encoders",
        type=float,
        default=None,
        metavar="SIGMA_DEG",
        help="give the robot joint encoders: the true angles at 100 Hz with this white noise "
        "(degrees), 12-bit counts; logged as /legs/block, used by --filter legged",
    )
    p.add_argument(
        "--touch",
        action="store_true",
        help="give the feet touch sensors (the true contacts at 100 Hz, /legs/block)",
    )
    p.add_argument(
        "--imu-config",
        default=None,
        metavar="FILE.toml",
        help="IMU parameter overrides ([gyro], [accel], [mag] tables) on top of --imu",
    )
    add_force_option(p)
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--config", default=None, help="gait preset TOML ([cpg], [servo] tables)")
    p.add_argument(
        "--variant",
        default=None,
        metavar="NAME",
        help="robot model variant (sim.variant_spec.VARIANTS: velcro, rigid, firm_mount, "
        "mount_only, ...); default: the scenario's (cheetah_run: velcro)",
    )
    p.add_argument(
        "--mount",
        default=None,
        choices=["rigid", "velcro"],
        help="IMU board mount, replacing the variant's (rigid: what a firm mount would buy)",
    )
    p.add_argument(
        "--sweep",
        default=None,
        metavar="F1,F2,...",
        help="run once per gait frequency (Hz) and print speed vs frequency",
    )
    p.set_defaults(func=_handler)
