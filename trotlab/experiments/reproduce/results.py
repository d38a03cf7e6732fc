"""Typed results of each reproduction step (numbers only; figure arrays travel separately).

Units are in the field names (``_deg``, ``_deg_s``, ``_ms``, ``_mps``, ``_mps2``); an
acceleration score without a unit (``rmse``) is in m/s². The JSON summary is these objects
through :func:`estimation.serialization.to_jsonable` (tuples such as :class:`MeanStd` become
lists, dataclasses objects).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from estimation.evaluation import SignalScores

__all__ = [
    "AblationMetrics",
    "AblationRow",
    "AttitudeVsTruth",
    "AxisBias",
    "AxisScores",
    "CalibrationInfo",
    "CheetahResult",
    "DriftSlopes",
    "FilterResponse",
    "FilterScores",
    "GainPhase",
    "GyroBiasResult",
    "GyroErrorRow",
    "MeanStd",
    "MountResult",
    "MountSignature",
    "OrientAlignment",
    "OrientResult",
    "PresetScores",
    "QTuning",
    "ReferenceCheck",
    "RollPitch",
    "RollPitchYaw",
    "RunSpeed",
    "SensorAssumptions",
    "ShiftedScores",
    "SignalScores",
    "Slope",
    "TouchdownPeaks",
    "Xyz",
]


class MeanStd(NamedTuple):
    """Mean and sample standard deviation over runs (std 0 for one run, NaN for none)."""

    mean: float
    std: float

    @classmethod
    def of(cls, values: Iterable[float]) -> MeanStd:
        """Of the finite values only."""
        a = np.asarray([v for v in values if math.isfinite(v)], dtype=np.float64)
        if a.size == 0:
            return cls(float("nan"), float("nan"))
        return cls(float(a.mean()), float(a.std(ddof=1)) if a.size > 1 else 0.0)


class Slope(NamedTuple):
    """Least-squares drift slope of roll and pitch, °/s (Table 6.2)."""

    roll: float
    pitch: float


class GainPhase(NamedTuple):
    """Amplitude ratio and phase (degrees, negative = lag) of a filter at one frequency."""

    gain: float
    phase_deg: float


@dataclass(frozen=True)
class RollPitch:
    roll: float
    pitch: float


@dataclass(frozen=True)
class RollPitchYaw:
    roll: float
    pitch: float
    yaw: float


@dataclass(frozen=True)
class Xyz:
    x: float
    y: float
    z: float


# ----------------------------------------------------------------------------- calibration


@dataclass(frozen=True)
class AxisBias:
    """Remaining accelerometer bias per axis over the static readings, m/s² (Table 3.1)."""

    x: MeanStd
    y: MeanStd
    z: MeanStd


@dataclass(frozen=True)
class CalibrationInfo:
    """Diagnostics of the accelerometer calibration step.

    Attributes:
        mounting_error_deg: the chip's true mounting rotation (simulation only), degrees.
        n_static_readings: six_position readings used by methods A and B (and scored).
        coverage_c: sphere coverage of the calib_run used by method C.
        coverage_warning: whether the fit warned about that coverage.
    """

    mounting_error_deg: float
    n_static_readings: int
    coverage_c: float
    coverage_warning: bool


@dataclass(frozen=True)
class GyroBiasResult:
    """Gyro bias from still recordings (report §3.2).

    Attributes:
        spread_deg_s: max − min of the per-recording bias over all axes, °/s.
        n_recordings: number of still recordings.
        range_dps: gyro full scale, °/s.
        residual_deg_s: |estimated − true| bias on the cheetah_runs, worst axis, mean over
            runs, °/s (simulation only; NaN until the runs are analysed).
    """

    spread_deg_s: float
    n_recordings: int
    range_dps: float
    residual_deg_s: float = float("nan")


# ----------------------------------------------------------------------------- orient_run


@dataclass(frozen=True)
class OrientAlignment:
    """How well the MoCap alignment recovered the simulated one."""

    rotation_error_deg: float
    time_offset_error_ms: float


@dataclass(frozen=True)
class OrientResult:
    """orient_run accuracy (§4.2, §6.3.1): EKF and gyro-only RMSE/peaks vs MoCap and truth.

    ``gyro_only``: static gyro-bias estimate subtracted; ``gyro_only_raw``: not. Yaw RMSE
    with its initial offset removed (no magnetometer).
    """

    ekf_rmse_deg: RollPitchYaw
    gyro_only_rmse_deg: RollPitch
    gyro_only_raw_rmse_deg: RollPitch
    ekf_peak_deg: RollPitch
    gyro_only_peak_deg: RollPitch
    ekf_rmse_truth_deg: RollPitchYaw
    gyro_only_rmse_truth_deg: RollPitch
    gyro_only_raw_rmse_truth_deg: RollPitch
    residual_gyro_bias_deg_s: Xyz | None
    duration_s: float
    alignment: OrientAlignment


@dataclass(frozen=True)
class PresetScores:
    """orient_run EKF RMSE of one alternative EKF tuning, vs MoCap and vs truth."""

    ekf_rmse_deg: RollPitchYaw
    ekf_rmse_truth_deg: RollPitchYaw


@dataclass(frozen=True)
class GyroErrorRow:
    """Gyro-only RMSE vs truth of roll and pitch, and max(|roll|, |pitch|) at the end, °."""

    roll: float
    pitch: float
    end: float


# ----------------------------------------------------------------------------- cheetah_run


@dataclass(frozen=True)
class DriftSlopes:
    """Table 6.2 row of one run: the three processing chains."""

    kalman_bias_corrected: Slope
    bias_corrected_only: Slope
    no_correction: Slope


@dataclass(frozen=True)
class FilterScores:
    """Table 6.3 scores of the three filters on one run (or their means)."""

    lowpass: SignalScores
    median: SignalScores
    kalman: SignalScores


@dataclass(frozen=True)
class AxisScores:
    """Table 6.4: unfiltered forward (sensor Y) and up (sensor Z) acceleration scores."""

    y: SignalScores
    z: SignalScores


@dataclass(frozen=True)
class FilterResponse:
    """Gain and phase of the raw signal and each filter at the trot's 2 × gait frequency."""

    unfiltered: GainPhase
    lowpass: GainPhase
    median: GainPhase
    kalman: GainPhase


@dataclass(frozen=True)
class ReferenceCheck:
    """The MoCap reference against the truth, and the truth's own content (one run).

    Attributes:
        mocap_vs_truth_rmse_y, mocap_vs_truth_rmse_z: MoCap acceleration vs true, m/s².
        truth_fwd_power_above_6hz: share of the true forward variance above 6 Hz.
        truth_fwd_rms: RMS of the true forward acceleration (mean removed), m/s².
        coriolis_rms_mps2: RMS of the report's ``2 Ω × v`` term, m/s².
    """

    mocap_vs_truth_rmse_y: float
    mocap_vs_truth_rmse_z: float
    truth_fwd_power_above_6hz: float
    truth_fwd_rms: float
    coriolis_rms_mps2: float


@dataclass(frozen=True)
class RunSpeed:
    """Speed by integration of the Kalman-filtered forward acceleration (Figure 6.9)."""

    end_error_mps: float
    error_slope_mps_per_s: float
    mocap_mean_speed_mps: float
    truth_mean_speed_mps: float
    end_error_truth_mps: float
    end_error_unfiltered_truth_mps: float


@dataclass(frozen=True)
class AttitudeVsTruth:
    """The EKF chain and bias-corrected gyro integration against truth on one run.

    ``gyro_only_*``: integration from the true start attitude, RMS over roll and pitch and
    the larger of the two at the end.
    """

    roll_rmse_deg: float
    pitch_rmse_deg: float
    drift_pitch_deg_s: float
    gyro_only_rmse_deg: float
    gyro_only_end_deg: float


@dataclass(frozen=True)
class QTuning:
    """Pitch RMSE of one EKF gyro-noise setting (Figure 6.4's comparison)."""

    q: float
    rmse_mocap_deg: float
    rmse_truth_deg: float


@dataclass(frozen=True)
class CheetahResult:
    """Numbers of one cheetah_run (see :func:`~.cheetah.analyse_cheetah_run`).

    ``time_offset_error_ms``: MoCap time-offset error against the simulated offset plus the
    IMU lag; ``stand_bias_deg_s``: gyro bias left after the static correction, worst axis;
    ``y_corr_truth_no_delay``: unfiltered forward correlation with truth without the
    accelerometer-lag step; ``accel_repeats``: readings equal to the previous one;
    ``vs_mocap_shifted``: the scores against MoCap with the alignment shifted (one per shift).
    """

    name: str
    slopes: DriftSlopes
    vs_mocap: FilterScores
    vs_truth: FilterScores
    axes_mocap: AxisScores
    axes_truth: AxisScores
    speed: RunSpeed
    attitude_truth: AttitudeVsTruth
    response: FilterResponse
    reference: ReferenceCheck
    time_offset_error_ms: float
    stand_bias_deg_s: float
    imu_delay_ms: float
    y_corr_truth_no_delay: float
    accel_delay_ms: float
    accel_repeats: int
    q_tuning: Mapping[str, QTuning] = field(default_factory=dict)
    vs_mocap_shifted: tuple[ShiftedScores, ...] = ()


@dataclass(frozen=True)
class ShiftedScores:
    """Forward-acceleration scores against a MoCap reference with a timing error (one run, or
    the mean over runs): the fitted IMU–MoCap offset plus ``shift_ms`` (positive: the MoCap
    reference is taken that much later), as a hand alignment might leave it (report §6.2), or
    an IMU time base ``clock_error_percent`` off (the IMU's clock taken as exact 50 Hz while it
    runs that much slow: the MoCap clock stretched by ``1 + ε`` about the run's middle, so
    the error grows from 0 there to ``ε·T/2`` at the ends)."""

    shift_ms: float
    raw: SignalScores
    filters: FilterScores
    clock_error_percent: float = 0.0


# ----------------------------------------------------------------------------- the mount


class TouchdownPeaks(NamedTuple):
    """Peak dynamic acceleration within 30 ms after each touchdown of the steady gait, g."""

    median: float
    p95: float
    max: float
    n: int


@dataclass(frozen=True)
class MountSignature:
    """What the IMU board sees against the trunk under it, on one model (cheetah_run1).

    Attributes:
        variant: model variant name.
        board_touchdown_g, trunk_touchdown_g: touchdown peaks at the board and the trunk, g.
        board_fwd_power_above_nyquist: share of the board's forward specific-force variance
            above half the IMU output rate (physics rate, steady gait).
        board_minus_trunk_fwd_rms_mps2: RMS of the board's forward specific force minus the
            trunk's, m/s² (0 on a rigid mount).
        roll_amp_deg, pitch_amp_deg: the trunk's ± oscillation, °.
        imu_roll_amp_deg, imu_pitch_amp_deg: the board's, °.
        pitch_rate_p99_rad_s, imu_pitch_rate_p99_rad_s: 99th percentile of |pitch rate|,
            trunk and board, rad/s.
    """

    variant: str
    board_touchdown_g: TouchdownPeaks
    trunk_touchdown_g: TouchdownPeaks
    board_fwd_power_above_nyquist: float
    board_minus_trunk_fwd_rms_mps2: float
    roll_amp_deg: float
    pitch_amp_deg: float
    imu_roll_amp_deg: float
    imu_pitch_amp_deg: float
    pitch_rate_p99_rad_s: float
    imu_pitch_rate_p99_rad_s: float


@dataclass(frozen=True)
class MountResult:
    """The mount signature on the reproduction's model and on the rigid one, same recording."""

    default: MountSignature
    rigid: MountSignature


# ----------------------------------------------------------------------------- ablations


@dataclass(frozen=True)
class AblationMetrics:
    """The ablation table's metrics, all against truth (see :mod:`.ablations`)."""

    roll_rmse_deg: float
    pitch_rmse_deg: float
    drift_pitch_deg_s: float
    kalman_slope_deg_s: float
    gyro_only_rmse_deg: float
    gyro_only_end_deg: float
    unfiltered_corr: float
    lowpass_corr: float
    median_corr: float
    kalman_corr: float
    kalman_rmse: float
    z_rmse: float
    speed_drift_mps: float


@dataclass(frozen=True)
class AblationRow:
    """One ablation row: mean and std (over its runs) of every metric."""

    name: str
    description: str
    mean: AblationMetrics
    std: AblationMetrics


# ----------------------------------------------------------------------------- the sensor


@dataclass(frozen=True)
class SensorAssumptions:
    """The simulated IMU's settings and error magnitudes, in report units.

    Rates in Hz, ranges in °/s and g, accelerometer biases m/s², gyro biases and spreads °/s,
    noise densities m/s²/√Hz and °/s/√Hz, misalignment σ rad, times ms; ``enabled`` lists the
    error terms switched on.
    """

    rate_hz: float
    gyro_range_dps: int
    gyro_dlpf_hz: float
    gyro_internal_rate_hz: float
    accel_range_g: int
    accel_lowpass_hz: float
    accel_bias_mps2: tuple[float, ...]
    accel_noise_mps2_rthz: float
    accel_scale_error: tuple[float, ...]
    accel_misalignment_std_rad: float
    gyro_bias_deg_s: tuple[float, ...]
    gyro_bias_spread_deg_s: float
    gyro_bias_tau_s: float
    gyro_noise_deg_s_rthz: float
    gyro_scale_error: tuple[float, ...]
    gyro_misalignment_std_rad: float
    mounting_error_deg: float
    jitter_std_ms: float
    drop_probability: float
    latency_ms: float
    enabled: tuple[str, ...]
