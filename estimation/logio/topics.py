"""Topic names and message types of a trotlab log (see docs/ARCHITECTURE.md, "Log format")."""

from __future__ import annotations

__all__ = [
    "CONTROL_BLOCK",
    "CONTROL_JOINTS",
    "LEGS_BLOCK",
    "ESTIMATE_PREFIX",
    "FRAME_BODY",
    "FRAME_IMU",
    "FRAME_MOCAP",
    "FRAME_WORLD",
    "IMU",
    "IMU_MAG",
    "IMU_RAW",
    "IMU_TEMPERATURE",
    "METADATA_CHANNELS",
    "METADATA_CLOSE",
    "METADATA_INCOMPLETE",
    "METADATA_INPUT_INCOMPLETE",
    "METADATA_RUN",
    "MOCAP_MARKERS",
    "MOCAP_POSE",
    "TOPIC_TYPES",
    "TRUTH_BLOCK",
    "TRUTH_ODOM",
    "estimate_topic",
]

IMU = "/imu/data_raw"  # sensor_msgs/msg/Imu, calibrated-units SI gyro + accel, frame imu
IMU_MAG = "/imu/mag"  # sensor_msgs/msg/MagneticField, T
IMU_TEMPERATURE = "/imu/temperature"  # sensor_msgs/msg/Temperature, gyro die °C
IMU_RAW = "/imu/raw"  # trotlab_msgs/msg/ImuRaw, chip counts + flags + settings
MOCAP_POSE = "/mocap/pose"  # geometry_msgs/msg/PoseStamped, 250 Hz, frame mocap
MOCAP_MARKERS = "/mocap/markers"  # trotlab_msgs/msg/SeriesBlock: exact t, pose, markers
TRUTH_ODOM = "/truth/odom"  # nav_msgs/msg/Odometry, trunk truth (decimated for viewers)
TRUTH_BLOCK = "/truth/block"  # trotlab_msgs/msg/SeriesBlock, full physics-rate truth
CONTROL_BLOCK = "/control/block"  # trotlab_msgs/msg/SeriesBlock: servo commands, CPG phase
CONTROL_JOINTS = "/control/joint_commands"  # sensor_msgs/msg/JointState: the commands, viewers
LEGS_BLOCK = "/legs/block"  # trotlab_msgs/msg/SeriesBlock: joint encoders, foot touch sensors
ESTIMATE_PREFIX = "/estimate/"  # + name: nav_msgs/msg/Odometry per estimator

FRAME_WORLD = "world"
FRAME_IMU = "imu"
FRAME_MOCAP = "mocap"
FRAME_BODY = "base_link"

METADATA_RUN = "trotlab.run"  # scenario, seed, parameters (JSON), package versions
METADATA_CHANNELS = "trotlab.channels"  # per-series extras (joint names, raw settings, ...)
METADATA_CLOSE = "trotlab.close"  # written on a clean close: message counts, "complete"
METADATA_INCOMPLETE = "trotlab.incomplete"  # written instead when a write stops early: reason
METADATA_INPUT_INCOMPLETE = "trotlab.input_incomplete"  # made from an incomplete input: what

TOPIC_TYPES: dict[str, str] = {
    IMU: "sensor_msgs/msg/Imu",
    IMU_MAG: "sensor_msgs/msg/MagneticField",
    IMU_TEMPERATURE: "sensor_msgs/msg/Temperature",
    IMU_RAW: "trotlab_msgs/msg/ImuRaw",
    MOCAP_POSE: "geometry_msgs/msg/PoseStamped",
    MOCAP_MARKERS: "trotlab_msgs/msg/SeriesBlock",
    TRUTH_ODOM: "nav_msgs/msg/Odometry",
    TRUTH_BLOCK: "trotlab_msgs/msg/SeriesBlock",
    CONTROL_BLOCK: "trotlab_msgs/msg/SeriesBlock",
    CONTROL_JOINTS: "sensor_msgs/msg/JointState",
    LEGS_BLOCK: "trotlab_msgs/msg/SeriesBlock",
}


def estimate_topic(name: str) -> str:
    """Topic of estimator ``name`` (letters, digits, ``_``); type nav_msgs/msg/Odometry."""
    return ESTIMATE_PREFIX + name
