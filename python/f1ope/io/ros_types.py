"""ROS 2 message types of the F1TENTH stack for rosbags (no ROS installation needed)."""
from __future__ import annotations

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

ACKERMANN_DRIVE = """float32 steering_angle
float32 steering_angle_velocity
float32 speed
float32 acceleration
float32 jerk
"""
ACKERMANN_DRIVE_STAMPED = """std_msgs/Header header
ackermann_msgs/msg/AckermannDrive drive
"""

SCAN = "sensor_msgs/msg/LaserScan"
ODOMETRY = "nav_msgs/msg/Odometry"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
DRIVE = "ackermann_msgs/msg/AckermannDriveStamped"
FLOAT64_ARRAY = "std_msgs/msg/Float64MultiArray"
STRING = "std_msgs/msg/String"

# Which message types each role accepts.
ROLE_TYPES = {
    "scan": (SCAN,),
    "pose": (ODOMETRY, POSE_STAMPED),
    "odom": (ODOMETRY,),
    "drive": (DRIVE,),
    "behaviour": (FLOAT64_ARRAY,),
    "episode": (STRING,),
}


def typestore():
    """The ROS 2 Humble store plus ackermann_msgs."""
    ts = get_typestore(Stores.ROS2_HUMBLE)
    types = {}
    types.update(get_types_from_msg(ACKERMANN_DRIVE, "ackermann_msgs/msg/AckermannDrive"))
    types.update(get_types_from_msg(ACKERMANN_DRIVE_STAMPED, DRIVE))
    ts.register(types)
    return ts


def normalise_type(name: str) -> str:
    """'sensor_msgs/LaserScan' or 'sensor_msgs/msg/LaserScan' -> 'sensor_msgs/msg/LaserScan'."""
    parts = name.split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else name


def stamp_ns(header) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def yaw_of(q) -> float:
    import math
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
