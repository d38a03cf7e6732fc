"""The demo's short report: the trot, the IMU, the attitude and acceleration tables."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from .document import Block, Table, fmt

__all__ = ["demo_blocks"]

_CAPTIONS = {
    "attitude": "Roll and pitch: truth, EKF, gyro alone",
    "accel": "Forward acceleration: truth and the IMU with each filter",
    "speed": "Forward speed: the report's integration and the legged filter vs truth",
}


def _tables(h: Any) -> tuple[Table, Table]:
    att = Table(
        key="attitude",
        title="Roll/pitch error against truth (°, RMSE over the run)",
        columns=("estimator", "roll", "pitch"),
        rows=(
            ("attitude EKF", fmt(h.ekf_roll_rmse_deg, 2), fmt(h.ekf_pitch_rmse_deg, 2)),
            ("gyro only", fmt(h.gyro_only_roll_rmse_deg, 2), fmt(h.gyro_only_pitch_rmse_deg, 2)),
            ("legged filter (`legged_soft_mount`)", fmt(h.legged_roll_rmse_deg, 2),
             fmt(h.legged_pitch_rmse_deg, 2)),
        ),
        note="The legged filter from the gait start, at the instants its rows describe.",
    )  # fmt: skip
    raw = h.fwd_acc_unfiltered
    acc = Table(
        key="accel",
        title="Forward acceleration against truth (from the gait start)",
        columns=("filter", "correlation", "RMSE (m/s²)"),
        rows=(
            ("unfiltered", fmt(raw.corr, 3), fmt(raw.rmse, 3)),
            *((k, fmt(c, 3), fmt(h.fwd_acc_rmse_mps2[k], 3)) for k, c in h.fwd_acc_corr.items()),
        ),
        note="Truth: the IMU site's acceleration at the accelerometer's own measured lag. "
        "The simulated accelerometer is nearly noise-free next to the trot's acceleration, so "
        "the unfiltered signal is hard to beat; `trotlab reproduce --ablations` shows the "
        "filters with report-like noise.",
    )
    return att, acc


def demo_blocks(h: Any, fig_rel: Mapping[str, str], log_name: str) -> list[Block]:
    """The report's blocks from the demo's :class:`~.demo.DemoHeadline` and figure paths."""
    fell = ", and fell" if h.fell else ", without falling"
    imu = h.imu
    att, acc = _tables(h)
    b = [
        Block("h1", "trotlab demo: one cheetah_run, its estimators and its log"),
        Block(
            "p",
            f"The robot trotted {h.distance_m:.2f} m in {h.duration_s:g} s "
            f"(mean {h.mean_speed_mps:.2f} m/s{fell}), "
            f"simulated at {h.realtime_factor:.0f}× real time; seed {h.seed}.",
        ),
        Block(
            "p",
            f"Log: `{log_name}` (IMU, MoCap, truth, the controller's commands, `/estimate/ekf`, "
            "`/estimate/gyro_only`, `/estimate/legged_soft_mount`); "
            f"play it with `trotlab render {log_name} -o trot.mp4`. Full reproduction of "
            "the 2012 report: `trotlab reproduce -o DIR`.",
        ),
        Block(
            "p",
            f"IMU: the `{imu.preset}` preset (the 2012 report's setting: {imu.rate_hz:g} Hz, "
            f"gyro ±{imu.gyro_range_dps} °/s, DLPF {imu.gyro_dlpf_hz:g} Hz, every error term "
            "on). Estimates use the raw IMU series as a new user would, without a calibration "
            "file: the EKF estimates its own gyro bias, the gyro-only integration has no bias "
            "correction and starts from the accelerometer's tilt at rest, so it carries the "
            "gyro's turn-on bias.",
        ),
        Block("table", table=att),
        Block("table", table=acc),
        Block(
            "p",
            f"Speed integrated from the Kalman-filtered acceleration ends "
            f"{h.speed_error_end_mps:.2f} m/s away from the true speed (it drifts, as the "
            "report found).",
        ),
        Block(
            "p",
            "Beyond the report: the legged-inertial filter (`legged_soft_mount`) adds what the "
            "robot knows, the servo commands and the CPG phase, to the same IMU samples. Its "
            f"trunk speed is off by {h.legged_forward_rmse_mps:.3f} m/s RMS forward and "
            f"{h.legged_up_rmse_mps:.3f} m/s up, and {h.legged_speed_error_end_mps:.2f} m/s at "
            "the end: it does not drift. `docs/LEGGED.md` says what limits it.",
        ),
    ]
    b += [Block("img", cap, src=fig_rel[k]) for k, cap in _CAPTIONS.items() if k in fig_rel]
    return b
