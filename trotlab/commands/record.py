"""``trotlab record``: record the RM-G146 (real i2c-dev bus, or the register-level fake) to MCAP.

Only wiring: configuration from :mod:`hardware.config`, bus from :mod:`hardware.bus` or
:mod:`hardware.fake`, loop from :mod:`hardware.recorder`; with ``--fake`` the physics comes from a
simulated run (:mod:`sim.scenarios` + :mod:`sim.imu`) so the log carries known truth, and
``--faults KIND@START[+DURATION],…`` (:mod:`hardware.fake.faults`) makes the fake misbehave on
schedule.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from typing import Any

import numpy as np

from estimation.chips import mpu3050
from estimation.conventions import quat_to_euler
from estimation.errors import InputError
from estimation.outputs import claim_output
from estimation.serialization import to_jsonable

from ._checks import add_force_option, check_output_file

_FAKE_DEFAULT_DURATION_S = 10.0
_FAKE_STARTUP_MARGIN_S = 2.0  # simulated time covering the reader's start-up waits
_FAKE_SOURCE_RATE_HZ = 1000.0  # rate of the simulated physics the fake chips sample (Hz)


def register(subparsers: Any) -> None:
    """Add ``trotlab record``."""
    p = subparsers.add_parser(
        "record",
        help="record the RM-G146 IMU (or its fake) to an MCAP log",
        description="Record the RM-G146 over i2c-dev (or the register fake with --fake) to MCAP.",
    )
    p.add_argument(
        "--config", default="default", help="TOML file or preset name (default, seed_2012)"
    )
    p.add_argument("-o", "--output", required=True, help="output .mcap file")
    p.add_argument(
        "--duration", type=float, default=None, help="seconds to record (default: until Ctrl-C)"
    )
    p.add_argument("--live", action="store_true", help="run the streaming attitude EKF in the loop")
    p.add_argument("--fake", action="store_true", help="use the fake bus driven by a simulated run")
    p.add_argument(
        "--fast", action="store_true", help="with --fake: simulated clock, as fast as possible"
    )
    p.add_argument(
        "--scenario", default="cheetah_run", help="with --fake: scenario for the physics"
    )
    p.add_argument(
        "--imu-preset", default="better", help="with --fake: sim IMU error preset (chip errors)"
    )
    p.add_argument("--seed", type=int, default=0, help="with --fake: seed of the simulated run")
    p.add_argument(
        "--faults",
        default=None,
        metavar="SPEC",
        help="with --fake: faults on schedule, KIND@START[+DURATION],... in seconds of the log, "
        "e.g. gyro_stuck@2.0+1.0,brownout_gyro@5.0; kinds: " + ", ".join(_fault_kinds()),
    )
    p.add_argument(
        "--rt-priority",
        type=int,
        default=0,
        help="SCHED_FIFO priority 1-99 for the loop on the robot (needs CAP_SYS_NICE); 0 = off",
    )
    p.add_argument(
        "--control-port",
        type=int,
        default=None,
        metavar="PORT",
        help="also log the servo frames the controller sends as UDP datagrams to 127.0.0.1:PORT "
        "(/control/block, for --filter legged; format in docs/ON_THE_ROBOT.md)",
    )
    p.add_argument("--json", action="store_true", help="print the recording statistics as JSON")
    p.add_argument("--quiet", action="store_true", help="no status line on stderr")
    add_force_option(p)
    p.set_defaults(func=run)


def _fault_kinds() -> tuple[str, ...]:
    from hardware.fake.faults import FAULT_KINDS

    return tuple(FAULT_KINDS)


def _parse_faults(args: argparse.Namespace) -> Any:
    """The ``--faults`` schedule's records (``()`` without the option)."""
    if args.faults is None:
        return ()
    if not args.fake:
        raise InputError("--faults needs --fake", "--faults", "add --fake or drop --faults")
    from hardware.fake.faults import parse_faults

    try:
        return parse_faults(args.faults)
    except InputError as exc:
        raise InputError(exc.what, "--faults", exc.fix) from None


def _check_args(args: argparse.Namespace) -> None:
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise InputError(
            f"duration {args.duration} s", "--duration", "give a positive number of seconds"
        )
    if args.fast and not args.fake:
        raise InputError("--fast needs --fake", "--fast", "add --fake or drop --fast")
    if args.control_port is not None:
        if not 0 <= args.control_port <= 65535:
            raise InputError(
                f"port {args.control_port}", "--control-port", "use a UDP port 0..65535"
            )
        if args.fast:
            raise InputError(
                "the controller's frames carry the host's clock, --fast runs a simulated one",
                "--control-port",
                "drop --fast to record the controller in real time",
            )
    if not 0 <= args.rt_priority <= 99:
        raise InputError(f"priority {args.rt_priority}", "--rt-priority", "use 1..99, or 0 for off")
    if args.seed < 0:
        raise InputError(f"seed {args.seed}", "--seed", "use a non-negative integer")
    _parse_faults(args)  # a bad --faults (or one without --fake) stops before any work
    # An older log (or an unfinished .partial) is replaced only with --force; checked before
    # the bus opens.
    check_output_file(args.output, suffixes=(".mcap",), where="-o", force=args.force)
    if args.fake:
        from sim.imu_params import PRESETS

        if args.imu_preset not in PRESETS:
            raise InputError(
                f"unknown IMU preset {args.imu_preset!r}",
                "--imu-preset",
                f"use one of {', '.join(sorted(PRESETS))}",
            )


def _fake_physics(
    cfg: Any, args: argparse.Namespace, duration_s: float
) -> tuple[Any, Any, dict[str, Any]]:
    """Simulated run → physics source for the fake chips, plus truth and the parameters used."""
    from hardware.fake import ArrayPhysicsSource
    from sim.imu import simulate_imu
    from sim.imu_params import preset as imu_preset
    from sim.scenarios import run_scenario

    run = run_scenario(args.scenario, seed=args.seed, duration_s=duration_s)
    base = imu_preset(args.imu_preset)
    # The model runs at _FAKE_SOURCE_RATE_HZ and each fake chip keeps one of those samples per
    # output period, so white noise drawn as N·√1000 per sample would reach the log with a
    # density √(1000 / f_odr) too high. Scale it so the kept samples have σ = N·√f_odr, what
    # sim.imu gives a chip at that rate (the bias processes do not depend on the grid).
    gyro_scale = math.sqrt(
        min(float(cfg.gyro.rate_hz), _FAKE_SOURCE_RATE_HZ) / _FAKE_SOURCE_RATE_HZ
    )
    accel_scale = math.sqrt(
        min(float(cfg.accel.rate_hz), _FAKE_SOURCE_RATE_HZ) / _FAKE_SOURCE_RATE_HZ
    )
    params = base.replace(
        rate_hz=_FAKE_SOURCE_RATE_HZ,
        gyro__noise_density_rad_s_rthz=base.gyro.noise_density_rad_s_rthz * gyro_scale,
        accel__noise_density_mps2_rthz=base.accel.noise_density_mps2_rthz * accel_scale,
        jitter_std_s=0.0,
        drop_probability=0.0,
        latency_s=0.0,
        time_offset_s=0.0,
        accel__range_g=int(cfg.accel.range_g),
        accel__odr_hz=float(cfg.accel.rate_hz),
        gyro__range_dps=int(cfg.gyro.range_dps),
        gyro__odr_hz=float(cfg.gyro.rate_hz),
        gyro__dlpf_cfg=mpu3050.dlpf_cfg_of_bandwidth(cfg.gyro.dlpf_hz),
        mag__range_gauss=float(cfg.mag.range_gauss),
        mag__odr_hz=float(cfg.mag.rate_hz),
    )
    # The fake chips quantise, saturate and sample themselves, and the real loop makes the
    # jitter, drops and latency: only the sensor errors come from the model.
    params = params.without(
        "quantisation", "saturation", "jitter", "drops", "time_offset", "latency"
    )
    rng = np.random.default_rng(np.random.SeedSequence(args.seed).spawn(2)[1])
    sim = simulate_imu(run.truth, params, rng)
    imu = sim.imu
    mag = imu.mag_T if imu.mag_T is not None else np.zeros_like(imu.accel_mps2)
    temp = imu.temp_C if imu.temp_C is not None else np.full(len(imu), 25.0)
    ok = np.all(np.isfinite(imu.gyro_rad_s), axis=1) & np.all(np.isfinite(imu.accel_mps2), axis=1)
    source = ArrayPhysicsSource(
        imu.t_s[ok], imu.accel_mps2[ok], imu.gyro_rad_s[ok], mag[ok], temp[ok]
    )
    meta = {"scenario": run.metadata(), "imu_params": params.to_dict(), "seed": args.seed}
    return source, run.truth, meta


def _status_printer(quiet: bool) -> Any:
    if quiet:
        return None

    def show(reading: Any, estimate: Any) -> None:
        text = f"\rsample {reading.counter:7d}  gyro {np.degrees(reading.gyro_rad_s).round(1)} °/s"
        if estimate is not None:
            yaw, pitch, roll = np.degrees(quat_to_euler(estimate.q_ws))
            text += f"  roll {roll:6.1f}°  pitch {pitch:6.1f}°"
        if reading.flags:
            text += "  " + ",".join(reading.flag_list)
        sys.stderr.write(text[:150].ljust(150))
        sys.stderr.flush()

    return show


def _fake_bus(
    cfg: Any, args: argparse.Namespace, duration_s: float, metadata: dict[str, Any]
) -> tuple[Any, Any, Any, int, Any, Any]:
    """The fake bus driven by a simulated run, with the ``--faults`` schedule installed:
    ``(bus, clock_ns, sleep, t0_ns, truth, reader_clock_ns)`` (the reader's clock carries the
    stamp faults; the loop keeps the true one)."""
    from hardware.fake import ManualClock, make_fake_rmg146
    from hardware.fake.faults import FaultSchedule

    faults = _parse_faults(args)
    source, truth, fake_meta = _fake_physics(cfg, args, duration_s + _FAKE_STARTUP_MARGIN_S)
    metadata["fake"] = fake_meta
    if args.fast:
        manual = ManualClock()
        bus = make_fake_rmg146(source, manual, sleep=manual.sleep)
        clock_ns, sleep, t0_ns = manual.monotonic_ns, manual.sleep, 0
    else:
        t0_ns = time.monotonic_ns()

        def fake_clock() -> float:
            return (time.monotonic_ns() - t0_ns) * 1e-9

        bus = make_fake_rmg146(source, fake_clock, sleep=time.sleep)
        clock_ns, sleep = time.monotonic_ns, time.sleep
    reader_clock_ns = clock_ns
    if faults:
        schedule = FaultSchedule(faults, t0_ns=t0_ns)
        bus.faults = schedule
        reader_clock_ns = schedule.stamps(clock_ns)
        fake_meta["faults"] = [f.to_dict() for f in faults]
    return bus, clock_ns, sleep, t0_ns, truth, reader_clock_ns


def _print_summary(args: argparse.Namespace, stats: Any) -> None:
    if args.json:
        print(json.dumps(to_jsonable({"output": str(args.output), **stats.to_dict()}), indent=2))
        return
    print(
        f"wrote {stats.n_samples} samples to {args.output}: "
        f"{stats.achieved_rate_hz:.2f} Hz achieved (nominal {stats.rate_hz:g}), "
        f"{stats.drops} drops, period std {stats.period_std_s * 1e6:.0f} µs, "
        f"lateness p99 {stats.lateness_p99_s * 1e6:.0f} µs; stopped by {stats.stopped_by}"
    )
    faults = {k: v["errors"] for k, v in stats.faults.items() if v["errors"]}
    if faults:
        print(f"I2C errors (retried or flagged): {faults}")


def _realtime(args: argparse.Namespace, metadata: dict[str, Any]) -> None:
    """SCHED_FIFO for the loop if asked for; a refusal is a warning, not an error."""
    from hardware.recorder import request_realtime

    if not args.rt_priority:
        return
    refused = request_realtime(args.rt_priority)
    metadata["rt_priority"] = args.rt_priority if refused is None else 0
    if refused is not None:
        sys.stderr.write(f"trotlab: warning: SCHED_FIFO refused ({refused}); normal scheduling\n")


def _control_link(args: argparse.Namespace) -> Any:
    """The controller link of ``--control-port`` (servo order of the robot description), or
    None; bound before any device opens, so a port in use stops the command first."""
    if args.control_port is None:
        return None
    from estimation.legged.description import load_robot_description
    from hardware.control_link import ControlReceiver

    desc = load_robot_description()
    return ControlReceiver(tuple(desc.servo_order), len(desc.leg_names), port=args.control_port)


def run(args: argparse.Namespace) -> int:
    """Handler of ``trotlab record``."""
    from hardware.config import load_config

    _check_args(args)
    cfg = load_config(args.config)
    control = _control_link(args)
    try:
        return _record(args, cfg, control)
    finally:
        if control is not None:
            control.close()


def _record(args: argparse.Namespace, cfg: Any, control: Any) -> int:
    """The recording itself (``control``: the controller link, or None)."""
    from hardware.log_sink import LogSink
    from hardware.reader import Rmg146Reader
    from hardware.recorder import Recorder, install_stop_signals

    metadata: dict[str, Any] = {
        "source": "fake" if args.fake else "rm-g146",
        "config": cfg.to_dict(),
    }
    if control is not None:
        host, port = control.address
        metadata["control_link"] = {
            "udp": f"{host}:{port}",
            "servo_names": list(control.servo_names),
        }
    truth = None
    duration = args.duration
    estimator = None
    if args.live:
        from estimation.estimators.base import EstimatorConfig
        from estimation.estimators.registry import get_spec

        spec = get_spec("ekf")
        estimator = spec.create(EstimatorConfig(rate_hz=cfg.rate_hz))
        # Compile the filter (numba) before the clock starts, so no sample is late for it.
        estimator.update(np.zeros(3), np.array([0.0, 0.0, 9.80665]), 1.0 / cfg.rate_hz)
        estimator.reset()
        metadata["live_estimator"] = {"name": spec.name, "params": estimator.params_dict()}
    if args.fake:
        duration = _FAKE_DEFAULT_DURATION_S if duration is None else duration
        bus, clock_ns, sleep, t0_ns, truth, reader_clock_ns = _fake_bus(
            cfg, args, duration, metadata
        )
    else:
        from hardware.bus import open_bus

        bus = open_bus(cfg.bus)
        clock_ns, sleep = time.monotonic_ns, time.sleep
        t0_ns = time.monotonic_ns()
        reader_clock_ns = clock_ns
    reader = Rmg146Reader(bus, cfg, clock_ns=reader_clock_ns, sleep=sleep)
    reader.start()
    metadata["chips"] = reader.chip_info
    metadata["t0_monotonic_ns"] = t0_ns
    metadata["t0_utc"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    _realtime(args, metadata)
    claim_output(args.output, overwrite=args.force)
    sink = LogSink(
        args.output, cfg, metadata, t0_ns=t0_ns, truth=truth, reader=reader, control=control
    )
    recorder = Recorder(
        reader,
        sink,
        cfg.rate_hz,
        duration_s=duration,
        estimator=estimator,
        clock_ns=clock_ns,
        sleep=sleep,
        on_status=_status_printer(args.quiet or args.json),
        control=control,
    )
    with install_stop_signals(recorder):
        stats = recorder.run()
    reader.close()
    if not (args.quiet or args.json):
        sys.stderr.write("\n")
    _print_summary(args, stats)
    return 0
