"""Typed outputs of the legged EKF: one sample (:class:`LeggedEstimate`), a batch
(:class:`LeggedResults`), both views of the kernel's output rows (:mod:`.layout`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .layout import (
    N_ERR,
    N_LEGS,
    O_BA,
    O_BG,
    O_DA,
    O_DG,
    O_DRIFT,
    O_FLAGS,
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
)

__all__ = ["LeggedEstimate", "LeggedResults"]

FloatArray = NDArray[np.float64]


class LeggedEstimate:
    """Output of one :meth:`~estimation.legged.filter.LeggedEkf.update` call (NaN before the
    filter is levelled). It describes the instant ``age_s`` before the sample's stamp.

    A read-only view of the kernel's output row for this call (the row is the estimate's own:
    the filter gives each call a new one); the fields are read from it on access, so a
    streaming update pays for the fields a caller uses only.
    """

    __slots__ = ("_o",)

    def __init__(self, row: FloatArray) -> None:
        row.flags.writeable = False
        self._o = row

    @classmethod
    def from_row(cls, o: FloatArray) -> LeggedEstimate:
        """The estimate viewing the kernel output row ``o`` (O_LEN,), which becomes read-only."""
        return cls(o)

    @property
    def q_ws(self) -> FloatArray:
        """(4,) IMU sensor → world, scalar first."""
        return self._o[O_Q : O_Q + 4]

    @property
    def q_wb(self) -> FloatArray:
        """(4,) trunk → world, ``q_ws ⊗ q_bs*`` with the estimated mounting ``q_bs``."""
        return self._o[O_QB : O_QB + 4]

    @property
    def v_w_mps(self) -> FloatArray:
        """(3,) trunk-origin velocity in the world, m/s."""
        return self._o[O_V : O_V + 3]

    @property
    def p_w_m(self) -> FloatArray:
        """(3,) trunk-origin position in the world, m (dead-reckoned: not observable)."""
        return self._o[O_P : O_P + 3]

    @property
    def v_imu_w_mps(self) -> FloatArray:
        """(3,) IMU-site velocity in the world, m/s (the filter's own state)."""
        return self._o[O_VI : O_VI + 3]

    @property
    def gyro_bias_rad_s(self) -> FloatArray:
        """(3,) gyro bias, sensor frame."""
        return self._o[O_BG : O_BG + 3]

    @property
    def accel_bias_mps2(self) -> FloatArray:
        """(3,) accelerometer bias, sensor frame."""
        return self._o[O_BA : O_BA + 3]

    @property
    def q_bs(self) -> FloatArray:
        """(4,) estimated IMU mounting sensor → trunk (nominal corrected in tilt)."""
        return self._o[O_QBS : O_QBS + 4]

    @property
    def gyro_delay_s(self) -> float:
        """Estimated age of the gyro samples behind their stamps, s."""
        return float(self._o[O_DG])

    @property
    def age_s(self) -> float:
        """How long before the sample's stamp the estimate holds (the accelerometer samples'
        estimated age at this step), s."""
        return float(self._o[O_DA])

    @property
    def cov_diag(self) -> FloatArray:
        """(16,) error-state variances: θ rad², v (m/s)², b_g, b_a, the two sample ages s², μ
        rad² (:mod:`estimation.legged.layout`)."""
        return self._o[O_PD : O_PD + N_ERR]

    @property
    def cov_v(self) -> FloatArray:
        """(3, 3) IMU-site velocity covariance, world frame, (m/s)²."""
        return self._o[O_PV : O_PV + 9].reshape(3, 3)

    @property
    def nis(self) -> FloatArray:
        """(4,) per-leg NIS (NaN where the leg was not tried)."""
        return self._o[O_NIS : O_NIS + N_LEGS]

    @property
    def drift_stat(self) -> FloatArray:
        """(4,) per-leg stance-drift statistic, NaN where not tested."""
        return self._o[O_DRIFT : O_DRIFT + N_LEGS]

    @property
    def legs_used(self) -> int:
        """Bit mask of the legs fused (bit i = leg i of the description)."""
        return int(self._o[O_USED])

    @property
    def legs_rejected(self) -> int:
        """Bit mask of the legs rejected (by the χ² gate or the stance-drift test)."""
        return int(self._o[O_REJ])

    @property
    def flags(self) -> int:
        """``FLAG_*`` bits (:mod:`estimation.legged.layout`)."""
        return int(self._o[O_FLAGS])


@dataclass(frozen=True)
class LeggedResults:
    """Batch output of :meth:`~estimation.legged.filter.LeggedEkf.run`, one row per IMU sample
    (views of one block). Row k describes the instant ``t_s[k]`` (= stamp − ``age_s[k]``)."""

    t_s: FloatArray
    """(N,) the instant each row describes, on the stamps' clock, s (NaN before levelling;
    relative to the first stamp when no stamps were given)."""
    age_s: FloatArray
    """(N,) stamp minus ``t_s``: the accelerometer samples' estimated age, s."""
    q_ws: FloatArray
    """(N, 4) IMU sensor → world."""
    q_wb: FloatArray
    """(N, 4) trunk → world."""
    v_w_mps: FloatArray
    """(N, 3) trunk-origin velocity, world, m/s."""
    p_w_m: FloatArray
    """(N, 3) trunk-origin position, world, m (dead-reckoned)."""
    v_imu_w_mps: FloatArray
    """(N, 3) IMU-site velocity, world, m/s (the filter's own state)."""
    gyro_bias_rad_s: FloatArray
    """(N, 3) gyro bias, sensor frame."""
    accel_bias_mps2: FloatArray
    """(N, 3) accelerometer bias, sensor frame."""
    q_bs: FloatArray
    """(N, 4) estimated IMU mounting sensor → trunk."""
    gyro_delay_s: FloatArray
    """(N,) estimated age of the gyro samples, s."""
    cov_diag: FloatArray
    """(N, 16) error-state variances (order of :class:`LeggedEstimate.cov_diag`)."""
    cov_v: FloatArray
    """(N, 3, 3) IMU-site velocity covariance, world frame."""
    nis: FloatArray
    """(N, 4) per-leg NIS, NaN where not tried."""
    drift_stat: FloatArray
    """(N, 4) per-leg stance-drift statistic, NaN where not tested."""
    legs_used: NDArray[np.int64]
    """(N,) bit masks of the legs fused."""
    legs_rejected: NDArray[np.int64]
    """(N,) bit masks of the legs rejected (by the χ² gate or the stance-drift test)."""
    flags: NDArray[np.int64]
    """(N,) ``FLAG_*`` bits."""

    @classmethod
    def from_rows(cls, out: FloatArray, t_stamp_s: FloatArray) -> LeggedResults:
        """The typed view of kernel output rows ``out`` (N, O_LEN) at stamps ``t_stamp_s``."""
        age = out[:, O_DA]
        return cls(
            t_s=t_stamp_s - age,
            age_s=age,
            q_ws=out[:, O_Q : O_Q + 4],
            q_wb=out[:, O_QB : O_QB + 4],
            v_w_mps=out[:, O_V : O_V + 3],
            p_w_m=out[:, O_P : O_P + 3],
            v_imu_w_mps=out[:, O_VI : O_VI + 3],
            gyro_bias_rad_s=out[:, O_BG : O_BG + 3],
            accel_bias_mps2=out[:, O_BA : O_BA + 3],
            q_bs=out[:, O_QBS : O_QBS + 4],
            gyro_delay_s=out[:, O_DG],
            cov_diag=out[:, O_PD : O_PD + N_ERR],
            cov_v=out[:, O_PV : O_PV + 9].reshape(-1, 3, 3),
            nis=out[:, O_NIS : O_NIS + N_LEGS],
            drift_stat=out[:, O_DRIFT : O_DRIFT + N_LEGS],
            legs_used=out[:, O_USED].astype(np.int64),
            legs_rejected=out[:, O_REJ].astype(np.int64),
            flags=out[:, O_FLAGS].astype(np.int64),
        )
