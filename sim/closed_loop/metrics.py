"""Scores of a closed-loop run, from its ground truth.

- speed tracking: the trunk's forward speed (along its horizontal heading,
  :func:`.truth_feedback.trunk_speeds`) averaged over a centred sliding window of
  :data:`SPEED_WINDOW_S` (a speed hold holds the mean speed over strides, not within one:
  two to three gait cycles at 2–3 Hz) against the target profile; RMSE over the scored
  window;
- trunk tilt: the angle between the trunk's z axis and the world vertical, RMS over the
  scored window (on a slope a trunk following the ground tilts by the slope angle);
- fall: the trunk's centre lower than :data:`FALL_HEIGHT_M` above the ground under it, or
  tilted beyond :data:`FALL_TILT_RAD`; speed and tilt are scored up to the fall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from estimation.conventions import quat_rotate, quat_to_euler
from estimation.types import TruthSeries

from ..variant_spec import Terrain
from .controllers import SpeedProfile
from .terrain import ground_height_m
from .truth_feedback import trunk_speeds

__all__ = ["SPEED_WINDOW_S", "FALL_HEIGHT_M", "SETTLE_S", "FALL_TILT_RAD", "RunScores", "score_run"]

SPEED_WINDOW_S = 1.0  # Averaging window of the scored speed, s.
SETTLE_S = 0.8  # Time after a target step left out of the speed score (two cycles), s.
FALL_HEIGHT_M = 0.05  # Trunk centre above the local ground below which the robot fell (m).
FALL_TILT_RAD = math.radians(60.0)  # Trunk tilt beyond which it fell (rad).


@dataclass(frozen=True)
class RunScores:
    """The scores of one run (see the module docstring).

    Attributes:
        speed_tracking_rmse_mps: RMSE of the cycle-averaged forward speed, m/s.
        trunk_tilt_rms_deg: RMS trunk tilt from the vertical, degrees.
        roll_rms_deg, pitch_rms_deg: RMS of roll and pitch (ZYX Euler), degrees.
        max_tilt_deg: largest tilt in the scored window, degrees.
        mean_speed_mps: mean forward speed over the scored window, m/s.
        fell: the robot fell.
        fall_time_s: when (NaN if it did not), s.
        distance_m: world-x travel of the whole run, m.
        scored_from_s: start of the scored window, s.
    """

    speed_tracking_rmse_mps: float
    trunk_tilt_rms_deg: float
    roll_rms_deg: float
    pitch_rms_deg: float
    max_tilt_deg: float
    mean_speed_mps: float
    fell: bool
    fall_time_s: float
    distance_m: float
    scored_from_s: float


def tilt_rad(q_wb: NDArray[np.float64]) -> NDArray[np.float64]:
    """(N,) angle between the trunk z axis and the world vertical, rad."""
    z_w = quat_rotate(q_wb, np.array([0.0, 0.0, 1.0]))
    return np.arccos(np.clip(z_w[:, 2], -1.0, 1.0))


def window_average(
    x: NDArray[np.float64], dt_s: float, window_s: float = SPEED_WINDOW_S
) -> NDArray[np.float64]:
    """Centred moving average of ``x`` over ``window_s`` (edges: nearest value)."""
    n = max(1, int(round(window_s / dt_s)))
    return ndimage.uniform_filter1d(x, size=n, mode="nearest")


def score_run(
    truth: TruthSeries, profile: SpeedProfile, terrain: Terrain, scored_from_s: float
) -> RunScores:
    """Scores of one run's truth against its target profile, on its terrain."""
    t = truth.t_s
    dt = float(np.median(np.diff(t)))
    tilt = tilt_rad(truth.q_wb)
    height = truth.p_wb_m[:, 2] - ground_height_m(terrain, truth.p_wb_m[:, 0], truth.p_wb_m[:, 1])
    down = (height < FALL_HEIGHT_M) | (tilt > FALL_TILT_RAD)
    fell = bool(np.any(down))
    fall_time = float(t[int(np.argmax(down))]) if fell else float("nan")
    keep = (t >= scored_from_s) & ((t < fall_time) if fell else True)
    if np.count_nonzero(keep) < 2:
        keep = t < (fall_time if fell else np.inf)
        keep[: min(2, len(t))] = True
    fwd, _ = trunk_speeds(truth.q_wb, truth.v_w_mps)
    fwd_avg = window_average(fwd, dt)
    track = keep.copy()
    for t_step in profile.times_s[1:]:
        track &= ~((t >= t_step) & (t < t_step + SETTLE_S))
    if np.count_nonzero(track) < 2:
        track = keep
    err = fwd_avg[track] - profile.over(t[track])
    euler = quat_to_euler(truth.q_wb[keep], "zyx")
    pitch, roll = euler[:, 1], euler[:, 2]
    return RunScores(
        speed_tracking_rmse_mps=float(np.sqrt(np.mean(err**2))),
        trunk_tilt_rms_deg=math.degrees(float(np.sqrt(np.mean(tilt[keep] ** 2)))),
        roll_rms_deg=math.degrees(float(np.sqrt(np.mean(roll**2)))),
        pitch_rms_deg=math.degrees(float(np.sqrt(np.mean(pitch**2)))),
        max_tilt_deg=math.degrees(float(np.max(tilt[keep]))),
        mean_speed_mps=float(np.mean(fwd[keep])),
        fell=fell,
        fall_time_s=fall_time,
        distance_m=float(truth.p_wb_m[-1, 0] - truth.p_wb_m[0, 0]),
        scored_from_s=float(scored_from_s),
    )
