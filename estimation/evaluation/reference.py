"""The reference an estimate is scored against: simulator truth, or MoCap made comparable.

Truth (:func:`truth_reference`)
    Sampled at the IMU's own lag behind the truth (chip low-pass, sample-and-hold, driver
    latency; found from the gyro like the MoCap offset, :func:`imu_lag`), so that sensor delay
    is not scored as estimation error — the report aligned its MoCap the same way. On a
    compliantly mounted IMU board (simulated model variants) the reference is the trunk under
    the board (``at="mount"``, the robot's motion and what MoCap on the trunk sees); the
    board's own motion is ``at="board"``. The lags are found on the board's signals. The linear
    acceleration of the IMU in the sensor frame is ``a_s = f_s + R_sw·g_w`` (exact by the
    definition in :mod:`estimation.conventions`); with ``band_hz`` it is low-passed at physics
    rate with the MoCap reference's filter, so that "against truth" and "against MoCap" differ
    by the MoCap's own errors, not by the band.

MoCap (:func:`mocap_clock`, :func:`mocap_reference`)
    Put on the IMU clock (cross-correlation of angular rates,
    :func:`estimation.alignment.estimate_time_offset`), resampled at the IMU times and rotated
    into the sensor frame through a MoCap-body → sensor rotation ``q_sm`` (given, or fitted by
    the caller). Velocity and acceleration come from the rigid-body positions, low-passed as
    the report did (18 Hz, §6.1) and differentiated twice (:func:`mocap_kinematics_w`).

Low-pass of the MoCap positions: zero-phase Butterworth, 18 Hz (report §6.1, which does not
give the order), **4th order** (:data:`MOCAP_LOWPASS_ORDER`). Double differentiation multiplies
marker noise by (2πf)², so the stop band matters; run forward and backward (amplitude gain
``1 / (1 + (f/18 Hz)^(2n))``), a 4th-order filter keeps 0.0017 of the amplitude at 40 Hz where a
2nd-order one keeps 0.039, and passes the trot's third harmonic (15 Hz) at 0.81 where the 2nd
order passes 0.67. The same filter band-limits the truth acceleration (``band_hz``).
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from estimation import metrics
from estimation.alignment import (
    RelativeRotation,
    apply_relative_rotation,
    body_rates_from_quat,
    estimate_time_offset,
    relative_rotation_rates,
    resample_mocap,
    slerp,
)
from estimation.conventions import GRAVITY_W, quat_mul, quat_rotate_inverse
from estimation.signal import butter_lowpass, fill_gaps
from estimation.types import MocapSeries, TruthSeries

__all__ = [
    "MOCAP_LOWPASS_HZ",
    "MOCAP_LOWPASS_ORDER",
    "MOCAP_MAX_OFFSET_S",
    "TRUTH_FIELDS",
    "TRUTH_MAX_LAG_S",
    "TRUTH_POINTS",
    "Reference",
    "TimeAlignment",
    "accel_lag_s",
    "fit_mocap_rotation_rates",
    "imu_lag",
    "mocap_clock",
    "mocap_kinematics_w",
    "mocap_reference",
    "truth_fields_at_mount",
    "truth_reference",
]

FloatArray = NDArray[np.float64]

MOCAP_LOWPASS_HZ: Final = 18.0  # The report low-passed its MoCap data at 18 Hz (§6.1), Hz.
MOCAP_LOWPASS_ORDER: Final = 4  # Butterworth order of that low-pass (see the module docstring).
MOCAP_MAX_OFFSET_S: Final = 1.0  # Largest IMU–MoCap clock offset searched, s.
TRUTH_MAX_LAG_S: Final = 0.1  # Largest lag of the IMU behind the simulator truth searched, s.
# The truth fields (besides t_s) the scoring reads (imu_lag, accel_lag_s, truth_reference at
# either truth point, the speed RMSE of estimates with a velocity: the trunk's v_w_mps): a
# reader may keep only these (estimation.logio.read_log(truth_fields=...)).
TRUTH_FIELDS: Final = (
    "q_ws",
    "q_wb",
    "v_w_mps",
    "imu_specific_force_s_mps2",
    "imu_v_w_mps",
    "mount_q_ws",
    "mount_specific_force_s_mps2",
    "mount_v_w_mps",
)
# The board's own acceleration and velocity, and the trunk under a compliant board.
_BOARD_FIELDS: Final = ("imu_specific_force_s_mps2", "imu_v_w_mps")
_MOUNT_FIELDS: Final = ("mount_q_ws", "mount_specific_force_s_mps2", "mount_v_w_mps")
_MIN_FRAMES = 16  # Fewest valid MoCap frames a kinematic reference is built from.


def truth_fields_at_mount(columns: Collection[str]) -> tuple[str, ...]:
    """The :data:`TRUTH_FIELDS` that scoring at the ``"mount"`` truth point (the default)
    reads from a truth with these columns: the board's acceleration and velocity only when
    the truth has no ``mount_*`` fields (a rigid mount, where the board is the point); for
    ``read_log(truth_fields=...)``."""
    if all(f in columns for f in _MOUNT_FIELDS):
        return tuple(f for f in TRUTH_FIELDS if f not in _BOARD_FIELDS)
    return TRUTH_FIELDS


@dataclass(frozen=True)
class TimeAlignment:
    """A fitted clock offset.

    Attributes:
        offset_s: ``t_imu − t_ref`` for the same instant, s (the IMU's lag behind truth, or
            the IMU–MoCap clock offset).
        correlation: correlation of the two angular-rate norms at that offset.
    """

    offset_s: float
    correlation: float


@dataclass(frozen=True)
class Reference:
    """A reference sampled at given times.

    Attributes:
        kind: ``"truth"`` or ``"mocap"``.
        t_s: (N,) sample times on the IMU clock, s.
        q_ws: (N, 4) reference sensor → world attitude.
        accel_s_mps2: (N, 3) linear acceleration of the IMU in the sensor frame, m/s², or None.
        v_s_mps: (N, 3) velocity of the IMU in the sensor frame, m/s, or None.
    """

    kind: str
    t_s: FloatArray
    q_ws: FloatArray
    accel_s_mps2: FloatArray | None = None
    v_s_mps: FloatArray | None = None

    def attitude_at(self, t_s: ArrayLike) -> FloatArray:
        """(M, 4) reference attitude slerped at other times (NaN outside its span)."""
        return slerp(self.t_s, self.q_ws, t_s)


def imu_lag(
    t_imu_s: ArrayLike,
    gyro_rad_s: ArrayLike,
    truth: TruthSeries,
    max_offset_s: float = TRUTH_MAX_LAG_S,
) -> TimeAlignment:
    """Lag of the IMU samples behind the truth, from the gyro (as the MoCap clock offset).

    Raises:
        InputError: no lag found within ``max_offset_s`` (too short or motionless a run).
    """
    off = estimate_time_offset(t_imu_s, gyro_rad_s, truth.t_s, truth.q_ws, max_offset_s)
    return TimeAlignment(float(off.offset_s), float(off.correlation))


def accel_lag_s(
    t_imu_s: ArrayLike, accel_s_mps2: ArrayLike, truth: TruthSeries, max_lag_s: float = 0.06
) -> float:
    """Lag of the accelerometer samples behind the true specific force, s (1 ms grid).

    The gyro's lag (:func:`imu_lag`) does not hold for the accelerometer: its own output rate
    and low-pass differ, and a 50 Hz output polled at 50 Hz is held for up to one period. The
    lag maximising the correlation of all three axes (means removed) is returned.
    """
    t = np.asarray(t_imu_s, dtype=np.float64)
    acc = np.asarray(accel_s_mps2, dtype=np.float64)
    ok = np.all(np.isfinite(acc), axis=1)
    best, best_d = -math.inf, 0.0
    for d in np.arange(0.0, max_lag_s + 1e-9, 0.001):
        ref = np.stack(
            [np.interp(t[ok] - d, truth.t_s, truth.imu_specific_force_s_mps2[:, i])
             for i in range(3)], 1
        )  # fmt: skip
        c = metrics.correlation((acc[ok] - acc[ok].mean(0)).ravel(), (ref - ref.mean(0)).ravel())
        if math.isfinite(c) and c > best:
            best, best_d = c, float(d)
    return best_d


def _rows_at(t_new: FloatArray, t: FloatArray, x: FloatArray, outside: float | None) -> FloatArray:
    """Columns of ``x`` linearly interpolated at ``t_new`` (``outside`` beyond the span, or
    the edge values when None)."""
    return np.stack(
        [np.interp(t_new, t, x[:, i], left=outside, right=outside) for i in range(x.shape[1])], 1
    )


TRUTH_POINTS = ("mount", "board")  # Where on the robot a truth reference is taken.


def _truth_point(truth: TruthSeries, at: str) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(q_ws, specific force f_s, velocity v_w)`` of the truth at ``at``.

    ``"mount"``: the trunk at the IMU's nominal pose (``mount_*`` fields; the robot's motion,
    what MoCap on the trunk sees); ``"board"``: the IMU board itself (``q_ws``, ``imu_*``).
    Both are the IMU site when the IMU is rigid on the trunk (no ``mount_*`` fields).
    """
    if at not in TRUTH_POINTS:
        raise ValueError(f"truth point must be one of {TRUTH_POINTS}, got {at!r}")
    if at == "mount" and truth.mount_q_ws is not None:
        assert truth.mount_specific_force_s_mps2 is not None and truth.mount_v_w_mps is not None
        return truth.mount_q_ws, truth.mount_specific_force_s_mps2, truth.mount_v_w_mps
    v = truth.imu_v_w_mps if truth.imu_v_w_mps is not None else truth.v_w_mps
    return truth.q_ws, truth.imu_specific_force_s_mps2, v


def truth_reference(
    truth: TruthSeries,
    t_s: ArrayLike,
    *,
    delay_s: float = 0.0,
    band_hz: float | None = None,
    q_bs: ArrayLike | None = None,
    at: str = "mount",
) -> Reference:
    """Truth sampled at ``t_s − delay_s`` (linear for vectors, slerp for attitudes).

    Args:
        truth: simulator truth at physics rate.
        t_s: (N,) sample times, s.
        delay_s: lag of the sensor behind the truth (:func:`imu_lag`, :func:`accel_lag_s`), s.
        band_hz: low-pass the acceleration at physics rate first (zero phase, the MoCap
            reference's :data:`MOCAP_LOWPASS_ORDER`), Hz; None = the full band.
        q_bs: (4,) sensor → body rotation of the real chip axes; the reference attitude is then
            ``q_wb ⊗ q_bs`` instead of the nominal sensor attitude. Acceleration and velocity
            stay in the nominal sensor frame.
        at: ``"mount"`` (default): the trunk under the IMU, the robot's motion an estimator
            is after; ``"board"``: the IMU board's own motion. They differ only on a
            compliant mount (``truth.mount_*`` present).
    """
    t = np.asarray(t_s, dtype=np.float64) - delay_s
    tc = np.clip(t, truth.t_s[0], truth.t_s[-1])
    q_point, f_point, v = _truth_point(truth, at)
    # Interpolation reads only the rows around each sample time: take those rows first, so a
    # long physics-rate truth costs no whole-length temporaries (the same numbers, row by row).
    rows = _bracket_rows(truth.t_s, tc)
    t_rows = truth.t_s[rows]
    q_rows = q_point[rows]
    q_key = q_rows if q_bs is None else quat_mul(truth.q_wb[rows], np.asarray(q_bs, float))
    q_ws = slerp(t_rows, q_key, tc)
    q_ws_nominal = q_ws if q_bs is None else slerp(t_rows, q_rows, tc)
    # (A partial truth read with TRUTH_FIELDS may lack a velocity: no velocity reference.)
    fs_phys = 1.0 / float(np.median(np.diff(truth.t_s))) if band_hz is not None else 0.0
    if band_hz is not None and band_hz < 0.45 * fs_phys and len(truth) > 30:
        a_phys = f_point + quat_rotate_inverse(q_point, GRAVITY_W)
        a_rows = butter_lowpass(a_phys, fs_phys, band_hz, MOCAP_LOWPASS_ORDER)[rows]
    else:
        a_rows = f_point[rows] + quat_rotate_inverse(q_rows, GRAVITY_W)
    return Reference(
        kind="truth",
        t_s=np.asarray(t_s, dtype=np.float64),
        q_ws=q_ws,
        accel_s_mps2=_rows_at(t, t_rows, a_rows, None),
        v_s_mps=None
        if v is None
        else quat_rotate_inverse(q_ws_nominal, _rows_at(t, t_rows, v[rows], None)),
    )


def _bracket_rows(t_key: FloatArray, t_query: FloatArray) -> NDArray[np.intp]:
    """Sorted rows of ``t_key`` that linear interpolation or slerp at ``t_query`` reads (the
    two around each time, the first or last two outside the span): interpolating in those
    rows alone gives the values of the whole series bit for bit."""
    n = len(t_key)
    if n < 2 or len(t_query) == 0:
        return np.arange(min(n, 2))
    k = np.clip(np.searchsorted(t_key, t_query, side="right") - 1, 0, n - 2)
    keep = np.zeros(n, dtype=bool)
    keep[k] = True
    keep[k + 1] = True
    return np.flatnonzero(keep)


def mocap_kinematics_w(
    mocap: MocapSeries,
    cutoff_hz: float = MOCAP_LOWPASS_HZ,
    order: int = MOCAP_LOWPASS_ORDER,
) -> tuple[FloatArray, FloatArray] | None:
    """World velocity and acceleration of the MoCap body at its own frame times.

    Lost frames are bridged linearly (:func:`estimation.signal.fill_gaps`), the positions
    low-passed (zero phase) and differentiated twice by central differences.

    Returns:
        ``(v_w (M, 3) m/s, a_w (M, 3) m/s²)``, or None when fewer than 16 frames are valid or
        the cut-off is not below half the frame rate.
    """
    t = np.asarray(mocap.t_s, dtype=np.float64)
    if len(t) < 2:
        return None
    fs = 1.0 / float(np.median(np.diff(t)))
    ok = np.all(np.isfinite(mocap.p_wm_m), axis=1)
    if np.count_nonzero(ok) < _MIN_FRAMES or cutoff_hz >= 0.5 * fs:
        return None
    p = butter_lowpass(fill_gaps(mocap.p_wm_m), fs, cutoff_hz, order)
    v = np.gradient(p, t, axis=0)
    return v, np.gradient(v, t, axis=0)


def mocap_clock(
    t_imu_s: ArrayLike,
    gyro_rad_s: ArrayLike,
    mocap: MocapSeries,
    max_offset_s: float = MOCAP_MAX_OFFSET_S,
) -> TimeAlignment:
    """IMU–MoCap clock offset ``t_imu − t_mocap`` from the angular rates."""
    off = estimate_time_offset(t_imu_s, gyro_rad_s, mocap.t_s, mocap.q_wm, max_offset_s)
    return TimeAlignment(float(off.offset_s), float(off.correlation))


def fit_mocap_rotation_rates(
    t_imu_s: ArrayLike, gyro_rad_s: ArrayLike, q_wm_at_imu: ArrayLike
) -> RelativeRotation:
    """MoCap-body → sensor rotation fitted on the angular rates (independent of any estimate).

    Args:
        t_imu_s: (N,) IMU times, s.
        gyro_rad_s: (N, 3) gyro rates, rad/s.
        q_wm_at_imu: (N, 4) MoCap attitude already on the IMU clock and times.
    """
    return relative_rotation_rates(gyro_rad_s, body_rates_from_quat(t_imu_s, q_wm_at_imu))


def mocap_reference(
    t_imu_s: ArrayLike,
    mocap: MocapSeries,
    offset_s: float,
    q_sm: ArrayLike,
    *,
    kinematics: bool = True,
) -> Reference:
    """MoCap on the IMU clock, at the IMU times, in the sensor frame.

    Args:
        t_imu_s: (N,) IMU times, s.
        mocap: MoCap series on its own clock.
        offset_s: ``t_imu − t_mocap`` (:func:`mocap_clock`), s.
        q_sm: (4,) MoCap-body → sensor rotation (``q_ws = q_wm ⊗ q_sm*``).
        kinematics: also build the acceleration and velocity (:func:`mocap_kinematics_w`).

    Returns:
        :class:`Reference`; attitude and kinematics are NaN outside the MoCap span and the
        attitude also where tracking was lost (acceleration and velocity bridge lost frames).
        No acceleration or velocity (None) when not asked for or when the MoCap is too short
        or too slow to differentiate (:func:`mocap_kinematics_w`).
    """
    t = np.asarray(t_imu_s, dtype=np.float64)
    q_ws = apply_relative_rotation(resample_mocap(mocap, t, offset_s).q_wm, q_sm)
    kin = mocap_kinematics_w(mocap) if kinematics else None
    if kin is None:
        return Reference("mocap", t, q_ws)
    tm = np.asarray(mocap.t_s, dtype=np.float64) + offset_s
    a_s = quat_rotate_inverse(q_ws, _rows_at(t, tm, kin[1], np.nan))
    v_s = quat_rotate_inverse(q_ws, _rows_at(t, tm, kin[0], np.nan))
    return Reference("mocap", t, q_ws, a_s, v_s)
