"""Scoring estimates: one reference construction and one set of scores for every caller.

``trotlab evaluate`` (a whole log, :func:`evaluate_log`) and ``trotlab reproduce`` (the 2012
report's tables) both build their references and scores here, so "error vs MoCap" or "vs truth"
means the same numbers in both:

- :mod:`~estimation.evaluation.reference` — truth at the sensor's lag (optionally band-limited)
  and MoCap put on the IMU clock and into the sensor frame, its acceleration from 18 Hz
  low-passed, twice differentiated positions;
- :mod:`~estimation.evaluation.attitude` — body roll/pitch/yaw errors and their scores;
- :mod:`~estimation.evaluation.accel` — the report's forward-acceleration filters and scores;
- :mod:`~estimation.evaluation.consistency` — NEES/NIS shares inside the 95 % χ² band;
- :mod:`~estimation.evaluation.log` — all of it over the estimates of one log.

Every scoring function returns a typed result with the aligned arrays it scored.
No MuJoCo, no plotting.
"""

from .accel import FILTER_NAMES, SignalScores, filter_forward_accel, forward_up, score_signals
from .attitude import (
    AttitudeEvaluation,
    AttitudeScores,
    angle_errors_deg,
    body_angles_deg,
    score_attitude,
    wrap_deg,
)
from .consistency import BandShare, Consistency, chi2_band, score_consistency, tilt_nees
from .log import (
    EstimateEvaluation,
    EvaluationOptions,
    ForwardAccelEvaluation,
    GyroRatio,
    LogEvaluation,
    ReferenceInfo,
    evaluate_log,
    evaluation_document,
    gyro_ratios,
    recorded_mounting,
)
from .reference import (
    MOCAP_LOWPASS_HZ,
    MOCAP_LOWPASS_ORDER,
    TRUTH_FIELDS,
    Reference,
    TimeAlignment,
    accel_lag_s,
    fit_mocap_rotation_rates,
    imu_lag,
    mocap_clock,
    mocap_kinematics_w,
    mocap_reference,
    truth_fields_at_mount,
    truth_reference,
)

__all__ = [
    "FILTER_NAMES",
    "MOCAP_LOWPASS_HZ",
    "MOCAP_LOWPASS_ORDER",
    "TRUTH_FIELDS",
    "AttitudeEvaluation",
    "AttitudeScores",
    "BandShare",
    "Consistency",
    "EstimateEvaluation",
    "EvaluationOptions",
    "ForwardAccelEvaluation",
    "GyroRatio",
    "LogEvaluation",
    "Reference",
    "ReferenceInfo",
    "SignalScores",
    "TimeAlignment",
    "accel_lag_s",
    "angle_errors_deg",
    "body_angles_deg",
    "chi2_band",
    "evaluate_log",
    "evaluation_document",
    "filter_forward_accel",
    "fit_mocap_rotation_rates",
    "forward_up",
    "gyro_ratios",
    "imu_lag",
    "mocap_clock",
    "mocap_kinematics_w",
    "mocap_reference",
    "recorded_mounting",
    "score_attitude",
    "score_consistency",
    "score_signals",
    "tilt_nees",
    "truth_fields_at_mount",
    "truth_reference",
    "wrap_deg",
]
