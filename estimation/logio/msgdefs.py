"""ROS 2 message definitions (``ros2msg`` text) embedded as MCAP schemas.

Standard types are written out with their dependencies in the concatenated form ROS 2 bag
recorders store (each dependency after a line of 80 ``=`` and ``MSG: pkg/Type``), so the
logs decode in Foxglove and ``ros2 bag`` without the project installed. Field lists follow
the ROS 2 interfaces of ``sensor_msgs``, ``geometry_msgs``, ``nav_msgs`` and ``std_msgs``.

Project types (package ``trotlab_msgs``):

``ImuRaw``
    One driver read of the RM-G146: exact float64 time, sample counter, chip counts, flag
    bits (:data:`estimation.types.RAW_FLAGS`) and the chip settings.
``SeriesBlock``
    A block of rows of a series (the fast layout: physics-rate truth, and the MoCap frames'
    exact times and markers): column names, widths and dtypes, then row-major float64 data.
"""

from __future__ import annotations

__all__ = ["MSGDEFS", "msgdef"]

_SEP = "=" * 80

_TIME = "int32 sec\nuint32 nanosec\n"
_HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
_VECTOR3 = "float64 x\nfloat64 y\nfloat64 z\n"
_POINT = "float64 x\nfloat64 y\nfloat64 z\n"
_QUAT = "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
_POSE = "Point position\nQuaternion orientation\n"
_TWIST = "Vector3 linear\nVector3 angular\n"

_DEPS = {
    "builtin_interfaces/Time": _TIME,
    "std_msgs/Header": _HEADER,
    "geometry_msgs/Vector3": _VECTOR3,
    "geometry_msgs/Point": _POINT,
    "geometry_msgs/Quaternion": _QUAT,
    "geometry_msgs/Pose": _POSE,
    "geometry_msgs/Twist": _TWIST,
    "geometry_msgs/PoseWithCovariance": "Pose pose\nfloat64[36] covariance\n",
    "geometry_msgs/TwistWithCovariance": "Twist twist\nfloat64[36] covariance\n",
}

_MAIN = {
    "sensor_msgs/msg/Imu": (
        "std_msgs/Header header\n"
        "geometry_msgs/Quaternion orientation\n"
        "float64[9] orientation_covariance\n"
        "geometry_msgs/Vector3 angular_velocity\n"
        "float64[9] angular_velocity_covariance\n"
        "geometry_msgs/Vector3 linear_acceleration\n"
        "float64[9] linear_acceleration_covariance\n",
        [
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "geometry_msgs/Quaternion",
            "geometry_msgs/Vector3",
        ],
    ),
    "sensor_msgs/msg/MagneticField": (
        "std_msgs/Header header\n"
        "geometry_msgs/Vector3 magnetic_field\n"
        "float64[9] magnetic_field_covariance\n",
        ["std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Vector3"],
    ),
    "sensor_msgs/msg/Temperature": (
        "std_msgs/Header header\nfloat64 temperature\nfloat64 variance\n",
        ["std_msgs/Header", "builtin_interfaces/Time"],
    ),
    "geometry_msgs/msg/PoseStamped": (
        "std_msgs/Header header\nPose pose\n",
        [
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "geometry_msgs/Pose",
            "geometry_msgs/Point",
            "geometry_msgs/Quaternion",
        ],
    ),
    "nav_msgs/msg/Odometry": (
        "std_msgs/Header header\n"
        "string child_frame_id\n"
        "geometry_msgs/PoseWithCovariance pose\n"
        "geometry_msgs/TwistWithCovariance twist\n",
        [
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "geometry_msgs/PoseWithCovariance",
            "geometry_msgs/Pose",
            "geometry_msgs/Point",
            "geometry_msgs/Quaternion",
            "geometry_msgs/TwistWithCovariance",
            "geometry_msgs/Twist",
            "geometry_msgs/Vector3",
        ],
    ),
    "trotlab_msgs/msg/ImuRaw": (
        "# One read of the RM-G146 driver (trotlab).\n"
        "std_msgs/Header header\n"
        "float64 t_s            # exact read time on the recording clock, s\n"
        "uint32 counter         # read counter since the start\n"
        "int16[3] accel_counts  # LSM303DLH accel, 12-bit counts (register >> 4)\n"
        "int16[3] gyro_counts   # MPU-3050 gyro counts\n"
        "int16[3] mag_counts    # LSM303DLH mag X, Y, Z counts, -4096 = overflow\n"
        "int16 temp_counts      # MPU-3050 TEMP_OUT\n"
        "uint16 flags           # bits: 1 accel sat, 2 gyro sat, 4 mag overflow, 8 missing,\n"
        "                       #   16 accel stale, 32 gyro stale, 64 mag stale, 128 retried,\n"
        "                       #   256 reinit, 512 accel overrun, 1024 mag stuck,\n"
        "                       #   2048 mag missing\n"
        "uint8 series_flags     # SI sample beside it: 1 invalid, 2 saturated\n"
        "bool has_counts        # false: no chip counts were recorded for this sample\n"
        "bool has_mag\n"
        "float32 accel_range_g\n"
        "float32 accel_odr_hz\n"
        "float32 gyro_range_dps\n"
        "float32 gyro_odr_hz\n"
        "uint8 gyro_dlpf_cfg\n"
        "float32 mag_range_gauss\n"
        "float32 mag_odr_hz\n",
        ["std_msgs/Header", "builtin_interfaces/Time"],
    ),
    "sensor_msgs/msg/JointState": (
        "std_msgs/Header header\n"
        "string[] name\n"
        "float64[] position\n"
        "float64[] velocity\n"
        "float64[] effort\n",
        ["std_msgs/Header", "builtin_interfaces/Time"],
    ),
    "trotlab_msgs/msg/SeriesBlock": (
        "# Rows of a physics-rate series in one message (trotlab fast layout).\n"
        "std_msgs/Header header\n"
        "string series       # e.g. truth\n"
        "string[] columns    # field names\n"
        "uint32[] widths     # values per row of each column\n"
        "string[] dtypes     # numpy dtype of each column (f8, b1, ...)\n"
        "uint32 rows\n"
        "float64[] data      # rows x sum(widths), row-major\n",
        ["std_msgs/Header", "builtin_interfaces/Time"],
    ),
}


def msgdef(datatype: str) -> str:
    """The full ``ros2msg`` schema text of ``datatype`` (e.g. ``"sensor_msgs/msg/Imu"``)."""
    main, deps = _MAIN[datatype]
    parts = [main]
    for dep in deps:
        parts.append(f"{_SEP}\nMSG: {dep}\n{_DEPS[dep]}")
    return "\n".join(parts)


MSGDEFS: dict[str, str] = {name: msgdef(name) for name in _MAIN}
