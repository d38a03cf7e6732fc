"""The numba kernel of the legged-inertial EKF: one IMU sample, split by concern.

:func:`_step` does one sample (equations in :mod:`estimation.legged.filter`):

1. buffering — the sample's leg data and its gyro reading (unless stale) go into short
   histories (:func:`_push_legs`, :func:`_push_gyro`); the stamps' clock advances by ``dt``;
2. levelling on the first valid accelerometer sample (:func:`_level`, :func:`_init_cov`);
3. the step to the accelerometer sample's time ``τ = t − d̂_a``: the gyro interpolated at
   the interval's midpoint (:func:`_gyro_at`), strapdown and covariance propagation with the
   sample-age columns (:func:`_predict`, :func:`_f_rows`, :func:`_f_cols`), or a gap reset;
4. the legs at ``τ`` (:func:`_legs_at`, :func:`_foot_vectors`), the standing feet's velocity
   updates with the χ² gate (:func:`_fuse_legs`, :func:`_leg_update`) and the flat-ground
   foot heights (:func:`_fuse_flat_ground`, :func:`_tilt_update`);
5. injection of the error state (:func:`_inject`), conditioning (:func:`_condition`) and the
   output row (:func:`_write_out`).

Everything is ``inline="always"`` into :func:`run_kernel`, the one compiled entry point the
streaming and the batch API both call, so a streaming loop equals a batch run bit for bit.
It is compiled without numba's reference counting (``_nrt=False``): with it, every array view
and every array argument of an inlined function costs an atomic increment and decrement, 37 %
of the kernel's time on the bench data (perf). The kernel therefore allocates nothing; its
work space comes from the caller (``work`` (N_WORK,), ``ok`` (N_LEGS,) bool).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from ..conventions import GRAVITY_MPS2
from ..ekf_attitude import quat as _quat_module
from ..ekf_attitude.quat import quat_mul_exp
from ..numba_cache import require_sources
from . import kinematics as _kinematics_module
from .kinematics import N_LEG_PARAMS, leg_fk
from .layout import (
    E_BA,
    E_BG,
    E_DA,
    E_DG,
    E_MU,
    FLAG_ACC_MISSING,
    FLAG_FLAT_GROUND,
    FLAG_GAP_RESET,
    FLAG_GYRO_SATURATED,
    FLAG_GYRO_STALE,
    FLAG_INITIALISED,
    FLAG_NOT_INITIALISED,
    FLAG_SKIPPED,
    LEG_ROW,
    N_BUF,
    N_DRIFT,
    N_ERR,
    N_GAIT,
    N_LEGS,
    O_BA,
    O_BG,
    O_DA,
    O_DG,
    O_DRIFT,
    O_FLAGS,
    O_LEN,
    O_NIS,
    O_P,
    O_PD,
    O_PV,
    O_Q,
    O_QB,
    O_QBS,
    O_REJ,
    O_USED,
    O_V,
    O_VI,
    S_ACC,
    S_ALAST,
    S_BA,
    S_BG,
    S_DA,
    S_DG,
    S_DR_B,
    S_DR_D,
    S_DR_K,
    S_DR_N,
    S_DR_V,
    S_FPREV,
    S_GB,
    S_GLAST,
    S_GN,
    S_INIT,
    S_LB,
    S_LEN,
    S_LN,
    S_MU_FROZEN,
    S_P,
    S_PREV_F,
    S_PREV_OK,
    S_PREV_R,
    S_PREV_U,
    S_Q,
    S_QSB,
    S_T,
    S_TAU,
    S_V,
    S_WB,
    S_WMID,
)
from .params import PARAM_INDEX

__all__ = ["G_LEN", "G_QSB", "G_RIMU", "N_WORK", "init_cov", "run_kernel"]

_G = GRAVITY_MPS2
_MU = E_MU

_P_SG = PARAM_INDEX["gyro_noise_rad_s_sqrt_hz"]
_P_SCALE = PARAM_INDEX["gyro_scale_sigma"]
_P_BGRW = PARAM_INDEX["gyro_bias_rw_rad_s_sqrt_s"]
_P_BG0 = PARAM_INDEX["gyro_bias_init_rad_s"]
_P_SA = PARAM_INDEX["accel_noise_mps2_sqrt_hz"]
_P_BARW = PARAM_INDEX["accel_bias_rw_mps2_sqrt_s"]
_P_BA0 = PARAM_INDEX["accel_bias_init_mps2"]
_P_BA0Z = PARAM_INDEX["accel_bias_init_z_mps2"]
_P_TILT0 = PARAM_INDEX["tilt_init_rad"]
_P_YAW0 = PARAM_INDEX["yaw_init_rad"]
_P_V0 = PARAM_INDEX["vel_init_mps"]
_P_MU0 = PARAM_INDEX["mounting_init_rad"]
_P_MUMIN = PARAM_INDEX["mounting_min_legs"]
_P_SQ = PARAM_INDEX["joint_noise_rad"]
_P_SQH = PARAM_INDEX["hip_rate_noise_rad_s"]
_P_SQK = PARAM_INDEX["knee_rate_noise_rad_s"]
_P_SLIP = PARAM_INDEX["foot_slip_mps"]
_P_SLIPZ = PARAM_INDEX["foot_slip_z_mps"]
_P_ROLL = PARAM_INDEX["foot_rolling"]
_P_FLAT = PARAM_INDEX["flat_ground_m"]
_P_FLATS = PARAM_INDEX["flat_ground_standing_m"]
_P_WMIN = PARAM_INDEX["trust_min"]
_P_GATE = PARAM_INDEX["gate_nis"]
_P_DRGATE = PARAM_INDEX["drift_gate"]
_P_DRFLOOR = PARAM_INDEX["drift_floor_m"]
_P_DRMEM = PARAM_INDEX["drift_memory_strides"]
_P_DRWHOLE = PARAM_INDEX["drift_whole_stance"]
_P_DG0 = PARAM_INDEX["gyro_fixed_delay_s"]
_P_DA0 = PARAM_INDEX["accel_fixed_delay_s"]
_P_DFIX = PARAM_INDEX["delay_fixed_sigma_s"]
_P_DPH = PARAM_INDEX["delay_phase_sigma"]
_P_DRW = PARAM_INDEX["delay_rw_s_sqrt_s"]
_P_DMAX = PARAM_INDEX["delay_max_periods"]
_P_GRANGE = PARAM_INDEX["gyro_range_rad_s"]
_P_ARANGE = PARAM_INDEX["acc_range_mps2"]
_P_AMISS = PARAM_INDEX["acc_missing_sigma_mps2"]
_P_DTMAX = PARAM_INDEX["dt_max_s"]

# The robot vector the kernel reads: r_imu_b (3), nominal q_sb (4).
G_RIMU = 0
G_QSB = 3
G_LEN = 7
_DRIFT_OUTLIER_WEIGHT = 0.1  # share of the baseline's learning rate for a failing sample
_LP_RADIUS = N_LEG_PARAMS - 3  # foot sphere radius in a packed leg
_LP_C1 = N_LEG_PARAMS - 2  # pantograph q_ankle = c1 q_knee + c0
_LP_C0 = N_LEG_PARAMS - 1

# The kernel's work space (one float array, carved into the arrays :func:`_step` takes).
_W_M = 0  # M (5, 3, 3)
_W_V = _W_M + 45  # V (N_ERR + 70,)
_W_JL = _W_V + N_ERR + 70  # jl (8,)
_W_WL = _W_JL + 2 * N_LEGS  # wl (4,)
_W_PB = _W_WL + N_LEGS  # pb (4, 3)
_W_JC = _W_PB + 3 * N_LEGS  # Jc (4, 3, 2)
_W_RFB = _W_JC + 6 * N_LEGS  # Rfb (4, 3, 3)
_W_U = _W_RFB + 9 * N_LEGS  # u (4, 3)
_W_WF = _W_U + 3 * N_LEGS  # Wf (4, 3, 3)
_W_FK = _W_WF + 9 * N_LEGS  # fk_work (3, 3, 3)
_W_PHT = _W_FK + 27  # PHt (N_ERR, 3)
_W_HM = _W_PHT + 3 * N_ERR  # Hm (3, 2)
_W_PH = _W_HM + 6  # ph (N_ERR,)
N_WORK = _W_PH + N_ERR


# ------------------------------------------------------------------------------ small helpers
@numba.njit(cache=True, inline="always")
def _rot(q: NDArray[np.float64], R: NDArray[np.float64]) -> None:
    """Rotation matrix of the unit quaternion ``q`` (w, x, y, z) into ``R``."""
    w = q[0]
    x = q[1]
    y = q[2]
    z = q[3]
    R[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    R[0, 1] = 2.0 * (x * y - w * z)
    R[0, 2] = 2.0 * (x * z + w * y)
    R[1, 0] = 2.0 * (x * y + w * z)
    R[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    R[1, 2] = 2.0 * (y * z - w * x)
    R[2, 0] = 2.0 * (x * z - w * y)
    R[2, 1] = 2.0 * (y * z + w * x)
    R[2, 2] = 1.0 - 2.0 * (x * x + y * y)


@numba.njit(cache=True, inline="always")
def _left_mul_rotvec(q: NDArray[np.float64], tx: float, ty: float, tz: float) -> None:
    """``q ← Exp(t) ⊗ q`` in place, renormalised (a correction in the left frame)."""
    ang = math.sqrt(tx * tx + ty * ty + tz * tz)
    half = 0.5 * ang
    k = 0.5 * (1.0 - ang * ang / 24.0) if ang < 1e-8 else math.sin(half) / ang
    ew = math.cos(half)
    ex = k * tx
    ey = k * ty
    ez = k * tz
    qw = q[0]
    qx = q[1]
    qy = q[2]
    qz = q[3]
    nw = ew * qw - ex * qx - ey * qy - ez * qz
    nx = ew * qx + ex * qw + ey * qz - ez * qy
    ny = ew * qy - ex * qz + ey * qw + ez * qx
    nz = ew * qz + ex * qy - ey * qx + ez * qw
    nn = 1.0 / math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
    if nw < 0.0:
        nn = -nn
    q[0] = nw * nn
    q[1] = nx * nn
    q[2] = ny * nn
    q[3] = nz * nn


@numba.njit(cache=True, inline="always")
def _frames(
    s: NDArray[np.float64],
    Rws: NDArray[np.float64],
    Rsb: NDArray[np.float64],
    Rwb: NDArray[np.float64],
) -> None:
    """``R_ws``, ``R_sb`` and ``R_wb = R_ws R_sb`` of the current state."""
    _rot(s[S_Q : S_Q + 4], Rws)
    _rot(s[S_QSB : S_QSB + 4], Rsb)
    for i in range(3):
        for j in range(3):
            Rwb[i, j] = Rws[i, 0] * Rsb[0, j] + Rws[i, 1] * Rsb[1, j] + Rws[i, 2] * Rsb[2, j]


@numba.njit(cache=True, inline="always")
def _world_accel(
    s: NDArray[np.float64], Rws: NDArray[np.float64], fx: float, fy: float, fz: float
) -> tuple[float, float, float]:
    """Bias-corrected specific force in the world, ``R_ws (f − b_a)`` (m/s²)."""
    cx = fx - s[S_BA]
    cy = fy - s[S_BA + 1]
    cz = fz - s[S_BA + 2]
    return (
        Rws[0, 0] * cx + Rws[0, 1] * cy + Rws[0, 2] * cz,
        Rws[1, 0] * cx + Rws[1, 1] * cy + Rws[1, 2] * cz,
        Rws[2, 0] * cx + Rws[2, 1] * cy + Rws[2, 2] * cz,
    )


# --------------------------------------------------------------------- 1. histories (buffers)
@numba.njit(cache=True, inline="always")
def _push_legs(
    s: NDArray[np.float64], t: float, joints: NDArray[np.float64], trust: NDArray[np.float64]
) -> None:
    """The sample's leg data, newest first, into the leg history."""
    n = int(s[S_LN])
    for i in range(min(n, N_BUF - 1) - 1, -1, -1):
        a = S_LB + i * LEG_ROW
        for j in range(LEG_ROW):
            s[a + LEG_ROW + j] = s[a + j]
    s[S_LB] = t
    for j in range(2 * N_LEGS):
        s[S_LB + 1 + j] = joints[j]
    for j in range(N_LEGS):
        s[S_LB + 1 + 2 * N_LEGS + j] = trust[j]
    s[S_LN] = min(n + 1, N_BUF)


@numba.njit(cache=True, inline="always")
def _push_gyro(s: NDArray[np.float64], t: float, gx: float, gy: float, gz: float) -> None:
    """A new gyro sample, newest first, into the gyro history."""
    n = int(s[S_GN])
    for i in range(min(n, N_BUF - 1) - 1, -1, -1):
        a = S_GB + 4 * i
        for j in range(4):
            s[a + 4 + j] = s[a + j]
    s[S_GB] = t
    s[S_GB + 1] = gx
    s[S_GB + 2] = gy
    s[S_GB + 3] = gz
    s[S_GN] = min(n + 1, N_BUF)


@numba.njit(cache=True, inline="always")
def _gyro_at(
    s: NDArray[np.float64], t: float, delay: float, max_ext: float
) -> tuple[float, float, float]:
    """Raw gyro at time ``t`` from the history, its samples ``delay`` older than their stamps:
    linear interpolation; beyond the newest sample linear extrapolation by at most
    ``max_ext`` (s), then held; before the oldest, the oldest."""
    n = int(s[S_GN])
    t0 = s[S_GB] - delay
    if t >= t0 or n == 1:
        if n == 1 or t <= t0:
            return s[S_GB + 1], s[S_GB + 2], s[S_GB + 3]
        t1 = s[S_GB + 4] - delay
        f = min(t - t0, max_ext) / (t0 - t1)
        return (
            s[S_GB + 1] + f * (s[S_GB + 1] - s[S_GB + 5]),
            s[S_GB + 2] + f * (s[S_GB + 2] - s[S_GB + 6]),
            s[S_GB + 3] + f * (s[S_GB + 3] - s[S_GB + 7]),
        )
    for i in range(1, n):
        a = S_GB + 4 * i
        ti = s[a] - delay
        if t >= ti:
            f = (t - ti) / (s[a - 4] - delay - ti)
            return (
                s[a + 1] + f * (s[a - 3] - s[a + 1]),
                s[a + 2] + f * (s[a - 2] - s[a + 2]),
                s[a + 3] + f * (s[a - 1] - s[a + 3]),
            )
    a = S_GB + 4 * (n - 1)
    return s[a + 1], s[a + 2], s[a + 3]


@numba.njit(cache=True, inline="always")
def _legs_at(
    s: NDArray[np.float64], t: float, joints: NDArray[np.float64], trust: NDArray[np.float64]
) -> bool:
    """Joint angles and trusts at time ``t`` (stamps' clock), interpolated linearly in the leg
    history; False when ``t`` is older than the history (then nothing is written)."""
    n = int(s[S_LN])
    if n == 0:
        return False
    if t >= s[S_LB]:
        for j in range(2 * N_LEGS):
            joints[j] = s[S_LB + 1 + j]
        for j in range(N_LEGS):
            trust[j] = s[S_LB + 1 + 2 * N_LEGS + j]
        return True
    for i in range(1, n):
        a = S_LB + i * LEG_ROW
        ti = s[a]
        if t >= ti:
            b = a - LEG_ROW
            f = (t - ti) / (s[b] - ti)
            for j in range(2 * N_LEGS):
                joints[j] = s[a + 1 + j] + f * (s[b + 1 + j] - s[a + 1 + j])
            for j in range(N_LEGS):
                k = 1 + 2 * N_LEGS + j
                trust[j] = s[a + k] + f * (s[b + k] - s[a + k])
            return True
    return False


# ------------------------------------------------------------------------- 2. levelling, init
@numba.njit(cache=True)
def init_cov(P: NDArray[np.float64], prm: NDArray[np.float64], dt: float) -> None:
    """Initial error covariance; ``dt`` (s) is the read period the delay priors scale with."""
    _init_cov(P, prm, dt)


@numba.njit(cache=True, inline="always")
def _init_cov(P: NDArray[np.float64], prm: NDArray[np.float64], dt: float) -> None:
    """:func:`init_cov`, inlined into the kernel (which calls no compiled function)."""
    P[:, :] = 0.0
    t0 = prm[_P_TILT0] ** 2
    P[0, 0] = t0
    P[1, 1] = t0
    P[2, 2] = prm[_P_YAW0] ** 2
    v0 = prm[_P_V0] ** 2
    for i in range(3):
        P[3 + i, 3 + i] = v0
        P[E_BG + i, E_BG + i] = prm[_P_BG0] ** 2
        P[E_BA + i, E_BA + i] = (prm[_P_BA0Z] if i == 2 else prm[_P_BA0]) ** 2
    d0 = _delay_var0(prm, dt)
    P[E_DG, E_DG] = d0
    P[E_DA, E_DA] = d0
    P[_MU, _MU] = prm[_P_MU0] ** 2
    P[_MU + 1, _MU + 1] = prm[_P_MU0] ** 2


@numba.njit(cache=True, inline="always")
def _delay_var0(prm: NDArray[np.float64], dt: float) -> float:
    """Prior variance of a sample age: the known part's plus the unknown phase's (s²)."""
    return prm[_P_DFIX] ** 2 + (prm[_P_DPH] * dt) ** 2


@numba.njit(cache=True, inline="always")
def _level(
    s: NDArray[np.float64], fx: float, fy: float, fz: float, Rsb: NDArray[np.float64]
) -> None:
    """Attitude from one accelerometer sample (trunk heading along world x); v = p = 0."""
    _rot(s[S_QSB : S_QSB + 4], Rsb)
    # f_b = R_bs f_s = R_sbᵀ f_s
    bx = Rsb[0, 0] * fx + Rsb[1, 0] * fy + Rsb[2, 0] * fz
    by = Rsb[0, 1] * fx + Rsb[1, 1] * fy + Rsb[2, 1] * fz
    bz = Rsb[0, 2] * fx + Rsb[1, 2] * fy + Rsb[2, 2] * fz
    roll = math.atan2(by, bz)
    pitch = math.atan2(-bx, math.sqrt(by * by + bz * bz))
    cr = math.cos(0.5 * roll)
    sr = math.sin(0.5 * roll)
    cp = math.cos(0.5 * pitch)
    sp = math.sin(0.5 * pitch)
    # q_wb = q_y(pitch) ⊗ q_x(roll); q_ws = q_wb ⊗ q_bs with q_bs = q_sb*.
    aw = cp * cr
    ax = cp * sr
    ay = sp * cr
    az = -sp * sr
    bw = s[S_QSB]
    bxq = -s[S_QSB + 1]
    byq = -s[S_QSB + 2]
    bzq = -s[S_QSB + 3]
    s[0] = aw * bw - ax * bxq - ay * byq - az * bzq
    s[1] = aw * bxq + ax * bw + ay * bzq - az * byq
    s[2] = aw * byq - ax * bzq + ay * bw + az * bxq
    s[3] = aw * bzq + ax * byq - ay * bxq + az * bw
    if s[0] < 0.0:
        for i in range(4):
            s[i] = -s[i]
    for i in range(S_V, S_BG):
        s[i] = 0.0


# ------------------------------------------------------------------------------ 3. prediction
@numba.njit(cache=True, inline="always")
def _f_rows(
    X: NDArray[np.float64],
    R: NDArray[np.float64],
    f: NDArray[np.float64],
    g: NDArray[np.float64],
    dt: float,
    n: int,
) -> None:
    """``X ← F X`` for the first ``n`` columns, ``F = I + AΔt`` (:mod:`.filter`) with the
    sample-age columns ``g[0:3]`` (θ rows, ε_g) and ``g[3:6]`` (v rows, ε_a). Rows are updated
    in an order that reads only old values: v (old θ), then θ. ``f``: world specific force."""
    ax = f[0]
    ay = f[1]
    az = f[2]
    for j in range(n):
        t0 = X[0, j]
        t1 = X[1, j]
        t2 = X[2, j]
        b0 = X[E_BA, j]
        b1 = X[E_BA + 1, j]
        b2 = X[E_BA + 2, j]
        ea = X[E_DA, j]
        X[3, j] += dt * (-(ay * t2 - az * t1) - (R[0, 0] * b0 + R[0, 1] * b1 + R[0, 2] * b2))
        X[3, j] += g[3] * ea
        X[4, j] += dt * (-(az * t0 - ax * t2) - (R[1, 0] * b0 + R[1, 1] * b1 + R[1, 2] * b2))
        X[4, j] += g[4] * ea
        X[5, j] += dt * (-(ax * t1 - ay * t0) - (R[2, 0] * b0 + R[2, 1] * b1 + R[2, 2] * b2))
        X[5, j] += g[5] * ea
    for j in range(n):
        g0 = X[E_BG, j]
        g1 = X[E_BG + 1, j]
        g2 = X[E_BG + 2, j]
        eg = X[E_DG, j]
        X[0, j] += g[0] * eg - dt * (R[0, 0] * g0 + R[0, 1] * g1 + R[0, 2] * g2)
        X[1, j] += g[1] * eg - dt * (R[1, 0] * g0 + R[1, 1] * g1 + R[1, 2] * g2)
        X[2, j] += g[2] * eg - dt * (R[2, 0] * g0 + R[2, 1] * g1 + R[2, 2] * g2)


@numba.njit(cache=True, inline="always")
def _f_cols(
    X: NDArray[np.float64],
    R: NDArray[np.float64],
    f: NDArray[np.float64],
    g: NDArray[np.float64],
    dt: float,
    n: int,
) -> None:
    """``X ← X Fᵀ``: the operations of :func:`_f_rows` on the columns, for the first ``n``
    rows."""
    ax = f[0]
    ay = f[1]
    az = f[2]
    for i in range(n):
        x = X[i]
        t0 = x[0]
        t1 = x[1]
        t2 = x[2]
        b0 = x[E_BA]
        b1 = x[E_BA + 1]
        b2 = x[E_BA + 2]
        ea = x[E_DA]
        x[3] += dt * (-(ay * t2 - az * t1) - (R[0, 0] * b0 + R[0, 1] * b1 + R[0, 2] * b2))
        x[3] += g[3] * ea
        x[4] += dt * (-(az * t0 - ax * t2) - (R[1, 0] * b0 + R[1, 1] * b1 + R[1, 2] * b2))
        x[4] += g[4] * ea
        x[5] += dt * (-(ax * t1 - ay * t0) - (R[2, 0] * b0 + R[2, 1] * b1 + R[2, 2] * b2))
        x[5] += g[5] * ea
        g0 = x[E_BG]
        g1 = x[E_BG + 1]
        g2 = x[E_BG + 2]
        eg = x[E_DG]
        x[0] += g[0] * eg - dt * (R[0, 0] * g0 + R[0, 1] * g1 + R[0, 2] * g2)
        x[1] += g[1] * eg - dt * (R[1, 0] * g0 + R[1, 1] * g1 + R[1, 2] * g2)
        x[2] += g[2] * eg - dt * (R[2, 0] * g0 + R[2, 1] * g1 + R[2, 2] * g2)


@numba.njit(cache=True, inline="always")
def _predict(
    s: NDArray[np.float64],
    P: NDArray[np.float64],
    prm: NDArray[np.float64],
    w: NDArray[np.float64],
    wm: NDArray[np.float64],
    acc: NDArray[np.float64],
    acc_ok: bool,
    saturated: bool,
    dt: float,
    Rws: NDArray[np.float64],
    fw: NDArray[np.float64],
    g: NDArray[np.float64],
) -> tuple[float, float, float]:
    """Strapdown step over ``dt`` with the bias-corrected midpoint rate ``w`` (raw ``wm``) and
    the accelerometer ``acc``, and the covariance propagation; returns the interval's mean
    world acceleration (the one the velocity step used), m/s²."""
    qw, qx, qy, qz = quat_mul_exp(s[0], s[1], s[2], s[3], w[0], w[1], w[2], dt)
    s[0] = qw
    s[1] = qx
    s[2] = qy
    s[3] = qz
    _rot(s[0:4], Rws)
    if acc_ok:
        afx, afy, afz = _world_accel(s, Rws, acc[0], acc[1], acc[2])
        ax = afx
        ay = afy
        az = afz - _G
    else:
        ax = s[S_ACC]
        ay = s[S_ACC + 1]
        az = s[S_ACC + 2]
        afx = ax
        afy = ay
        afz = az + _G
    fw[0] = afx
    fw[1] = afy
    fw[2] = afz
    mx = 0.5 * (s[S_ACC] + ax)
    my = 0.5 * (s[S_ACC + 1] + ay)
    mz = 0.5 * (s[S_ACC + 2] + az)
    s[S_P] += dt * s[S_V] + 0.5 * dt * dt * mx
    s[S_P + 1] += dt * s[S_V + 1] + 0.5 * dt * dt * my
    s[S_P + 2] += dt * s[S_V + 2] + 0.5 * dt * dt * mz
    s[S_V] += dt * mx
    s[S_V + 1] += dt * my
    s[S_V + 2] += dt * mz
    s[S_ACC] = ax
    s[S_ACC + 1] = ay
    s[S_ACC + 2] = az
    # Sample-age columns: a sample ε older than assumed errs by ε·(its rate of change), so
    # over the step δθ gains R (ω_k − ω_{k−1}) ε_g and δv gains R (f_k − f_{k−1}) ε_a.
    dwx = wm[0] - s[S_WMID]
    dwy = wm[1] - s[S_WMID + 1]
    dwz = wm[2] - s[S_WMID + 2]
    for i in range(3):
        g[i] = Rws[i, 0] * dwx + Rws[i, 1] * dwy + Rws[i, 2] * dwz
    if acc_ok:
        dfx = acc[0] - s[S_FPREV]
        dfy = acc[1] - s[S_FPREV + 1]
        dfz = acc[2] - s[S_FPREV + 2]
        for i in range(3):
            g[3 + i] = 0.5 * (Rws[i, 0] * dfx + Rws[i, 1] * dfy + Rws[i, 2] * dfz)
        for i in range(3):
            s[S_FPREV + i] = acc[i]
    else:
        for i in range(3):
            g[3 + i] = 0.0
    for i in range(3):
        s[S_WMID + i] = wm[i]
    # P ← F P Fᵀ + Q: combinations of rows (F ·), then of columns (· Fᵀ), both along
    # contiguous rows; then symmetrised. A frozen mounting has no cross terms.
    nf = N_GAIT if s[S_MU_FROZEN] == 1.0 else N_ERR
    _f_rows(P, Rws, fw, g, dt, nf)
    _f_cols(P, Rws, fw, g, dt, nf)
    for i in range(nf):
        for j in range(i + 1, nf):
            m = 0.5 * (P[i, j] + P[j, i])
            P[i, j] = m
            P[j, i] = m
    rate2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    qth = (prm[_P_SG] ** 2 + prm[_P_SCALE] ** 2 * rate2) * dt
    if saturated:
        qth += (prm[_P_SCALE] * prm[_P_GRANGE]) ** 2 * dt
    qv = prm[_P_SA] ** 2 * dt
    if not acc_ok:
        qv += (prm[_P_AMISS] * dt) ** 2
    qbg = prm[_P_BGRW] ** 2 * dt
    qba = prm[_P_BARW] ** 2 * dt
    for i in range(3):
        P[i, i] += qth
        P[3 + i, 3 + i] += qv
        P[E_BG + i, E_BG + i] += qbg
        P[E_BA + i, E_BA + i] += qba
    qd = prm[_P_DRW] ** 2 * dt
    P[E_DG, E_DG] += qd
    P[E_DA, E_DA] += qd
    return mx, my, mz


@numba.njit(cache=True, inline="always")
def _gap_reset(s: NDArray[np.float64], P: NDArray[np.float64], prm: NDArray[np.float64]) -> None:
    """A step longer than ``dt_max_s``: no integration; tilt and velocity covariances reset,
    the legs restart."""
    for i in range(6):
        for j in range(N_ERR):
            P[i, j] = 0.0
            P[j, i] = 0.0
    for i in range(3):
        P[i, i] = prm[_P_TILT0] ** 2
        P[3 + i, 3 + i] = prm[_P_V0] ** 2
    for leg in range(N_LEGS):
        s[S_PREV_OK + leg] = 0.0


# ------------------------------------------------------------------------ 4. leg measurements
@numba.njit(cache=True, inline="always")
def _foot_vectors(
    geo: NDArray[np.float64],
    legs: NDArray[np.float64],
    joints: NDArray[np.float64],
    trust: NDArray[np.float64],
    wmin: float,
    Rwb: NDArray[np.float64],
    pb: NDArray[np.float64],
    Jc: NDArray[np.float64],
    Rfb: NDArray[np.float64],
    u: NDArray[np.float64],
    Wf: NDArray[np.float64],
    ok: NDArray[np.bool_],
    J3: NDArray[np.float64],
    fk_work: NDArray[np.float64],
    roll: bool,
) -> None:
    """Foot centres ``pb`` (trunk frame), 3×2 Jacobians ``Jc``, foot orientations ``Rfb``, and
    in the world the IMU → foot vectors ``u`` and foot orientations ``Wf``, of the legs with
    usable trust and finite angles (``ok``)."""
    for leg in range(N_LEGS):
        qh = joints[leg]
        qk = joints[N_LEGS + leg]
        w = trust[leg]
        use = math.isfinite(qh) and math.isfinite(qk) and math.isfinite(w) and w >= wmin
        ok[leg] = use
        if not use:
            continue
        lp = legs[leg]
        c1 = lp[_LP_C1]
        leg_fk(lp, qh, qk, c1 * qk + lp[_LP_C0], pb[leg], J3, Rfb[leg], fk_work)
        for i in range(3):
            Jc[leg, i, 0] = J3[i, 0]
            Jc[leg, i, 1] = J3[i, 1] + c1 * J3[i, 2]
        _world_vector(geo, Rwb, pb, Rfb, u, Wf, leg, roll)


@numba.njit(cache=True, inline="always")
def _world_vector(
    geo: NDArray[np.float64],
    Rwb: NDArray[np.float64],
    pb: NDArray[np.float64],
    Rfb: NDArray[np.float64],
    u: NDArray[np.float64],
    Wf: NDArray[np.float64],
    leg: int,
    roll: bool,
) -> None:
    """``u = R_wb (p_b − r_imu)`` and, with ``roll``, the foot's world orientation
    ``R_wb R_fb`` of one leg."""
    dx = pb[leg, 0] - geo[G_RIMU]
    dy = pb[leg, 1] - geo[G_RIMU + 1]
    dz = pb[leg, 2] - geo[G_RIMU + 2]
    F = Rfb[leg]
    W = Wf[leg]
    for i in range(3):
        r0 = Rwb[i, 0]
        r1 = Rwb[i, 1]
        r2 = Rwb[i, 2]
        u[leg, i] = r0 * dx + r1 * dy + r2 * dz
        if roll:
            for j in range(3):
                W[i, j] = r0 * F[0, j] + r1 * F[1, j] + r2 * F[2, j]


@numba.njit(cache=True, inline="always")
def _leg_update(
    P: NDArray[np.float64],
    dx: NDArray[np.float64],
    vbar: NDArray[np.float64],
    y: NDArray[np.float64],
    Rm: NDArray[np.float64],
    Hm: NDArray[np.float64],
    gate: float,
    PHt: NDArray[np.float64],
    est_mu: bool,
) -> tuple[float, bool]:
    """One leg's 3-D update, ``H = [[v̄]×, I₃, 0, 0, 0, 0, Hm]``; returns (NIS, accepted).

    ``Hm`` (3, 2) is the mounting block. With ``est_mu`` False the mounting is frozen: its
    cross-covariances are zero (:func:`_freeze_mounting`) and its variance enters as
    measurement noise ``Hm P_μμ Hmᵀ``; the update then runs on the first N_GAIT states only.
    """
    n = N_ERR if est_mu else N_GAIT
    vx = vbar[0]
    vy = vbar[1]
    vz = vbar[2]
    # [v̄]× rows: (0, −vz, vy), (vz, 0, −vx), (−vy, vx, 0)
    for i in range(n):
        p0 = P[i, 0]
        p1 = P[i, 1]
        p2 = P[i, 2]
        m0 = P[i, _MU]
        m1 = P[i, _MU + 1]
        PHt[i, 0] = -vz * p1 + vy * p2 + P[i, 3] + Hm[0, 0] * m0 + Hm[0, 1] * m1
        PHt[i, 1] = vz * p0 - vx * p2 + P[i, 4] + Hm[1, 0] * m0 + Hm[1, 1] * m1
        PHt[i, 2] = -vy * p0 + vx * p1 + P[i, 5] + Hm[2, 0] * m0 + Hm[2, 1] * m1
    if not est_mu:
        # The frozen mounting's variance as noise (PHt rows _MU, _MU+1 stand for P_μμ Hmᵀ).
        a = P[_MU, _MU]
        b = P[_MU, _MU + 1]
        c = P[_MU + 1, _MU + 1]
        for r in range(3):
            PHt[_MU, r] = a * Hm[r, 0] + b * Hm[r, 1]
            PHt[_MU + 1, r] = b * Hm[r, 0] + c * Hm[r, 1]
    # S = H PHᵀ + R (upper triangle), residual r = y − H dx.
    s00 = (
        -vz * PHt[1, 0] + vy * PHt[2, 0] + PHt[3, 0]
        + Hm[0, 0] * PHt[_MU, 0] + Hm[0, 1] * PHt[_MU + 1, 0] + Rm[0, 0]
    )  # fmt: skip
    s01 = (
        -vz * PHt[1, 1] + vy * PHt[2, 1] + PHt[3, 1]
        + Hm[0, 0] * PHt[_MU, 1] + Hm[0, 1] * PHt[_MU + 1, 1] + Rm[0, 1]
    )  # fmt: skip
    s02 = (
        -vz * PHt[1, 2] + vy * PHt[2, 2] + PHt[3, 2]
        + Hm[0, 0] * PHt[_MU, 2] + Hm[0, 1] * PHt[_MU + 1, 2] + Rm[0, 2]
    )  # fmt: skip
    s11 = (
        vz * PHt[0, 1] - vx * PHt[2, 1] + PHt[4, 1]
        + Hm[1, 0] * PHt[_MU, 1] + Hm[1, 1] * PHt[_MU + 1, 1] + Rm[1, 1]
    )  # fmt: skip
    s12 = (
        vz * PHt[0, 2] - vx * PHt[2, 2] + PHt[4, 2]
        + Hm[1, 0] * PHt[_MU, 2] + Hm[1, 1] * PHt[_MU + 1, 2] + Rm[1, 2]
    )  # fmt: skip
    s22 = (
        -vy * PHt[0, 2] + vx * PHt[1, 2] + PHt[5, 2]
        + Hm[2, 0] * PHt[_MU, 2] + Hm[2, 1] * PHt[_MU + 1, 2] + Rm[2, 2]
    )  # fmt: skip
    d0 = dx[_MU]
    d1 = dx[_MU + 1]
    r0 = y[0] - (-vz * dx[1] + vy * dx[2] + dx[3] + Hm[0, 0] * d0 + Hm[0, 1] * d1)
    r1 = y[1] - (vz * dx[0] - vx * dx[2] + dx[4] + Hm[1, 0] * d0 + Hm[1, 1] * d1)
    r2 = y[2] - (-vy * dx[0] + vx * dx[1] + dx[5] + Hm[2, 0] * d0 + Hm[2, 1] * d1)
    # Inverse by the adjugate.
    a00 = s11 * s22 - s12 * s12
    a01 = s02 * s12 - s01 * s22
    a02 = s01 * s12 - s02 * s11
    a11 = s00 * s22 - s02 * s02
    a12 = s01 * s02 - s00 * s12
    a22 = s00 * s11 - s01 * s01
    det = s00 * a00 + s01 * a01 + s02 * a02
    if not (det > 0.0):
        return math.nan, False
    inv = 1.0 / det
    i00 = a00 * inv
    i01 = a01 * inv
    i02 = a02 * inv
    i11 = a11 * inv
    i12 = a12 * inv
    i22 = a22 * inv
    w0 = i00 * r0 + i01 * r1 + i02 * r2
    w1 = i01 * r0 + i11 * r1 + i12 * r2
    w2 = i02 * r0 + i12 * r1 + i22 * r2
    nis = r0 * w0 + r1 * w1 + r2 * w2
    if gate > 0.0 and not (nis <= gate):
        return nis, False
    # dx += PHt S⁻¹ r ; P −= PHt S⁻¹ PHtᵀ (upper triangle, mirrored: P stays symmetric)
    for i in range(n):
        dx[i] += PHt[i, 0] * w0 + PHt[i, 1] * w1 + PHt[i, 2] * w2
    for i in range(n):
        h0 = PHt[i, 0]
        h1 = PHt[i, 1]
        h2 = PHt[i, 2]
        k0 = h0 * i00 + h1 * i01 + h2 * i02
        k1 = h0 * i01 + h1 * i11 + h2 * i12
        k2 = h0 * i02 + h1 * i12 + h2 * i22
        for j in range(i, n):
            v = P[i, j] - (k0 * PHt[j, 0] + k1 * PHt[j, 1] + k2 * PHt[j, 2])
            P[i, j] = v
            P[j, i] = v
    return nis, True


@numba.njit(cache=True, inline="always")
def _tilt_update(
    P: NDArray[np.float64],
    dx: NDArray[np.float64],
    h: NDArray[np.float64],
    y: float,
    r: float,
    ph: NDArray[np.float64],
    est_mu: bool,
    gate: float,
) -> bool:
    """Scalar update with ``H = [h0, h1, h2, 0 … 0, h3, h4]`` (attitude and mounting); the
    mounting is frozen unless ``est_mu`` (see :func:`_leg_update`). An innovation with
    ``res²/S > gate`` (when ``gate`` > 0) is rejected."""
    n = N_ERR if est_mu else N_GAIT
    for i in range(n):
        ph[i] = (
            h[0] * P[i, 0]
            + h[1] * P[i, 1]
            + h[2] * P[i, 2]
            + h[3] * P[i, _MU]
            + h[4] * P[i, _MU + 1]
        )
    if not est_mu:
        ph[_MU] = h[3] * P[_MU, _MU] + h[4] * P[_MU, _MU + 1]
        ph[_MU + 1] = h[3] * P[_MU, _MU + 1] + h[4] * P[_MU + 1, _MU + 1]
    sv = r + h[0] * ph[0] + h[1] * ph[1] + h[2] * ph[2] + h[3] * ph[_MU] + h[4] * ph[_MU + 1]
    if not (sv > 0.0):
        return False
    res = y - (h[0] * dx[0] + h[1] * dx[1] + h[2] * dx[2] + h[3] * dx[_MU] + h[4] * dx[_MU + 1])
    inv = 1.0 / sv
    if gate > 0.0 and not (res * res * inv <= gate):
        return False
    for i in range(n):
        dx[i] += ph[i] * inv * res
    for i in range(n):
        ki = ph[i] * inv
        for j in range(i, n):
            v = P[i, j] - ki * ph[j]
            P[i, j] = v
            P[j, i] = v
    return True


@numba.njit(cache=True, inline="always")
def _drift_reset(s: NDArray[np.float64], leg: int) -> None:
    """A leg that is not standing (or restarts): its stance-drift test starts afresh."""
    s[S_DR_K + leg] = 0.0
    s[S_DR_D + 2 * leg] = 0.0
    s[S_DR_D + 2 * leg + 1] = 0.0


@numba.njit(cache=True, inline="always")
def _drift_test(
    s: NDArray[np.float64],
    prm: NDArray[np.float64],
    leg: int,
    y: NDArray[np.float64],
    Rwb: NDArray[np.float64],
    dt: float,
    w: float,
    dr: NDArray[np.float64],
) -> float:
    """Stance-drift statistic of one leg's innovation ``y`` (world, m/s), NaN when the leg is
    beyond the tested stance samples; the candidate displacement goes to ``dr[4 + 2 leg:]``
    (:func:`_drift_decide` keeps it or not).

    The innovation integrated over the stance, in the trunk frame, is the foot's
    displacement relative to the inertially predicted trunk: ``D_k = D + R_wbᵀ y Δτ``. A
    commanded-angle error moves a standing foot's computed position by a bounded amount that
    repeats every stride; a slip (or a foot trusted before it stands) adds up. ``D_k`` is
    compared with the baseline ``B`` of past strides at the same stance sample ``k``:
    ``Σ_{i=x,y} (D_k − B)_i² / (V_i + σ_f²/w) ≤ gate``, ``V`` the baseline's variance. A sample that
    passes is added to ``D``; one that fails is not, unless ``drift_whole_stance`` (then a
    foot is judged on its whole stance); without it the next sample is judged from the last
    accepted one, so a foot that moves only at touchdown is used once it stands. ``B`` and
    ``V`` learn from every sample, the deviation clipped at 3σ, with weight
    ``max(1/(n+1), 1/m)``, a tenth of it for a sample that fails (a slide lasting a few
    strides is not learnt as the pattern; a lasting change of the gait still is); ``w`` is
    the trust (the floor widens with it as the leg noise does).
    Beyond ``N_DRIFT`` stance samples the leg is not tested (standing at home).
    """
    k = int(s[S_DR_K + leg])
    s[S_DR_K + leg] = k + 1.0
    d = S_DR_D + 2 * leg
    if k >= N_DRIFT:
        return math.nan
    # Trunk x and y of the displacement (its z, the knee spring's sag, is not tested).
    dk0 = s[d] + dt * (Rwb[0, 0] * y[0] + Rwb[1, 0] * y[1] + Rwb[2, 0] * y[2])
    dk1 = s[d + 1] + dt * (Rwb[0, 1] * y[0] + Rwb[1, 1] * y[1] + Rwb[2, 1] * y[2])
    cell = leg * N_DRIFT + k
    b = S_DR_B + 2 * cell
    v = S_DR_V + 2 * cell
    floor2 = prm[_P_DRFLOOR] ** 2 / w
    e0 = dk0 - s[b]
    e1 = dk1 - s[b + 1]
    s0 = s[v] + floor2
    s1 = s[v + 1] + floor2
    stat = (e0 * e0 * s1 + e1 * e1 * s0) / (s0 * s1)
    mem = prm[_P_DRMEM]
    if mem > 0.0:
        n = s[S_DR_N + cell]
        a = 1.0 / (n + 1.0) if n + 1.0 < mem else 1.0 / mem
        if not (stat <= prm[_P_DRGATE]):
            a *= _DRIFT_OUTLIER_WEIGHT
        s[S_DR_N + cell] = n + 1.0
        # The deviations clipped at 3σ (a square root only where one is clipped).
        c0 = e0 if e0 * e0 <= 9.0 * s0 else math.copysign(3.0 * math.sqrt(s0), e0)
        c1 = e1 if e1 * e1 <= 9.0 * s1 else math.copysign(3.0 * math.sqrt(s1), e1)
        s[b] += a * c0
        s[b + 1] += a * c1
        s[v] += a * ((1.0 - a) * c0 * c0 - s[v])
        s[v + 1] += a * ((1.0 - a) * c1 * c1 - s[v + 1])
    dr[4 + 2 * leg] = dk0
    dr[5 + 2 * leg] = dk1
    return stat


@numba.njit(cache=True, inline="always")
def _drift_decide(
    s: NDArray[np.float64], prm: NDArray[np.float64], dr: NDArray[np.float64]
) -> None:
    """Which legs pass the stance-drift test (``dr[16 + leg]`` = 1), from the statistics
    ``dr[0:4]``, and the displacements kept. The test asks which foot disagrees with the
    others and the inertial prediction: when every tested leg fails, the prediction itself is
    the suspect, so the most consistent leg (smallest statistic) is kept."""
    gate = prm[_P_DRGATE]
    best = -1
    best_stat = math.inf
    any_pass = False
    any_test = False
    for leg in range(N_LEGS):
        st = dr[leg]
        if dr[16 + leg] == 0.0:  # not standing on this sample
            continue
        if not math.isfinite(st) or st <= gate:
            any_pass = True
        else:
            dr[16 + leg] = 0.0
        if math.isfinite(st):
            any_test = True
            if st < best_stat:
                best_stat = st
                best = leg
    if any_test and not any_pass:
        dr[16 + best] = 1.0
    whole = prm[_P_DRWHOLE] > 0.0
    for leg in range(N_LEGS):
        if math.isfinite(dr[leg]) and (dr[16 + leg] == 1.0 or whole):
            s[S_DR_D + 2 * leg] = dr[4 + 2 * leg]
            s[S_DR_D + 2 * leg + 1] = dr[5 + 2 * leg]


@numba.njit(cache=True, inline="always")
def _leg_innovation(
    s: NDArray[np.float64],
    legs: NDArray[np.float64],
    leg: int,
    u: NDArray[np.float64],
    Wf: NDArray[np.float64],
    roll: float,
    inv_dt: float,
    dt: float,
    mx: float,
    my: float,
    mz: float,
    vbar: NDArray[np.float64],
    y: NDArray[np.float64],
) -> None:
    """A standing leg's kinematic velocity ``v̄`` and its innovation ``y = v̄ − (v̂ − ½ āΔτ)``."""
    for i in range(3):
        vbar[i] = -(u[leg, i] - s[S_PREV_U + 3 * leg + i]) * inv_dt
    if roll > 0.0:
        # The sphere rolls by Δφ (world): its centre moves r·(Δφ_y, −Δφ_x, 0).
        W = Wf[leg]
        a = S_PREV_F + 9 * leg
        m21 = W[2, 0] * s[a + 3] + W[2, 1] * s[a + 4] + W[2, 2] * s[a + 5]
        m12 = W[1, 0] * s[a + 6] + W[1, 1] * s[a + 7] + W[1, 2] * s[a + 8]
        m02 = W[0, 0] * s[a + 6] + W[0, 1] * s[a + 7] + W[0, 2] * s[a + 8]
        m20 = W[2, 0] * s[a] + W[2, 1] * s[a + 1] + W[2, 2] * s[a + 2]
        rr = roll * legs[leg, _LP_RADIUS] * inv_dt
        vbar[0] += rr * 0.5 * (m02 - m20)
        vbar[1] -= rr * 0.5 * (m21 - m12)
    y[0] = vbar[0] - s[S_V] + 0.5 * dt * mx
    y[1] = vbar[1] - s[S_V + 1] + 0.5 * dt * my
    y[2] = vbar[2] - s[S_V + 2] + 0.5 * dt * mz


@numba.njit(cache=True, inline="always")
def _drift_screen(
    s: NDArray[np.float64],
    prm: NDArray[np.float64],
    legs: NDArray[np.float64],
    u: NDArray[np.float64],
    Wf: NDArray[np.float64],
    ok: NDArray[np.bool_],
    trust: NDArray[np.float64],
    Rwb: NDArray[np.float64],
    roll: float,
    inv_dt: float,
    dt: float,
    mx: float,
    my: float,
    mz: float,
    vbar: NDArray[np.float64],
    y: NDArray[np.float64],
    out: NDArray[np.float64],
    dr: NDArray[np.float64],
) -> None:
    """The stance-drift test on every standing leg, before any update (the innovations do not
    depend on the order of the updates: those go to dx, not the nominal state). Leaves in
    ``dr`` each leg's statistic (``dr[leg]``), verdict (``dr[16 + leg]``, 1 = use it),
    innovation (``dr[20 + 3 leg:]``) and v̄ (``dr[32 + 3 leg:]``), for :func:`_fuse_legs`."""
    for leg in range(N_LEGS):
        dr[leg] = math.nan
        dr[16 + leg] = 0.0
        if not (ok[leg] and s[S_PREV_OK + leg] == 1.0):
            _drift_reset(s, leg)
            continue
        _leg_innovation(s, legs, leg, u, Wf, roll, inv_dt, dt, mx, my, mz, vbar, y)
        for i in range(3):
            dr[20 + 3 * leg + i] = y[i]
            dr[32 + 3 * leg + i] = vbar[i]
        dr[leg] = _drift_test(s, prm, leg, y, Rwb, dt, trust[leg], dr)
        dr[16 + leg] = 1.0
        out[O_DRIFT + leg] = dr[leg]
    _drift_decide(s, prm, dr)


@numba.njit(cache=True, inline="always")
def _mounting_block(
    s: NDArray[np.float64],
    leg: int,
    u: NDArray[np.float64],
    Rws: NDArray[np.float64],
    inv_dt: float,
    Hm: NDArray[np.float64],
) -> None:
    """A leg update's mounting block ``Hm`` (3, 2): −([u_k]× R_k − [u_{k−1}]× R_{k−1}) / Δt,
    the sensor's x and y columns."""
    ux = u[leg, 0]
    uy = u[leg, 1]
    uz = u[leg, 2]
    px = s[S_PREV_U + 3 * leg]
    py = s[S_PREV_U + 3 * leg + 1]
    pz = s[S_PREV_U + 3 * leg + 2]
    for c in range(2):
        r0 = Rws[0, c]
        r1 = Rws[1, c]
        r2 = Rws[2, c]
        q0 = s[S_PREV_R + c]
        q1 = s[S_PREV_R + 3 + c]
        q2 = s[S_PREV_R + 6 + c]
        Hm[0, c] = -((uy * r2 - uz * r1) - (py * q2 - pz * q1)) * inv_dt
        Hm[1, c] = -((uz * r0 - ux * r2) - (pz * q0 - px * q2)) * inv_dt
        Hm[2, c] = -((ux * r1 - uy * r0) - (px * q1 - py * q0)) * inv_dt


@numba.njit(cache=True, inline="always")
def _leg_noise(
    Rwb: NDArray[np.float64],
    J: NDArray[np.float64],
    ch: float,
    ck: float,
    slip2: float,
    slipz2: float,
    inv_w: float,
    Rm: NDArray[np.float64],
) -> None:
    """A leg update's noise ``Rm`` (3, 3) = (R_wb J diag(ch, ck) Jᵀ R_wbᵀ + diag(σ_s², σ_s²,
    σ_s,z²)) / w, ``J`` the leg's (3, 2) foot Jacobian (hip, knee), ``inv_w`` = 1 / trust."""
    # a = R_wb J[:, hip], b = R_wb J[:, knee] (world), each computed once.
    a0 = Rwb[0, 0] * J[0, 0] + Rwb[0, 1] * J[1, 0] + Rwb[0, 2] * J[2, 0]
    a1 = Rwb[1, 0] * J[0, 0] + Rwb[1, 1] * J[1, 0] + Rwb[1, 2] * J[2, 0]
    a2 = Rwb[2, 0] * J[0, 0] + Rwb[2, 1] * J[1, 0] + Rwb[2, 2] * J[2, 0]
    b0 = Rwb[0, 0] * J[0, 1] + Rwb[0, 1] * J[1, 1] + Rwb[0, 2] * J[2, 1]
    b1 = Rwb[1, 0] * J[0, 1] + Rwb[1, 1] * J[1, 1] + Rwb[1, 2] * J[2, 1]
    b2 = Rwb[2, 0] * J[0, 1] + Rwb[2, 1] * J[1, 1] + Rwb[2, 2] * J[2, 1]
    Rm[0, 0] = (ch * a0 * a0 + ck * b0 * b0 + slip2) * inv_w
    Rm[1, 1] = (ch * a1 * a1 + ck * b1 * b1 + slip2) * inv_w
    Rm[2, 2] = (ch * a2 * a2 + ck * b2 * b2 + slipz2) * inv_w
    v = (ch * a0 * a1 + ck * b0 * b1) * inv_w
    Rm[0, 1] = v
    Rm[1, 0] = v
    v = (ch * a0 * a2 + ck * b0 * b2) * inv_w
    Rm[0, 2] = v
    Rm[2, 0] = v
    v = (ch * a1 * a2 + ck * b1 * b2) * inv_w
    Rm[1, 2] = v
    Rm[2, 1] = v


@numba.njit(cache=True, inline="always")
def _fuse_legs(
    s: NDArray[np.float64],
    P: NDArray[np.float64],
    prm: NDArray[np.float64],
    legs: NDArray[np.float64],
    trust: NDArray[np.float64],
    dt: float,
    mx: float,
    my: float,
    mz: float,
    Rws: NDArray[np.float64],
    Rwb: NDArray[np.float64],
    Jc: NDArray[np.float64],
    u: NDArray[np.float64],
    Wf: NDArray[np.float64],
    ok: NDArray[np.bool_],
    dx: NDArray[np.float64],
    vbar: NDArray[np.float64],
    y: NDArray[np.float64],
    Rm: NDArray[np.float64],
    Hm: NDArray[np.float64],
    PHt: NDArray[np.float64],
    out: NDArray[np.float64],
    est_mu: bool,
    dr: NDArray[np.float64],
) -> tuple[int, int]:
    """Velocity updates of the standing legs, after the stance-drift test (when on; ``dr``
    (44,) its work space: statistics, displacements, verdicts, innovations, v̄); returns the
    (used, rejected) leg masks."""
    used = 0
    rejected = 0
    cq = 2.0 * prm[_P_SQ] ** 2 / (dt * dt)
    ch = prm[_P_SQH] ** 2 + cq
    ck = prm[_P_SQK] ** 2 + cq
    slip2 = prm[_P_SLIP] ** 2
    slipz2 = prm[_P_SLIPZ] ** 2
    roll = prm[_P_ROLL]
    inv_dt = 1.0 / dt
    drift_on = prm[_P_DRGATE] > 0.0
    if drift_on:
        _drift_screen(
            s, prm, legs, u, Wf, ok, trust, Rwb, roll, inv_dt, dt, mx, my, mz, vbar, y, out, dr
        )
    for leg in range(N_LEGS):
        if not (ok[leg] and s[S_PREV_OK + leg] == 1.0):
            continue
        if drift_on:
            if dr[16 + leg] == 0.0:
                rejected |= 1 << leg
                continue
            for i in range(3):
                y[i] = dr[20 + 3 * leg + i]
                vbar[i] = dr[32 + 3 * leg + i]
        else:
            _leg_innovation(s, legs, leg, u, Wf, roll, inv_dt, dt, mx, my, mz, vbar, y)
        _mounting_block(s, leg, u, Rws, inv_dt, Hm)
        _leg_noise(Rwb, Jc[leg], ch, ck, slip2, slipz2, 1.0 / trust[leg], Rm)
        nis, accepted = _leg_update(P, dx, vbar, y, Rm, Hm, prm[_P_GATE], PHt, est_mu)
        out[O_NIS + leg] = nis
        if accepted:
            used |= 1 << leg
        else:
            rejected |= 1 << leg
    return used, rejected


@numba.njit(cache=True, inline="always")
def _fuse_flat_ground(
    P: NDArray[np.float64],
    prm: NDArray[np.float64],
    trust: NDArray[np.float64],
    Rws: NDArray[np.float64],
    u: NDArray[np.float64],
    ok: NDArray[np.bool_],
    dx: NDArray[np.float64],
    h: NDArray[np.float64],
    ph: NDArray[np.float64],
    est_mu: bool,
    rejected: int,
) -> bool:
    """Height differences of the standing feet on flat ground: ``e_zᵀ(u_a − u_b) = 0``.

    With ``D = u_a − u_b``: ``H_θ = (D_y, −D_x, 0)`` and ``H_μ = H_θ R_ws`` (x, y columns).
    Feet the velocity gate rejected on this sample (bits of ``rejected``) are left out, and
    each difference passes the same χ² gate.
    """
    sig = prm[_P_FLATS] if (est_mu and prm[_P_FLATS] > 0.0) else prm[_P_FLAT]
    r_flat = sig**2
    fused = False
    for a in range(N_LEGS):
        if not ok[a] or (rejected >> a) & 1:
            continue
        for b in range(a + 1, N_LEGS):
            if not ok[b] or (rejected >> b) & 1:
                continue
            ddx = u[a, 0] - u[b, 0]
            ddy = u[a, 1] - u[b, 1]
            ddz = u[a, 2] - u[b, 2]
            h[0] = ddy
            h[1] = -ddx
            h[2] = 0.0
            h[3] = ddy * Rws[0, 0] - ddx * Rws[1, 0]
            h[4] = ddy * Rws[0, 1] - ddx * Rws[1, 1]
            w_ab = min(trust[a], trust[b])
            if _tilt_update(P, dx, h, -ddz, r_flat / w_ab, ph, est_mu, prm[_P_GATE]):
                fused = True
    return fused


@numba.njit(cache=True, inline="always")
def _freeze_mounting(P: NDArray[np.float64]) -> None:
    """Zero the mounting's cross-covariances: during the gait it is a fixed parameter whose
    variance only widens the measurement noise (see :func:`_leg_update`)."""
    for i in range(N_GAIT):
        for j in range(N_GAIT, N_ERR):
            P[i, j] = 0.0
            P[j, i] = 0.0


@numba.njit(cache=True, inline="always")
def _store_legs(
    s: NDArray[np.float64],
    Rws: NDArray[np.float64],
    u: NDArray[np.float64],
    Wf: NDArray[np.float64],
    ok: NDArray[np.bool_],
) -> None:
    for leg in range(N_LEGS):
        s[S_PREV_OK + leg] = 1.0 if ok[leg] else 0.0
        for i in range(3):
            s[S_PREV_U + 3 * leg + i] = u[leg, i]
        a = S_PREV_F + 9 * leg
        W = Wf[leg]
        for i in range(3):
            for j in range(3):
                s[a + 3 * i + j] = W[i, j]
    for i in range(3):
        for j in range(3):
            s[S_PREV_R + 3 * i + j] = Rws[i, j]


# -------------------------------------------------------------- 5. injection, conditioning
@numba.njit(cache=True, inline="always")
def _inject(
    s: NDArray[np.float64], prm: NDArray[np.float64], dx: NDArray[np.float64], dt: float
) -> None:
    """Add the error-state estimate to the nominal state (biases and delays kept in range)."""
    _left_mul_rotvec(s[S_Q : S_Q + 4], dx[0], dx[1], dx[2])
    _left_mul_rotvec(s[S_QSB : S_QSB + 4], dx[_MU], dx[_MU + 1], 0.0)
    bmax_g = 5.0 * prm[_P_BG0]
    for i in range(3):
        bmax_a = 5.0 * (prm[_P_BA0Z] if i == 2 else prm[_P_BA0])
        s[S_V + i] += dx[3 + i]
        s[S_BG + i] = min(max(s[S_BG + i] + dx[E_BG + i], -bmax_g), bmax_g)
        s[S_BA + i] = min(max(s[S_BA + i] + dx[E_BA + i], -bmax_a), bmax_a)
    dmax = prm[_P_DMAX] * dt
    s[S_DG] = min(max(s[S_DG] + dx[E_DG], 0.0), dmax)
    s[S_DA] = min(max(s[S_DA] + dx[E_DA], 0.0), dmax)


@numba.njit(cache=True, inline="always")
def _condition(P: NDArray[np.float64], prm: NDArray[np.float64], dt: float) -> None:
    """Keep P's diagonal positive and bounded (symmetry is kept by every update itself:
    the prediction is symmetrised, the corrections write mirrored pairs)."""
    tcap = max(prm[_P_TILT0] ** 2, 1.0)
    vcap = max(prm[_P_V0] ** 2, 100.0)
    dcap = max(_delay_var0(prm, dt), 1e-18)
    for i in range(N_ERR):
        if i < 3:
            cap = tcap
        elif i < E_BG:
            cap = vcap
        elif i < E_BA:
            cap = prm[_P_BG0] ** 2
        elif i < E_DG:
            cap = (prm[_P_BA0Z] if i == E_BA + 2 else prm[_P_BA0]) ** 2
        elif i < _MU:
            cap = dcap
        else:
            cap = prm[_P_MU0] ** 2
        if not (P[i, i] >= 1e-18):
            P[i, i] = 1e-18
        if P[i, i] > cap:
            scale = math.sqrt(cap / P[i, i])
            for j in range(N_ERR):
                P[i, j] *= scale
                P[j, i] *= scale


# --------------------------------------------------------------------------------- the step
@numba.njit(cache=True, inline="always")
def _sample_checks(
    s: NDArray[np.float64],
    prm: NDArray[np.float64],
    gyro: NDArray[np.float64],
    acc: NDArray[np.float64],
) -> tuple[bool, bool, bool, bool]:
    """(gyro finite, gyro stale, gyro saturated, accelerometer usable) of a sample; a stale
    sample repeats the previous finite one exactly (the chip had no new sample)."""
    gx = gyro[0]
    gy = gyro[1]
    gz = gyro[2]
    g_ok = math.isfinite(gx) and math.isfinite(gy) and math.isfinite(gz)
    g_stale = g_ok and gx == s[S_GLAST] and gy == s[S_GLAST + 1] and gz == s[S_GLAST + 2]
    grange = prm[_P_GRANGE]
    g_sat = g_ok and (abs(gx) >= grange or abs(gy) >= grange or abs(gz) >= grange)
    if g_ok:
        s[S_GLAST] = gx
        s[S_GLAST + 1] = gy
        s[S_GLAST + 2] = gz
    fx = acc[0]
    fy = acc[1]
    fz = acc[2]
    arange = prm[_P_ARANGE]
    a_fin = math.isfinite(fx) and math.isfinite(fy) and math.isfinite(fz)
    a_stale = a_fin and fx == s[S_ALAST] and fy == s[S_ALAST + 1] and fz == s[S_ALAST + 2]
    if a_fin:
        s[S_ALAST] = fx
        s[S_ALAST + 1] = fy
        s[S_ALAST + 2] = fz
    a_ok = a_fin and not a_stale and abs(fx) < arange and abs(fy) < arange and abs(fz) < arange
    return g_ok, g_stale, g_sat, a_ok


@numba.njit(cache=True, inline="always")
def _start(
    s: NDArray[np.float64],
    P: NDArray[np.float64],
    prm: NDArray[np.float64],
    geo: NDArray[np.float64],
    legs: NDArray[np.float64],
    acc: NDArray[np.float64],
    dt: float,
    M: NDArray[np.float64],
    jl: NDArray[np.float64],
    wl: NDArray[np.float64],
    pb: NDArray[np.float64],
    Jc: NDArray[np.float64],
    Rfb: NDArray[np.float64],
    u: NDArray[np.float64],
    Wf: NDArray[np.float64],
    ok: NDArray[np.bool_],
    fk_work: NDArray[np.float64],
) -> None:
    """Level the filter on this sample: attitude from the accelerometer, v = p = 0, delays at
    their priors, the legs at the sample's time stored for the next step."""
    Rws = M[0]
    Rsb = M[1]
    Rwb = M[2]
    _level(s, acc[0], acc[1], acc[2], Rsb)
    _init_cov(P, prm, dt)
    s[S_INIT] = 1.0
    s[S_DG] = prm[_P_DG0] + 0.5 * dt
    s[S_DA] = prm[_P_DA0] + 0.5 * dt
    s[S_TAU] = s[S_T] - s[S_DA]
    _frames(s, Rws, Rsb, Rwb)
    ax, ay, az = _world_accel(s, Rws, acc[0], acc[1], acc[2])
    s[S_ACC] = ax
    s[S_ACC + 1] = ay
    s[S_ACC + 2] = az - _G
    for i in range(3):
        s[S_FPREV + i] = acc[i]
        s[S_WMID + i] = s[S_GB + 1 + i]
    if _legs_at(s, s[S_TAU], jl, wl):
        _foot_vectors(
            geo, legs, jl, wl, prm[_P_WMIN], Rwb, pb, Jc, Rfb, u, Wf, ok, M[4], fk_work,
            prm[_P_ROLL] > 0.0,
        )  # fmt: skip
    else:
        for leg in range(N_LEGS):
            ok[leg] = False
    _store_legs(s, Rws, u, Wf, ok)


@numba.njit(cache=True, inline="always")
def _gap_restart(
    s: NDArray[np.float64],
    P: NDArray[np.float64],
    prm: NDArray[np.float64],
    acc: NDArray[np.float64],
    acc_ok: bool,
    wm: NDArray[np.float64],
    Rws: NDArray[np.float64],
) -> None:
    """After a step too long to integrate: :func:`_gap_reset`, then the previous world
    acceleration and specific force from this sample (when usable) and its midpoint rate."""
    _gap_reset(s, P, prm)
    if acc_ok:
        _rot(s[0:4], Rws)
        ax, ay, az = _world_accel(s, Rws, acc[0], acc[1], acc[2])
        s[S_ACC] = ax
        s[S_ACC + 1] = ay
        s[S_ACC + 2] = az - _G
        for i in range(3):
            s[S_FPREV + i] = acc[i]
    for i in range(3):
        s[S_WMID + i] = wm[i]


@numba.njit(cache=True, inline="always")
def _mounting_mode(
    s: NDArray[np.float64], P: NDArray[np.float64], prm: NDArray[np.float64], ok: NDArray[np.bool_]
) -> bool:
    """Whether the mounting is estimated on this sample (at least ``mounting_min_legs`` legs
    usable); entering the frozen mode zeroes its cross-covariances (:func:`_freeze_mounting`)."""
    n_ok = 0
    for leg in range(N_LEGS):
        n_ok += 1 if ok[leg] else 0
    est_mu = n_ok >= prm[_P_MUMIN]
    if not est_mu and s[S_MU_FROZEN] == 0.0:
        _freeze_mounting(P)
        s[S_MU_FROZEN] = 1.0
    elif est_mu:
        s[S_MU_FROZEN] = 0.0
    return est_mu


@numba.njit(cache=True, inline="always")
def _step(
    s: NDArray[np.float64],
    P: NDArray[np.float64],
    prm: NDArray[np.float64],
    geo: NDArray[np.float64],
    legs: NDArray[np.float64],
    gyro: NDArray[np.float64],
    acc: NDArray[np.float64],
    dt: float,
    joints: NDArray[np.float64],
    trust: NDArray[np.float64],
    out: NDArray[np.float64],
    M: NDArray[np.float64],
    V: NDArray[np.float64],
    jl: NDArray[np.float64],
    wl: NDArray[np.float64],
    pb: NDArray[np.float64],
    Jc: NDArray[np.float64],
    Rfb: NDArray[np.float64],
    u: NDArray[np.float64],
    Wf: NDArray[np.float64],
    ok: NDArray[np.bool_],
    fk_work: NDArray[np.float64],
    PHt: NDArray[np.float64],
    Hm: NDArray[np.float64],
    ph: NDArray[np.float64],
) -> None:
    """One IMU sample: buffer, step to the accelerometer's sample time, fuse the standing
    legs and the flat ground, write ``out``.

    Work space: ``M`` (5, 3, 3) = R_ws, R_sb, R_wb, leg noise R, FK Jacobian; ``V``
    (N_ERR + 70,) = δx, v̄, y, h, ω_mid, ω, F's sample-age columns (6), world specific force,
    the stance-drift test's work space (44);
    ``jl`` (8,), ``wl`` (4,) the legs at the step's time; ``pb``, ``u`` (4, 3); ``Jc``
    (4, 3, 2); ``Rfb``, ``Wf`` (4, 3, 3); ``fk_work`` (3, 3, 3); ``PHt`` (N_ERR, 3); ``Hm``
    (3, 2); ``ph`` (N_ERR,).
    """
    Rws = M[0]
    Rsb = M[1]
    Rwb = M[2]
    Rm = M[3]
    J3 = M[4]
    n = N_ERR
    dx = V[0:n]
    vbar = V[n : n + 3]
    y = V[n + 3 : n + 6]
    h = V[n + 6 : n + 11]
    wm = V[n + 11 : n + 14]
    w = V[n + 14 : n + 17]
    gcol = V[n + 17 : n + 23]
    fw = V[n + 23 : n + 26]
    flags = 0
    frames_ok = False
    used = 0
    rejected = 0
    for leg in range(N_LEGS):
        out[O_NIS + leg] = math.nan
        out[O_DRIFT + leg] = math.nan
    if not (math.isfinite(dt) and dt > 0.0):
        _write_out(s, P, geo, out, Rws, Rsb, Rwb, FLAG_SKIPPED, 0, 0, False)
        return
    if s[S_LN] > 0.0:
        s[S_T] += dt
    t = s[S_T]
    _push_legs(s, t, joints, trust)
    g_ok, g_stale, g_sat, acc_ok = _sample_checks(s, prm, gyro, acc)
    if g_ok and not g_stale:
        grange = prm[_P_GRANGE]
        _push_gyro(
            s,
            t,
            min(max(gyro[0], -grange), grange),
            min(max(gyro[1], -grange), grange),
            min(max(gyro[2], -grange), grange),
        )
    if g_stale:
        flags |= FLAG_GYRO_STALE
    if g_sat:
        flags |= FLAG_GYRO_SATURATED
    if not acc_ok:
        flags |= FLAG_ACC_MISSING
    if not g_ok or s[S_GN] == 0.0:
        flags |= FLAG_SKIPPED
    elif s[S_INIT] == 0.0:
        if acc_ok:
            _start(s, P, prm, geo, legs, acc, dt, M, jl, wl, pb, Jc, Rfb, u, Wf, ok, fk_work)
            flags |= FLAG_INITIALISED
            frames_ok = True
        else:
            flags |= FLAG_NOT_INITIALISED
    else:
        tau = t - s[S_DA]
        dtau = tau - s[S_TAU]
        if not (dtau > 0.0):
            flags |= FLAG_SKIPPED
        else:
            ext = 0.5 * dt
            gmx, gmy, gmz = _gyro_at(s, s[S_TAU] + 0.5 * dtau, s[S_DG], ext)
            gtx, gty, gtz = _gyro_at(s, tau, s[S_DG], ext)
            wm[0] = gmx
            wm[1] = gmy
            wm[2] = gmz
            w[0] = gmx - s[S_BG]
            w[1] = gmy - s[S_BG + 1]
            w[2] = gmz - s[S_BG + 2]
            _rot(s[S_QSB : S_QSB + 4], Rsb)
            # ω_b at τ = R_sbᵀ (ω_s − b_g), for the trunk-origin velocity of the output
            wx = gtx - s[S_BG]
            wy = gty - s[S_BG + 1]
            wz = gtz - s[S_BG + 2]
            for i in range(3):
                s[S_WB + i] = Rsb[0, i] * wx + Rsb[1, i] * wy + Rsb[2, i] * wz
            s[S_TAU] = tau
            if dtau > prm[_P_DTMAX]:
                flags |= FLAG_GAP_RESET
                _gap_restart(s, P, prm, acc, acc_ok, wm, Rws)
            else:
                fl = 0
                mx, my, mz = _predict(s, P, prm, w, wm, acc, acc_ok, g_sat, dtau, Rws, fw, gcol)
                _frames(s, Rws, Rsb, Rwb)
                wmin = prm[_P_WMIN]
                if _legs_at(s, tau, jl, wl):
                    _foot_vectors(
                        geo, legs, jl, wl, wmin, Rwb, pb, Jc, Rfb, u, Wf, ok, J3, fk_work,
                        prm[_P_ROLL] > 0.0,
                    )  # fmt: skip
                else:
                    for leg in range(N_LEGS):
                        ok[leg] = False
                for i in range(N_ERR):
                    dx[i] = 0.0
                est_mu = _mounting_mode(s, P, prm, ok)
                used, rejected = _fuse_legs(
                    s, P, prm, legs, wl, dtau, mx, my, mz, Rws, Rwb, Jc, u, Wf, ok, dx, vbar, y,
                    Rm, Hm, PHt, out, est_mu, V[n + 26 : n + 70],
                )  # fmt: skip
                if prm[_P_FLAT] > 0.0 and _fuse_flat_ground(
                    P, prm, wl, Rws, u, ok, dx, h, ph, est_mu, rejected
                ):
                    fl |= FLAG_FLAT_GROUND
                if used or (fl & FLAG_FLAT_GROUND):
                    _inject(s, prm, dx, dt)
                    # The stored foot vectors use the corrected attitude and mounting.
                    _frames(s, Rws, Rsb, Rwb)
                    for leg in range(N_LEGS):
                        if ok[leg]:
                            _world_vector(geo, Rwb, pb, Rfb, u, Wf, leg, prm[_P_ROLL] > 0.0)
                _store_legs(s, Rws, u, Wf, ok)
                _condition(P, prm, dt)
                flags |= fl
                frames_ok = True
    _write_out(s, P, geo, out, Rws, Rsb, Rwb, flags, used, rejected, frames_ok)


@numba.njit(cache=True, inline="always")
def _write_out(
    s: NDArray[np.float64],
    P: NDArray[np.float64],
    geo: NDArray[np.float64],
    out: NDArray[np.float64],
    Rws: NDArray[np.float64],
    Rsb: NDArray[np.float64],
    Rwb: NDArray[np.float64],
    flags: int,
    used: int,
    rejected: int,
    frames_ok: bool,
) -> None:
    """The output row; ``frames_ok``: ``Rws``, ``Rsb``, ``Rwb`` hold the current state's."""
    if s[S_INIT] == 0.0:
        for i in range(O_NIS):
            out[i] = math.nan
    else:
        for i in range(4):
            out[O_Q + i] = s[i]
        # q_wb = q_ws ⊗ q_sb; q_bs = q_sb*
        qw = s[0]
        qx = s[1]
        qy = s[2]
        qz = s[3]
        bw = s[S_QSB]
        bx = s[S_QSB + 1]
        by = s[S_QSB + 2]
        bz = s[S_QSB + 3]
        out[O_QB] = qw * bw - qx * bx - qy * by - qz * bz
        out[O_QB + 1] = qw * bx + qx * bw + qy * bz - qz * by
        out[O_QB + 2] = qw * by - qx * bz + qy * bw + qz * bx
        out[O_QB + 3] = qw * bz + qx * by - qy * bx + qz * bw
        out[O_QBS] = bw
        out[O_QBS + 1] = -bx
        out[O_QBS + 2] = -by
        out[O_QBS + 3] = -bz
        if not frames_ok:
            _frames(s, Rws, Rsb, Rwb)
        rx = geo[G_RIMU]
        ry = geo[G_RIMU + 1]
        rz = geo[G_RIMU + 2]
        # Trunk origin = IMU site − R_wb r_imu; its velocity − R_wb (ω_b × r_imu).
        cx = s[S_WB + 1] * rz - s[S_WB + 2] * ry
        cy = s[S_WB + 2] * rx - s[S_WB] * rz
        cz = s[S_WB] * ry - s[S_WB + 1] * rx
        for i in range(3):
            out[O_V + i] = s[S_V + i] - (Rwb[i, 0] * cx + Rwb[i, 1] * cy + Rwb[i, 2] * cz)
            out[O_P + i] = s[S_P + i] - (Rwb[i, 0] * rx + Rwb[i, 1] * ry + Rwb[i, 2] * rz)
            out[O_VI + i] = s[S_V + i]
            out[O_BG + i] = s[S_BG + i]
            out[O_BA + i] = s[S_BA + i]
        out[O_DG] = s[S_DG]
        out[O_DA] = s[S_T] - s[S_TAU]
        for i in range(N_ERR):
            out[O_PD + i] = P[i, i]
        for i in range(3):
            for j in range(3):
                out[O_PV + 3 * i + j] = P[3 + i, 3 + j]
    out[O_USED] = used
    out[O_REJ] = rejected
    out[O_FLAGS] = flags


# ``contract``: LLVM may fuse a·b + c into one FMA (one rounding instead of two; outputs move
# by ≈ 1e-10 relative, batch 13 % faster on the bench data). No other fast-math flag: the kernel
# relies on NaN and infinity tests. Batch and streaming call this same compiled function, so
# they stay bit-identical. ``_nrt=False``: no reference counting (see the module docstring);
# the arrays are the caller's and outlive the call, the views into them are plain pointers.
@numba.njit(cache=True, fastmath={"contract"}, _nrt=False)
def run_kernel(
    s: NDArray[np.float64],
    P: NDArray[np.float64],
    prm: NDArray[np.float64],
    geo: NDArray[np.float64],
    legs: NDArray[np.float64],
    gyro: NDArray[np.float64],
    acc: NDArray[np.float64],
    dt: NDArray[np.float64],
    joints: NDArray[np.float64],
    trust: NDArray[np.float64],
    out: NDArray[np.float64],
    work: NDArray[np.float64],
    ok: NDArray[np.bool_],
) -> None:
    """Run :func:`_step` over the N rows of ``gyro``/``acc``/``dt``/``joints``/``trust``,
    writing ``out`` (N, O_LEN), continuing from the state ``s`` (S_LEN,) and ``P``; ``work``
    (N_WORK,) and ``ok`` (N_LEGS,) bool are work space (written before read on every sample,
    except the foot orientations, stored in ``s`` but read only with ``foot_rolling`` > 0)."""
    M = work[_W_M : _W_M + 45].reshape((5, 3, 3))
    V = work[_W_V : _W_V + N_ERR + 70]
    jl = work[_W_JL : _W_JL + 2 * N_LEGS]
    wl = work[_W_WL : _W_WL + N_LEGS]
    pb = work[_W_PB : _W_PB + 3 * N_LEGS].reshape((N_LEGS, 3))
    Jc = work[_W_JC : _W_JC + 6 * N_LEGS].reshape((N_LEGS, 3, 2))
    Rfb = work[_W_RFB : _W_RFB + 9 * N_LEGS].reshape((N_LEGS, 3, 3))
    u = work[_W_U : _W_U + 3 * N_LEGS].reshape((N_LEGS, 3))
    Wf = work[_W_WF : _W_WF + 9 * N_LEGS].reshape((N_LEGS, 3, 3))
    fk_work = work[_W_FK : _W_FK + 27].reshape((3, 3, 3))
    PHt = work[_W_PHT : _W_PHT + 3 * N_ERR].reshape((N_ERR, 3))
    Hm = work[_W_HM : _W_HM + 6].reshape((3, 2))
    ph = work[_W_PH : _W_PH + N_ERR]
    for k in range(gyro.shape[0]):
        _step(
            s, P, prm, geo, legs, gyro[k], acc[k], dt[k], joints[k], trust[k], out[k],
            M, V, jl, wl, pb, Jc, Rfb, u, Wf, ok, fk_work, PHt, Hm, ph,
        )  # fmt: skip


# Numba's disk cache is keyed on this file alone: constants read from .layout and .params and
# the functions inlined from .kinematics and ekf_attitude.quat are frozen into the cached
# kernel. What the kernel was written for is therefore pinned here (the constants by value,
# the inlined sources by digest); a change there fails at import until this file (and with it
# the cache) is updated.
require_sources(__name__, "ad4114fd2ea8b58d", _quat_module, _kinematics_module)
_PINNED_PARAMS = (
    "gyro_noise_rad_s_sqrt_hz", "gyro_scale_sigma", "gyro_bias_rw_rad_s_sqrt_s",
    "gyro_bias_init_rad_s", "accel_noise_mps2_sqrt_hz", "accel_bias_rw_mps2_sqrt_s",
    "accel_bias_init_mps2", "accel_bias_init_z_mps2", "tilt_init_rad", "yaw_init_rad",
    "vel_init_mps", "mounting_init_rad", "mounting_min_legs", "joint_noise_rad",
    "hip_rate_noise_rad_s", "knee_rate_noise_rad_s", "foot_slip_mps", "foot_slip_z_mps",
    "foot_rolling", "flat_ground_m", "flat_ground_standing_m", "trust_min", "gate_nis",
    "drift_gate", "drift_floor_m", "drift_memory_strides", "drift_whole_stance",
    "gyro_fixed_delay_s", "accel_fixed_delay_s", "delay_fixed_sigma_s", "delay_phase_sigma",
    "delay_rw_s_sqrt_s", "delay_max_periods", "gyro_range_rad_s", "acc_range_mps2",
    "acc_missing_sigma_mps2", "dt_max_s",
)  # fmt: skip
_PINNED_LAYOUT = (16, 14, 4, 4, 13, 8, 0, 3, 6, 9, 12, 13, 14, 347, 65, 51)
_LAYOUT = (
    N_ERR, N_GAIT, N_LEGS, N_BUF, LEG_ROW, N_DRIFT, 0, 3, E_BG, E_BA, E_DG, E_DA, E_MU, S_LEN,
    O_LEN, N_LEG_PARAMS,
)  # fmt: skip
if tuple(PARAM_INDEX) != _PINNED_PARAMS or _LAYOUT != _PINNED_LAYOUT:  # pragma: no cover
    raise ImportError(
        "the legged EKF's parameters or layout changed: update estimation/legged/kernel.py "
        "(_PINNED_*), which also refreshes numba's cache"
    )
