"""Array containers passed between the simulator, the hardware reader, logs and estimators.

Every container is a frozen dataclass of numpy arrays with SI units and frames in the field
names (see :mod:`estimation.conventions`). Time is ``t_s``: seconds on the recording's own
clock, shape ``(N,)``, strictly increasing. Optional channels are ``None`` when absent.
``validate()`` checks shapes and raises :class:`~estimation.errors.InputError` naming the field.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field, fields

import numpy as np
from numpy.typing import NDArray

from .errors import InputError

__all__ = [
    "RAW_FLAGS",
    "ControlSeries",
    "RAW_FLAGS_DTYPE",
    "ImuRawSeries",
    "ImuSeries",
    "LegSensorSeries",
    "MocapSeries",
    "SampleFlag",
    "TruthSeries",
    "flag_names",
    "slice_series",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


def _check(name: str, arr: np.ndarray | None, n: int, tail: tuple[int, ...], where: str) -> None:
    if arr is None:
        return
    if arr.shape != (n, *tail):
        raise InputError(
            f"field '{name}' has shape {arr.shape}, expected {(n, *tail)}",
            where=where,
        )


def _check_fields(
    series: object, shapes: tuple[tuple[str, tuple[int, ...]], ...], where: str
) -> None:
    """Check every ``(field, trailing shape)`` of ``series`` against its length N.

    Raises:
        InputError: naming the first field whose shape is not ``(N, *tail)``.
    """
    n = len(series)  # type: ignore[arg-type]
    for name, tail in shapes:
        _check(name, getattr(series, name), n, tail, where)


@dataclass(frozen=True)
class ImuSeries:
    """IMU samples in the sensor frame ``s``.

    Attributes:
        t_s: (N,) sample times, s.
        gyro_rad_s: (N, 3) angular rate, rad/s.
        accel_mps2: (N, 3) specific force, m/s² (+g up at rest).
        mag_T: (N, 3) magnetic field, tesla, or None.
        temp_C: (N,) gyro die temperature, °C, or None.
        valid: (N,) False where the sample is missing/invalid (NaN rows are also invalid).
        saturated: (N,) True where any axis hit the chip's range, or None.
    """

    t_s: FloatArray
    gyro_rad_s: FloatArray
    accel_mps2: FloatArray
    mag_T: FloatArray | None = None
    temp_C: FloatArray | None = None
    valid: BoolArray | None = None
    saturated: BoolArray | None = None

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def rate_hz(self) -> float:
        """Median sample rate, Hz."""
        return float(1.0 / np.median(np.diff(self.t_s))) if len(self) > 1 else float("nan")

    def validate(self, where: str = "ImuSeries") -> ImuSeries:
        _check_fields(
            self,
            (
                ("t_s", ()),
                ("gyro_rad_s", (3,)),
                ("accel_mps2", (3,)),
                ("mag_T", (3,)),
                ("temp_C", ()),
                ("valid", ()),
                ("saturated", ()),
            ),
            where,
        )
        return self


@dataclass(frozen=True)
class MocapSeries:
    """Rigid-body pose from motion capture, MoCap world frame, MoCap body frame ``m``.

    Attributes:
        t_s: (N,) frame times, s.
        p_wm_m: (N, 3) rigid-body position, m (NaN where tracking was lost).
        q_wm: (N, 4) rigid-body orientation (scalar first), NaN where lost.
        markers_w_m: (N, K, 3) marker positions, m, or None.
    """

    t_s: FloatArray
    p_wm_m: FloatArray
    q_wm: FloatArray
    markers_w_m: FloatArray | None = None

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def valid(self) -> BoolArray:
        return np.all(np.isfinite(self.q_wm), axis=1) & np.all(np.isfinite(self.p_wm_m), axis=1)

    def validate(self, where: str = "MocapSeries") -> MocapSeries:
        n = len(self)
        _check_fields(self, (("t_s", ()), ("p_wm_m", (3,)), ("q_wm", (4,))), where)
        if self.markers_w_m is not None and (
            self.markers_w_m.ndim != 3 or self.markers_w_m.shape[0] != n
        ):
            raise InputError(
                f"field 'markers_w_m' has shape {self.markers_w_m.shape}, expected ({n}, K, 3)",
                where=where,
            )
        return self


@dataclass(frozen=True)
class TruthSeries:
    """Ground truth of the trunk and the IMU site at physics rate (simulation only).

    Attributes:
        t_s: (N,) times, s.
        p_wb_m: (N, 3) trunk position in the world, m.
        q_wb: (N, 4) trunk orientation body→world.
        v_w_mps: (N, 3) trunk linear velocity in the world, m/s.
        omega_b_rad_s: (N, 3) trunk angular velocity in the body frame, rad/s.
        q_ws: (N, 4) IMU sensor orientation sensor→world.
        imu_gyro_s_rad_s: (N, 3) true angular rate at the IMU, sensor frame, rad/s.
        imu_specific_force_s_mps2: (N, 3) true specific force at the IMU site, sensor frame.
        imu_accel_w_mps2: (N, 3) true linear acceleration of the IMU site, world frame, m/s².
        imu_v_w_mps: (N, 3) velocity of the IMU site, world frame, m/s, or None.
        contacts: (N, 4) foot contact flags FL, FR, RL, RR, or None.
        joint_pos_rad: (N, J) joint angles, rad, or None.
        joint_names: names of the J joint columns.
        mount_q_ws: (N, 4) orientation of the trunk at the IMU's nominal pose (the mount
            point) in the nominal sensor frame, sensor→world, or None.
        mount_specific_force_s_mps2: (N, 3) specific force of the trunk at the mount point,
            nominal sensor frame, m/s², or None.
        mount_v_w_mps: (N, 3) velocity of the mount point, world frame, m/s, or None.

    The ``mount_*`` fields exist when the IMU board moves on a compliant mount (a simulated
    model variant): the ``imu_*`` fields and ``q_ws`` are then the board's motion and the
    ``mount_*`` fields the trunk's under it. Without them the IMU is rigid on the trunk and
    the two coincide.
    """

    t_s: FloatArray
    p_wb_m: FloatArray
    q_wb: FloatArray
    v_w_mps: FloatArray
    omega_b_rad_s: FloatArray
    q_ws: FloatArray
    imu_gyro_s_rad_s: FloatArray
    imu_specific_force_s_mps2: FloatArray
    imu_accel_w_mps2: FloatArray
    imu_v_w_mps: FloatArray | None = None
    contacts: BoolArray | None = None
    joint_pos_rad: FloatArray | None = None
    joint_names: tuple[str, ...] = ()
    mount_q_ws: FloatArray | None = None
    mount_specific_force_s_mps2: FloatArray | None = None
    mount_v_w_mps: FloatArray | None = None

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    def validate(self, where: str = "TruthSeries") -> TruthSeries:
        _check_fields(
            self,
            (
                ("t_s", ()),
                ("p_wb_m", (3,)),
                ("q_wb", (4,)),
                ("v_w_mps", (3,)),
                ("omega_b_rad_s", (3,)),
                ("q_ws", (4,)),
                ("imu_gyro_s_rad_s", (3,)),
                ("imu_specific_force_s_mps2", (3,)),
                ("imu_accel_w_mps2", (3,)),
                ("imu_v_w_mps", (3,)),
                ("contacts", (4,)),
                ("joint_pos_rad", (len(self.joint_names),)),
                ("mount_q_ws", (4,)),
                ("mount_specific_force_s_mps2", (3,)),
                ("mount_v_w_mps", (3,)),
            ),
            where,
        )
        return self


@dataclass(frozen=True)
class ControlSeries:
    """What a legged robot's controller sent, one row per servo frame (the command rate).

    The input of the legged-inertial filter (:mod:`estimation.legged`); logged as
    ``/control/block``. The Cheetah-cub's controller is open loop, so this is all it knows.

    Attributes:
        t_s: (M,) time each frame is sent, s (the IMU's clock).
        command_rad: (M, J) commanded servo angles, rad, columns in ``servo_names`` order.
        phase_rad: (M, L) CPG phase per leg in [0, 2π) (stance [0, π)), rad.
        amplitude: (M, L) oscillator amplitude per leg (0 standing, 1 full gait).
        servo_names: the J servo names of the command columns.
    """

    t_s: FloatArray
    command_rad: FloatArray
    phase_rad: FloatArray
    amplitude: FloatArray
    servo_names: tuple[str, ...] = ()

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    def validate(self, where: str = "ControlSeries") -> ControlSeries:
        legs = self.phase_rad.shape[1] if np.ndim(self.phase_rad) == 2 else 0
        _check_fields(
            self,
            (
                ("t_s", ()),
                ("command_rad", (len(self.servo_names),)),
                ("phase_rad", (legs,)),
                ("amplitude", (legs,)),
            ),
            where,
        )
        return self


@dataclass(frozen=True)
class LegSensorSeries:
    """Measured leg quantities of a robot that has the sensors, one row per reading.

    The Cheetah-cub has neither (RC servos, no foot sensors); a robot with joint encoders or
    the report's "further work" foot touch sensors logs them as ``/legs/block``, and the
    legged filter (:mod:`estimation.legged`) uses them in place of the commanded angles and
    beside the CPG phase.

    Attributes:
        t_s: (K,) reading times, s (the IMU's clock).
        joint_pos_rad: (K, J) measured joint angles, rad, columns in ``joint_names`` order;
            None without encoders.
        touch: (K, L) foot touch flags, 1 = in contact, 0 = not; None without touch sensors.
        joint_names: the J joint names (the robot description's servo order).
        leg_names: the L legs of the touch columns.
    """

    t_s: FloatArray
    joint_pos_rad: FloatArray | None = None
    touch: FloatArray | None = None
    joint_names: tuple[str, ...] = ()
    leg_names: tuple[str, ...] = ()

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    def validate(self, where: str = "LegSensorSeries") -> LegSensorSeries:
        _check_fields(
            self,
            (
                ("t_s", ()),
                ("joint_pos_rad", (len(self.joint_names),)),
                ("touch", (len(self.leg_names),)),
            ),
            where,
        )
        return self


class SampleFlag(enum.IntFlag):
    """Per-sample flags of raw IMU data (``ImuRawSeries.flags``, ``ImuRaw.flags`` in a log).

    One vocabulary for the simulator, the hardware reader and the logs. The values are the
    on-disk bits of the uint16 field and never change (bits 1–64 are those of the first log
    version, uint8; 128 and up came with uint16); bits 16384–32768 are free for new flags.
    """

    ACCEL_SATURATED = 1  # an accel axis at ±full scale (12-bit −2048 / +2047)
    GYRO_SATURATED = 2  # a gyro axis at −32768 / +32767
    MAG_OVERFLOW = 4  # a mag axis read −4096
    MISSING = 8  # the gyro or accel read failed / the sample was dropped (its counts are 0)
    ACCEL_STALE = 16  # no new accel sample since the previous read
    GYRO_STALE = 32  # no new gyro sample since the previous read
    MAG_STALE = 64  # no new mag sample since the previous read
    RETRIED = 128  # an I2C transfer of this read failed at first and succeeded on retry
    REINIT = 256  # a chip was re-initialised (reset + configuration) during this read
    ACCEL_OVERRUN = 512  # the accel overwrote a sample the driver had not read (ZYXOR)
    MAG_STUCK = 1024  # the mag returned the same counts for too long (stuck data)
    MAG_MISSING = 2048  # the mag read failed (its values are not a stale copy)
    GYRO_STUCK = 4096  # the gyro repeated its counts for longer than its noise allows (NaN)
    ACCEL_STUCK = 8192  # the accel repeated its counts for longer than its noise allows (NaN)


def flag_names(flags: int) -> list[str]:
    """Lower-case names of the :class:`SampleFlag` bits set in ``flags``, in bit order."""
    return [f.name.lower() for f in SampleFlag if flags & f]  # type: ignore[union-attr]


# Name → bit of every SampleFlag (the form older code and the log writer's messages use).
RAW_FLAGS: dict[str, int] = {f.name.lower(): int(f) for f in SampleFlag}  # type: ignore[union-attr]
RAW_FLAGS_DTYPE = np.uint16  # the dtype of ``ImuRawSeries.flags``


@dataclass(frozen=True)
class ImuRawSeries:
    """Raw RM-G146 chip counts as the driver read them (sim or hardware).

    Attributes:
        t_s: (N,) read times, s (same clock as the matching :class:`ImuSeries`).
        counter: (N,) uint32 read counter from the start (a gap = reads lost upstream).
        accel_counts: (N, 3) int16 LSM303DLH accel, 12-bit counts (the register value >> 4).
        gyro_counts: (N, 3) int16 MPU-3050 gyro counts.
        mag_counts: (N, 3) int16 LSM303DLH mag counts X, Y, Z (−4096 = overflow), or None.
        temp_counts: (N,) int16 MPU-3050 TEMP_OUT, or None.
        flags: (N,) uint16, bits of :class:`SampleFlag`.
        settings: chip settings of the recording (ranges, rates, register values), numbers.
    """

    t_s: FloatArray
    counter: NDArray[np.uint32]
    accel_counts: NDArray[np.int16]
    gyro_counts: NDArray[np.int16]
    mag_counts: NDArray[np.int16] | None = None
    temp_counts: NDArray[np.int16] | None = None
    flags: NDArray[np.uint16] | None = None
    settings: dict[str, float] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    def validate(self, where: str = "ImuRawSeries") -> ImuRawSeries:
        _check_fields(
            self,
            (
                ("t_s", ()),
                ("counter", ()),
                ("accel_counts", (3,)),
                ("gyro_counts", (3,)),
                ("mag_counts", (3,)),
                ("temp_counts", ()),
                ("flags", ()),
            ),
            where,
        )
        return self


def slice_series(series, index):
    """Return a copy of any series above restricted to ``index`` (slice or boolean mask)."""
    n = len(series)
    kwargs = {}
    for f in fields(series):
        value = getattr(series, f.name)
        if isinstance(value, np.ndarray) and value.shape[:1] == (n,):
            kwargs[f.name] = value[index]
        else:
            kwargs[f.name] = value
    return type(series)(**kwargs)
