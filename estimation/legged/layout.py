"""Flag bits, the error-state layout and the kernel's flat state and output vectors.

The numba kernel (:mod:`.kernel`) works on flat float arrays; these constants name their slots
(the kernel pins them: numba's disk cache tracks only the kernel's own file).
:class:`~estimation.legged.results.LeggedEstimate` and
:class:`~estimation.legged.results.LeggedResults` are the typed views of an output row.
"""

from __future__ import annotations

N_LEGS = 4  # The filter is written for four legs.
N_BUF = 4  # Samples kept for interpolation: three sample periods of history.
LEG_ROW = 1 + 2 * N_LEGS + N_LEGS  # One buffered leg sample: stamp, 8 joint angles, 4 trusts.
N_DRIFT = 8  # Stance samples the drift test covers (its baseline has one bin per sample).

# Error state δx (N_ERR): the mounting comes last, so that while it is frozen the first
# N_GAIT states are the whole active filter.
E_TH = 0  # δθ, world frame (3), rad
E_V = 3  # δv of the IMU site, world (3), m/s
E_BG = 6  # δb_g, sensor frame (3), rad/s
E_BA = 9  # δb_a, sensor frame (3), m/s²
E_DG = 12  # ε_g: gyro sample age minus its estimate, s
E_DA = 13  # ε_a: accelerometer sample age minus its estimate, s
E_MU = 14  # δμ: IMU mounting tilt about the sensor's x and y axes (2), rad
N_ERR = 16
N_GAIT = 14  # active error states while the mounting is frozen

# Bits of the per-sample ``flags`` output.
FLAG_SKIPPED = 1  # No filter step: non-finite gyro (a dropped read) or invalid dt.
FLAG_ACC_MISSING = 2  # Accelerometer non-finite, saturated or stale: predicted without it.
FLAG_GAP_RESET = 4  # Step longer than dt_max_s: no integration, covariances reset.
FLAG_GYRO_SATURATED = 8  # Gyro at its range: clipped, extra process noise.
FLAG_INITIALISED = 16  # Levelled from the accelerometer on this sample.
FLAG_NOT_INITIALISED = 32  # No valid accelerometer sample yet: no estimate (NaN output).
FLAG_FLAT_GROUND = 64  # At least one flat-ground foot-height difference was fused.
FLAG_GYRO_STALE = 128  # The gyro sample repeats the previous one (the chip had no new one).

# Nominal state vector ``s``.
S_Q = 0  # q_ws (4)
S_V = 4  # v_w of the IMU site (3), m/s
S_P = 7  # p_w of the IMU site (3), m
S_BG = 10  # gyro bias, sensor frame (3), rad/s
S_BA = 13  # accelerometer bias, sensor frame (3), m/s²
S_QSB = 16  # q_sb: trunk → sensor, nominal mounting corrected by the estimate (4)
S_DG = 20  # gyro sample age estimate d_g, s
S_DA = 21  # accelerometer sample age estimate d_a, s
S_ACC = 22  # world acceleration of the last step (3), m/s²
S_FPREV = 25  # raw specific force of the last step (3), m/s²
S_WMID = 28  # raw gyro at the last step's interval midpoint (3), rad/s
S_WB = 31  # bias-corrected trunk rate at the last step's time (3), rad/s
S_INIT = 34  # 1 once levelled
S_T = 35  # stamp of the newest sample, s (the sum of the dt given; 0 at the first)
S_TAU = 36  # time the state describes (the last step's), on the stamps' clock, s
S_MU_FROZEN = 37  # 1 while the mounting's cross-covariances are zero
S_GLAST = 38  # last finite raw gyro (3), for the stale check
S_ALAST = 41  # last finite raw accelerometer (3), for the stale check
S_GN = 44  # number of gyro samples in the buffer
S_GB = 45  # gyro buffer, newest first: N_BUF × (stamp, ω_x, ω_y, ω_z)
S_LN = S_GB + 4 * N_BUF  # number of leg samples in the buffer
S_LB = S_LN + 1  # leg buffer, newest first: N_BUF × LEG_ROW
S_PREV_OK = S_LB + N_BUF * LEG_ROW  # per leg: 1 if u at the last step is valid (4)
S_PREV_U = S_PREV_OK + N_LEGS  # per leg: u = R_wb (p_foot − r_imu) at the last step (4 × 3)
S_PREV_R = S_PREV_U + 3 * N_LEGS  # R_ws at the last step, row major (9)
S_PREV_F = S_PREV_R + 9  # per leg: foot orientation in the world at the last step (4 × 9)
# Stance-drift test (kernel ``_drift_test``): per leg the stance sample index k and the
# displacement D accumulated over the stance (trunk x, y); per leg and stance sample the
# baseline of D over past strides, its per-axis variance and the count of strides it has seen.
S_DR_K = S_PREV_F + 9 * N_LEGS  # per leg: stance sample index (4)
S_DR_D = S_DR_K + N_LEGS  # per leg: displacement over the stance, trunk x and y (4 × 2), m
S_DR_B = S_DR_D + 2 * N_LEGS  # baseline of D: leg × stance sample × 2, m
S_DR_V = S_DR_B + 2 * N_LEGS * N_DRIFT  # variance about the baseline: leg × sample × 2, m²
S_DR_N = S_DR_V + 2 * N_LEGS * N_DRIFT  # strides seen: leg × sample
S_LEN = S_DR_N + N_LEGS * N_DRIFT

# Output row.
O_Q = 0  # q_ws (4)
O_QB = 4  # q_wb (4)
O_V = 8  # trunk-origin velocity, world (3)
O_P = 11  # trunk-origin position, world (3)
O_VI = 14  # IMU-site velocity, world (3)
O_BG = 17  # gyro bias (3)
O_BA = 20  # accelerometer bias (3)
O_QBS = 23  # estimated mounting q_bs (4)
O_DG = 27  # gyro sample age estimate, s
O_DA = 28  # accelerometer sample age estimate = stamp − the time the row describes, s
O_PD = 29  # covariance diagonal (N_ERR)
O_PV = O_PD + N_ERR  # velocity covariance block, row major (9)
O_NIS = O_PV + 9  # per-leg NIS (4), NaN when the leg was not tried
O_USED = O_NIS + N_LEGS  # bit mask of legs fused
O_REJ = O_USED + 1  # bit mask of legs rejected by the χ² gate or the stance-drift test
O_FLAGS = O_REJ + 1
O_DRIFT = O_FLAGS + 1  # per-leg stance-drift statistic (4), NaN when not tested
O_LEN = O_DRIFT + N_LEGS
