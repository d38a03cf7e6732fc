"""Fixed byte layouts of the log's per-sample messages (see :mod:`._cdr`)."""

from __future__ import annotations

from functools import lru_cache

from ._cdr import FixedLayout

__all__ = [
    "imu_layout",
    "mag_layout",
    "odom_layout",
    "pose_layout",
    "raw_layout",
    "temperature_layout",
]

# ImuRaw.series_flags bits: properties of the SI series written beside the counts.
SERIES_INVALID = 1
SERIES_SATURATED = 2

RAW_SETTING_FIELDS = (
    "accel_range_g",
    "accel_odr_hz",
    "gyro_range_dps",
    "gyro_odr_hz",
    "mag_range_gauss",
    "mag_odr_hz",
)


@lru_cache(maxsize=32)
def imu_layout(frame_id: str) -> FixedLayout:
    return FixedLayout(
        frame_id,
        [
            ("orientation", "f8", 4),
            ("orientation_covariance", "f8", 9),
            ("angular_velocity", "f8", 3),
            ("angular_velocity_covariance", "f8", 9),
            ("linear_acceleration", "f8", 3),
            ("linear_acceleration_covariance", "f8", 9),
        ],
    )


@lru_cache(maxsize=32)
def mag_layout(frame_id: str) -> FixedLayout:
    return FixedLayout(
        frame_id, [("magnetic_field", "f8", 3), ("magnetic_field_covariance", "f8", 9)]
    )


@lru_cache(maxsize=32)
def temperature_layout(frame_id: str) -> FixedLayout:
    return FixedLayout(frame_id, [("temperature", "f8", 1), ("variance", "f8", 1)])


@lru_cache(maxsize=32)
def pose_layout(frame_id: str) -> FixedLayout:
    return FixedLayout(frame_id, [("position", "f8", 3), ("orientation", "f8", 4)])


@lru_cache(maxsize=32)
def odom_layout(frame_id: str, child_frame_id: str) -> FixedLayout:
    return FixedLayout(
        frame_id,
        [
            ("child_frame_id", "str", child_frame_id),
            ("position", "f8", 3),
            ("orientation", "f8", 4),
            ("pose_covariance", "f8", 36),
            ("linear", "f8", 3),
            ("angular", "f8", 3),
            ("twist_covariance", "f8", 36),
        ],
    )


@lru_cache(maxsize=32)
def raw_layout(frame_id: str, flags_code: str = "u2") -> FixedLayout:
    """``trotlab_msgs/msg/ImuRaw``; ``flags_code="u1"`` is the first version (uint8 flags)."""
    return FixedLayout(
        frame_id,
        [
            ("t_s", "f8", 1),
            ("counter", "u4", 1),
            ("accel_counts", "i2", 3),
            ("gyro_counts", "i2", 3),
            ("mag_counts", "i2", 3),
            ("temp_counts", "i2", 1),
            ("flags", flags_code, 1),
            ("series_flags", "u1", 1),
            ("has_counts", "b1", 1),
            ("has_mag", "b1", 1),
            ("accel_range_g", "f4", 1),
            ("accel_odr_hz", "f4", 1),
            ("gyro_range_dps", "f4", 1),
            ("gyro_odr_hz", "f4", 1),
            ("gyro_dlpf_cfg", "u1", 1),
            ("mag_range_gauss", "f4", 1),
            ("mag_odr_hz", "f4", 1),
        ],
    )


@lru_cache(maxsize=32)
def joint_state_layout(frame_id: str, names: tuple[str, ...]) -> FixedLayout:
    """``sensor_msgs/JointState`` with constant joint names: positions only (velocity and
    effort empty)."""
    return FixedLayout(
        frame_id,
        [
            ("name", "strseq", names),
            ("position", "seq:f8", len(names)),
            ("velocity", "seq:f8", 0),
            ("effort", "seq:f8", 0),
        ],
    )
