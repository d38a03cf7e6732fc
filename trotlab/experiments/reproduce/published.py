"""Numbers published in the 2012 report, with where they stand in it.

Source: the BioRob semester project report on IMU-based state estimation for Cheetah-cub
(EPFL, 2012), kept in ``shared/seed/000_30eda74b8ebfdd22.txt``. Only numbers are taken; the
report's figures are lost, so only its tables and numbers quoted in its text are available.
"""

from __future__ import annotations

from typing import Final

# Table 3.1 — remaining accelerometer bias per axis, m/s², mean ± std over the 18 static
# measurements, after no method / method A (six-position) / B (least squares) / C (ellipsoid).
TABLE_3_1: Final[dict[str, dict[str, tuple[float, float]]]] = {
    "none": {"x": (-0.086, 0.113), "y": (-0.427, 0.178), "z": (0.359, 0.187)},
    "A": {"x": (0.0001, 0.111), "y": (0.020, 0.171), "z": (0.021, 0.189)},
    "B": {"x": (0.077, 0.110), "y": (-0.009, 0.169), "z": (0.129, 0.188)},
    "C": {"x": (-0.053, 0.106), "y": (-0.018, 0.172), "z": (0.198, 0.189)},
}

# Table 6.2 — drift slope (°/s) of a least-squares line through roll ("x") and pitch ("y")
# on three cheetah_runs, for three processing chains.
TABLE_6_2: Final[dict[str, dict[str, tuple[float, float]]]] = {
    "cheetah_run1": {
        "kalman_bias_corrected": (-0.2416, -1.0176),
        "bias_corrected_only": (-0.8584, -1.4912),
        "no_correction": (-2.117, -2.5302),
    },
    "cheetah_run2": {
        "kalman_bias_corrected": (0.2802, -0.0563),
        "bias_corrected_only": (0.1834, -0.4348),
        "no_correction": (-1.1194, -1.3648),
    },
    "cheetah_run3": {
        "kalman_bias_corrected": (-0.252, -0.8612),
        "bias_corrected_only": (-0.969, -2.0452),
        "no_correction": (-2.1727, -3.2272),
    },
}

# Section 6.3.1 — orient_run, attitude EKF against MoCap: overall RMSE (°) of roll, pitch,
# yaw; instantaneous error peaks (°) of roll and pitch; gyro-only RMSE (°) of roll and pitch.
ORIENT_RUN: Final[dict[str, dict[str, float]]] = {
    "ekf_rmse_deg": {"roll": 1.77, "pitch": 2.27, "yaw": 5.62},
    "ekf_peak_deg": {"roll": 11.6, "pitch": 15.3},
    "gyro_only_rmse_deg": {"roll": 6.4, "pitch": 7.5},
}

# Table 6.3 — forward (Y axis) acceleration against MoCap over all cheetah_runs, mean ± std.
# RMSE in m/s². Best values (bold in the report) are all in the Kalman column.
TABLE_6_3: Final[dict[str, dict[str, tuple[float, float]]]] = {
    "lowpass": {"corr": (0.28, 0.06), "snr_db": (-1.21, 0.4), "rmse": (2.93, 0.2)},
    "median": {"corr": (0.514, 0.04), "snr_db": (0.71, 0.4), "rmse": (2.35, 0.2)},
    "kalman": {"corr": (0.5909, 0.04), "snr_db": (1.5, 0.5), "rmse": (2.13, 0.02)},
}

# Table 6.4 — unfiltered IMU acceleration against MoCap, forward Y vs upward Z axis.
TABLE_6_4: Final[dict[str, dict[str, float]]] = {
    "y": {"corr": 0.44, "snr_db": -1.41, "rmse": 3.08},
    "z": {"corr": -0.24, "snr_db": -3.29, "rmse": 9.35},
}

# Other numbers quoted in the text.
ACCEL_INITIAL_BIAS_TEXT_MPS2: Final = 0.04  # "initial biases do not exceed ±0.04" (§3.2).
GYRO_STILL_RECORDINGS: Final = 11  # Still recordings for the gyro bias, ~20 s each (§3.2).
GYRO_BIAS_SPREAD_DEG_S: Final = {"2000": 0.6, "500": 0.12}  # Section 3.2 / 6.4.
GAIT_FREQ_HZ: Final = 2.5  # Trot frequency of every cheetah_run (section 6.1).
CHEETAH_RUN_S: Final = 6.0  # Duration of each cheetah_run, s (Table 6.1).
MOCAP_RATE_HZ: Final = 250.0  # MoCap frame rate (section 6.1).
MOCAP_PRECISION_M: Final = 0.001  # MoCap precision "about 1 mm" (section 6.1).
MOCAP_MEAN_SPEED_MPS: Final = 0.4  # Mean forward speed from MoCap (section 6.3.2).
CORIOLIS_ESTIMATE_MPS2: Final = 3.2  # 2 · 4.0 rad/s · 0.4 m/s (section 6.4).
KALMAN_VS_GYRO_FACTOR: Final = 4.0  # Gyro-only RMSE "4 times greater" than the EKF's (Fig. 6.5).
ATTITUDE_AMPLITUDE_DEG: Final = {"roll": 3.0, "pitch": 5.0}  # IMU and MoCap "about" (§6.3.1).
PITCH_RATE_PEAK_RAD_S: Final = 4.0  # "pitch angle has speed peaks at up to 4.0 rad/s" (§6.4).
