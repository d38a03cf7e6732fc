"""``trotlab demo``: one trot, the estimators, a log and a short report — the README's main job.

Steps (each reported to ``progress``):

1. simulate a ``cheetah_run`` (MuJoCo, CPG trot at 2.5 Hz, :mod:`sim.scenarios`);
2. put the report's RM-G146 (``seed_2012`` preset) and the 250 Hz MoCap on it
   (:func:`sim.sensors.simulate_sensors`);
3. run the estimators on the raw IMU series as a new user would (no calibration file): the
   attitude EKF, gyro-only integration, gravity compensation, the locomotion-model Kalman
   filter with its low-pass and median baselines, and speed by integration (the report's
   chain); then, beyond the report, the legged-inertial filter (``legged_soft_mount``: the
   IMU plus the controller's commands and CPG phase, tuned for the robot's Velcro-mounted
   IMU); score them against the simulator's truth (:mod:`estimation.evaluation`);
4. write one MCAP log with IMU, MoCap, truth, the controller's commands and the estimates
   (``/estimate/ekf``, ``/estimate/gyro_only``, ``/estimate/legged_soft_mount``), which
   ``trotlab render`` turns into a video and ``trotlab evaluate`` scores;
5. draw three figures and write ``report.md`` / ``report.html`` with the headline numbers.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from estimation.ekf_attitude import AttitudeEkfParams
from estimation.errors import InputError
from estimation.estimators.legged import LeggedEstimator
from estimation.evaluation import (
    MOCAP_LOWPASS_HZ,
    SignalScores,
    accel_lag_s,
    body_angles_deg,
    filter_forward_accel,
    forward_up,
    score_attitude,
    truth_reference,
)
from estimation.evaluation.speed import forward_up_speed
from estimation.kf_locomotion import mean_peak_amplitude
from estimation.legged.params import LeggedEkfParams
from estimation.legged.results import LeggedResults
from estimation.logio import LogWriter
from estimation.signal import fill_gaps
from sim.control_replay import control_series
from sim.scenarios import run_scenario
from sim.sensors import run_metadata, simulate_sensors

from . import figures
from .chain import (
    gravity_free_accel,
    gyro_integrate,
    initial_tilt,
    run_ekf,
    speed_by_integration,
    stand_reading,
    truth_lag_s,
)
from .demo_report import demo_blocks
from .document import write_report
from .legged_scores import row_instants, score_legged

__all__ = ["DEMO_STEPS", "DemoHeadline", "DemoResult", "run_demo"]

FloatArray = NDArray[np.float64]
DEMO_STEPS = ("simulate cheetah_run", "IMU and MoCap", "estimators", "MCAP log", "report")
_FILTER_LABELS = {"lowpass": "low-pass", "median": "median", "kalman": "Kalman"}


@dataclass(frozen=True)
class ImuSetting:
    """The simulated IMU's preset and chip settings."""

    preset: str
    rate_hz: float
    gyro_range_dps: int
    gyro_dlpf_hz: float


@dataclass(frozen=True)
class DemoHeadline:
    """The numbers the demo prints (all against the simulator's truth).

    Attributes:
        seed, duration_s: the run.
        distance_m, mean_speed_mps, fell, realtime_factor: the trot (sim summary).
        ekf_roll_rmse_deg ... gyro_only_pitch_rmse_deg: body roll/pitch RMSE over the run.
        fwd_acc_corr, fwd_acc_rmse_mps2: per filter (``low-pass``, ``median``, ``Kalman``),
            forward acceleration from the gait start.
        fwd_acc_unfiltered: the unfiltered signal's scores.
        imu: the IMU setting.
        speed_error_end_mps: |integrated − true| forward speed at the end.
        legged_forward_rmse_mps, legged_up_rmse_mps: the legged filter's forward and up speed
            RMSE against the trunk, from the gait start.
        legged_speed_error_end_mps: |its forward speed − the true one| at the end.
        legged_roll_rmse_deg, legged_pitch_rmse_deg: its trunk roll/pitch RMSE, from the gait
            start.
        wall_time_s: wall-clock time of the whole demo.
    """

    seed: int
    duration_s: float
    distance_m: float
    mean_speed_mps: float
    fell: bool
    realtime_factor: float
    ekf_roll_rmse_deg: float
    ekf_pitch_rmse_deg: float
    gyro_only_roll_rmse_deg: float
    gyro_only_pitch_rmse_deg: float
    fwd_acc_corr: Mapping[str, float]
    fwd_acc_rmse_mps2: Mapping[str, float]
    fwd_acc_unfiltered: SignalScores
    imu: ImuSetting
    speed_error_end_mps: float
    legged_forward_rmse_mps: float
    legged_up_rmse_mps: float
    legged_speed_error_end_mps: float
    legged_roll_rmse_deg: float
    legged_pitch_rmse_deg: float
    wall_time_s: float


@dataclass(frozen=True)
class DemoResult:
    """Where the demo wrote its files and what it measured."""

    out_dir: Path
    log_path: Path
    report_md: Path
    report_html: Path
    figures: dict[str, Path]
    headline: DemoHeadline


@dataclass(frozen=True)
class _Estimates:
    """The estimators' outputs at the IMU times and the truth they are scored against."""

    t: FloatArray
    q_ekf: FloatArray
    q_gyro: FloatArray
    q_true: FloatArray
    fwd: FloatArray  # gravity-free forward acceleration (EKF attitude)
    filtered: dict[str, FloatArray]  # by display label
    acc_true_fwd: FloatArray  # at the accelerometer's lag
    v_true_fwd: FloatArray
    v_int: FloatArray
    seg: NDArray[np.bool_]
    legged: LeggedResults
    legged_t: FloatArray  # the instants the legged rows describe
    stand_s: float


LEGGED_NAME = "legged_soft_mount"  # the demo robot's IMU is on the Velcro pad


def _output_dir(out_dir: str | Path, duration_s: float) -> Path:
    if not (
        isinstance(duration_s, int | float) and math.isfinite(duration_s) and duration_s >= 2.0
    ):
        raise InputError(f"demo duration must be ≥ 2 s, got {duration_s!r}", "run_demo")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError("output path exists and is not a directory", where=str(out))
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the output folder ({exc.strerror})", str(out)) from None
    return out


def _legged(result: Any, imu: Any) -> tuple[LeggedResults, FloatArray]:
    """The legged filter on the IMU and the replayed controller; its rows' instants."""
    control = control_series(result)
    assert control is not None  # cheetah_run is a trot
    est = LeggedEstimator(control, LeggedEkfParams.soft_mount(), name=LEGGED_NAME)
    out = est.run_results(imu)
    return out, row_instants(out, imu.t_s)


def _estimate(result: Any, imu: Any, ekf: AttitudeEkfParams) -> _Estimates:
    """EKF, gyro-only, gravity compensation, filters and speed on the raw IMU series; the
    legged filter."""
    t = imu.t_s
    gyro, acc = fill_gaps(imu.gyro_rad_s), fill_gaps(imu.accel_mps2)
    stand_s, gait_hz = float(result.preset.cpg.stand_s), float(result.preset.cpg.frequency_hz)
    acc0 = stand_reading(t, acc, stand_s)
    q_ekf = run_ekf(ekf, t, gyro, acc, acc0)
    q_gyro = gyro_integrate(t, gyro, initial_tilt(acc0[None, :]))
    truth = truth_reference(
        result.truth, t, delay_s=truth_lag_s(t, gyro, result.truth), band_hz=MOCAP_LOWPASS_HZ
    )
    fwd = forward_up(gravity_free_accel(q_ekf, acc))[0]
    seg = t >= stand_s
    amp = mean_peak_amplitude(fwd[seg], float(imu.rate_hz), 2.0 * gait_hz)
    filtered = filter_forward_accel(t, fwd, gait_hz, amplitude_mps2=amp)
    # Accelerations are scored at the accelerometer's own lag (its 50 Hz output is held).
    acc_true = truth_reference(result.truth, t, delay_s=accel_lag_s(t, acc, result.truth),
                               band_hz=MOCAP_LOWPASS_HZ)  # fmt: skip
    k0 = int(np.argmax(seg))
    v_int = np.full(len(t), np.nan)
    v_int[k0:] = speed_by_integration(t[k0:], filtered["kalman"][k0:], 0.0)
    legged, legged_t = _legged(result, imu)
    return _Estimates(
        t=t,
        q_ekf=q_ekf,
        q_gyro=q_gyro,
        q_true=truth.q_ws,
        fwd=fwd,
        filtered={_FILTER_LABELS[k]: v for k, v in filtered.items()},
        acc_true_fwd=forward_up(acc_true.accel_s_mps2)[0],
        v_true_fwd=forward_up(truth.v_s_mps)[0],
        v_int=v_int,
        seg=seg,
        legged=legged,
        legged_t=legged_t,
        stand_s=stand_s,
    )


def _legged_scores(result: Any, e: _Estimates) -> dict[str, float]:
    """The legged filter against the trunk's truth at its own instants, from the gait start."""
    sc = score_legged(e.legged, e.legged_t, result.truth, e.stand_s)
    return {
        "legged_forward_rmse_mps": sc.forward_speed_rmse_mps,
        "legged_up_rmse_mps": sc.up_speed_rmse_mps,
        "legged_speed_error_end_mps": sc.end_error_mps,
        "legged_roll_rmse_deg": sc.roll_rmse_deg,
        "legged_pitch_rmse_deg": sc.pitch_rmse_deg,
    }


def _headline(result: Any, sensors: Any, e: _Estimates, seed: int, duration_s: float,
              t_wall: float) -> DemoHeadline:  # fmt: skip
    ekf = score_attitude(e.t, e.q_ekf, e.q_true).scores
    gyr = score_attitude(e.t, e.q_gyro, e.q_true).scores
    scores = {k: SignalScores.of(v[e.seg], e.acc_true_fwd[e.seg]) for k, v in e.filtered.items()}
    summary, p = result.summary, sensors.imu_params
    return DemoHeadline(
        seed=seed,
        duration_s=float(duration_s),
        distance_m=float(summary.get("distance_m", float("nan"))),
        mean_speed_mps=float(summary.get("mean_speed_mps", float("nan"))),
        fell=bool(summary.get("fell", False)),
        realtime_factor=float(result.realtime_factor),
        ekf_roll_rmse_deg=ekf.roll_rmse_deg,
        ekf_pitch_rmse_deg=ekf.pitch_rmse_deg,
        gyro_only_roll_rmse_deg=gyr.roll_rmse_deg,
        gyro_only_pitch_rmse_deg=gyr.pitch_rmse_deg,
        fwd_acc_corr={k: v.corr for k, v in scores.items()},
        fwd_acc_rmse_mps2={k: v.rmse for k, v in scores.items()},
        fwd_acc_unfiltered=SignalScores.of(e.fwd[e.seg], e.acc_true_fwd[e.seg]),
        imu=ImuSetting(p.name, float(p.rate_hz), int(p.gyro.range_dps), float(p.gyro.dlpf_hz)),
        speed_error_end_mps=float(abs(e.v_int[-1] - e.v_true_fwd[-1])),
        **_legged_scores(result, e),
        wall_time_s=time.perf_counter() - t_wall,
    )


def _figures(fig_dir: Path, e: _Estimates, truth: Any) -> dict[str, Path]:
    true_fwd = (truth.t_s, forward_up_speed(truth.v_w_mps, truth.q_wb)[0])
    legged_fwd = (e.legged_t, forward_up_speed(e.legged.v_w_mps, e.legged.q_wb)[0])
    angles = {
        "truth": body_angles_deg(e.q_true)[:, :2],
        "EKF": body_angles_deg(e.q_ekf)[:, :2],
        "gyro only": body_angles_deg(e.q_gyro)[:, :2],
    }
    return {
        "attitude": figures.plot_attitude(fig_dir / "attitude.png", e.t, angles,
                                          "Trunk roll and pitch: truth, EKF, gyro alone", "truth"),
        "accel": figures.plot_accel_filters(fig_dir / "forward_accel.png", e.t, e.acc_true_fwd,
                                            {"unfiltered": e.fwd, **e.filtered}, ref_label="truth"),
        "speed": figures.plot_speed_beyond(fig_dir / "speed.png", e.t, e.v_int, true_fwd,
                                           {LEGGED_NAME: legged_fwd}),
    }  # fmt: skip


def _write_log(
    path: Path, result: Any, sensors: Any, e: _Estimates, ekf: AttitudeEkfParams
) -> Path:
    meta = run_metadata(result, sensors)  # as `trotlab simulate` writes it: true mounting too
    meta["estimators"] = {"ekf": ekf.to_dict(), "gyro_only": {"bias_rad_s": [0.0, 0.0, 0.0]}}
    # As `trotlab estimate` records it: the rows describe their own instants, so `evaluate`
    # takes the reference there (not at the gyro's lag).
    meta["estimates"] = {
        LEGGED_NAME: {"params": LeggedEkfParams.soft_mount().to_dict(), "own_instants": True}
    }
    control = control_series(result)
    with LogWriter(path, metadata=meta) as w:
        w.write_imu_series(sensors.imu.imu, sensors.imu.raw)
        if sensors.mocap is not None:
            w.write_mocap_series(sensors.mocap.mocap)
        w.write_truth_series(result.truth)
        if control is not None:
            w.write_control_series(control)
        w.write_estimate_series("ekf", e.t, e.q_ekf)
        w.write_estimate_series("gyro_only", e.t, e.q_gyro)
        w.write_estimate_series(
            LEGGED_NAME, e.legged_t, e.legged.q_ws, p_w_m=e.legged.p_w_m, v_w_mps=e.legged.v_w_mps
        )
    return path


def run_demo(
    out_dir: str | Path,
    *,
    seed: int = 0,
    duration_s: float = 10.0,
    progress: Callable[[str], None] | None = None,
) -> DemoResult:
    """Simulate, estimate, log and report one trot.

    Args:
        out_dir: folder for ``trot.mcap``, ``report.md``, ``report.html`` and ``figures/``.
        seed: scenario seed (the IMU and MoCap draw from ``[seed, 1]`` and ``[seed, 2]``).
        duration_s: simulated time, s (at least 2).
        progress: called with each step's label before it runs.

    Raises:
        InputError: a duration under 2 s, or an output folder that cannot be written.
    """
    tick = progress or (lambda _label: None)
    out = _output_dir(out_dir, duration_s)
    t_wall = time.perf_counter()
    tick(DEMO_STEPS[0])
    result = run_scenario("cheetah_run", seed=seed, duration_s=float(duration_s))
    tick(DEMO_STEPS[1])
    sensors = simulate_sensors(result)
    tick(DEMO_STEPS[2])
    ekf = AttitudeEkfParams()
    est = _estimate(result, sensors.imu.imu, ekf)
    tick(DEMO_STEPS[3])
    log_path = _write_log(out / "trot.mcap", result, sensors, est, ekf)
    tick(DEMO_STEPS[4])
    figs = _figures(out / "figures", est, result.truth)
    headline = _headline(result, sensors, est, seed, duration_s, t_wall)
    rel = {k: str(p.relative_to(out)) for k, p in figs.items()}
    md, page = write_report(out, demo_blocks(headline, rel, log_path.name), "trotlab demo")
    return DemoResult(out, log_path, md, page, figs, headline)
