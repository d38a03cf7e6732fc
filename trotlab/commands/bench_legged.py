"""``trotlab bench legged [--json]``: samples/s of the legged-inertial EKF vs our attitude EKF.

Data: a seeded ``cheetah_run`` (seed_2012 IMU at 50 Hz, the controller's commands replayed,
leg inputs from the commands and the CPG phase as ``trotlab estimate --filter legged`` builds
them), tiled to ``--samples``. Both filters run on the same IMU samples in one process:
batch (``run`` on the arrays) and streaming (one ``update`` call per sample, from Python).
JIT compilation is excluded (each filter runs once on a short slice first); each figure is
the best of ``--repeats`` timings, the two filters timed alternately (A, B, A, B, ...).
Targets (issue 11): batch ≥ 0.2 × the attitude EKF's, streaming ≥ 20 000 samples/s.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable

import numpy as np

from ._checks import check_number

_TARGETS = {"batch_ratio_vs_attitude_ekf": 0.2, "legged_streaming_samples_per_s": 20_000.0}


def _best_pair(
    fa: Callable[[], object], fb: Callable[[], object], repeats: int
) -> tuple[float, float]:
    """Best wall time of each of two functions, timed alternately (A, B, A, B, …) so that a
    load change on the shared machine touches both figures of a ratio alike."""
    best_a = best_b = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fa()
        t1 = time.perf_counter()
        fb()
        t2 = time.perf_counter()
        best_a = min(best_a, t1 - t0)
        best_b = min(best_b, t2 - t1)
    return best_a, best_b


def _data(n: int, seed: int, duration_s: float) -> dict[str, np.ndarray]:
    """IMU samples and leg inputs of one simulated trot, tiled to ``n`` rows."""
    from estimation.estimators.base import prepare_imu
    from estimation.estimators.legged import LeggedEstimator
    from estimation.legged.inputs import leg_inputs_from_commands
    from sim.control_replay import control_series
    from sim.scenarios import run_scenario
    from sim.sensors import simulate_sensors

    res = run_scenario("cheetah_run", seed=seed, duration_s=duration_s)
    control = control_series(res)
    assert control is not None  # cheetah_run is a trot scenario
    imu = prepare_imu(simulate_sensors(res, mocap=False).imu.imu)
    est = LeggedEstimator(control)
    legs = leg_inputs_from_commands(
        imu.t_s, control.t_s, control.command_rad, control.phase_rad, control.amplitude,
        est.description, profile=est.profile,
    )  # fmt: skip
    reps = int(np.ceil(n / len(imu)))
    cols = {
        "gyro": imu.gyro_rad_s,
        "accel": imu.accel_mps2,
        "dt": imu.dt_s,
        "joints": legs.joints_rad,
        "trust": legs.trust,
    }
    return {
        k: np.ascontiguousarray(np.tile(v, (reps,) + (1,) * (v.ndim - 1))[:n])
        for k, v in cols.items()
    }


def _measure(d: dict[str, np.ndarray], n_stream: int, repeats: int) -> dict[str, float]:
    from estimation.ekf_attitude import AttitudeEkf, AttitudeEkfParams
    from estimation.legged.filter import LeggedEkf

    g, a, dt, j, w = d["gyro"], d["accel"], d["dt"], d["joints"], d["trust"]
    n = len(dt)
    att_params = AttitudeEkfParams.rm_g146(50.0)
    t0 = time.perf_counter()
    LeggedEkf().run(g[:100], a[:100], dt[:100], j[:100], w[:100])
    first_legged = time.perf_counter() - t0
    AttitudeEkf(att_params).run(g[:100], a[:100], dt[:100])
    warm = LeggedEkf()
    for k in range(10):
        warm.update(g[k], a[k], dt[k], j[k], w[k])
    t_lb, t_ab = _best_pair(
        lambda: LeggedEkf().run(g, a, dt, j, w),
        lambda: AttitudeEkf(att_params).run(g, a, dt),
        repeats,
    )

    def stream_legged() -> None:
        f = LeggedEkf()
        for k in range(n_stream):
            f.update(g[k], a[k], dt[k], j[k], w[k])

    def stream_attitude() -> None:
        f = AttitudeEkf(att_params)
        for k in range(n_stream):
            f.update(g[k], a[k], dt[k])

    t_ls, t_as = _best_pair(stream_legged, stream_attitude, repeats)
    return {
        "legged_batch_samples_per_s": n / t_lb,
        "legged_streaming_samples_per_s": n_stream / t_ls,
        "attitude_ekf_batch_samples_per_s": n / t_ab,
        "attitude_ekf_streaming_samples_per_s": n_stream / t_as,
        "batch_ratio_vs_attitude_ekf": t_ab / t_lb,
        "streaming_ratio_vs_attitude_ekf": t_as / t_ls,
        "first_call_s": first_legged,
    }


def _handler(args: argparse.Namespace) -> int:
    check_number(args.samples, "--samples", low=1000, high=10_000_000)
    check_number(args.stream_samples, "--stream-samples", low=100, high=10_000_000)
    check_number(args.repeats, "--repeats", low=1, high=100)
    d = _data(args.samples, seed=0, duration_s=20.0)
    n_stream = min(args.samples, args.stream_samples)
    result: dict[str, object] = {
        "data": "cheetah_run seed 0, 20 s, seed_2012 IMU at 50 Hz, commanded angles, tiled",
        "samples_batch": args.samples,
        "samples_streaming": n_stream,
        **_measure(d, n_stream, args.repeats),
        "targets": dict(_TARGETS),
        "note": "JIT compile time excluded (first_call_s is the warm-up: compile or numba "
        "cache load); best of repeats, legged and attitude EKF timed alternately, one process",
    }
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for k, v in result.items():
            print(f"{k}: {v}")
    return 0


def register_bench(bench_subparsers: argparse._SubParsersAction) -> None:
    """Add ``trotlab bench legged``."""
    p = bench_subparsers.add_parser(
        "legged", help="legged-inertial EKF samples/s vs the attitude EKF"
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--samples", type=int, default=100_000, help="batch samples (default 100000)")
    p.add_argument(
        "--stream-samples", type=int, default=20_000, help="streaming samples (default 20000)"
    )
    p.add_argument("--repeats", type=int, default=5, help="timings per figure, best kept")
    p.set_defaults(func=_handler)
