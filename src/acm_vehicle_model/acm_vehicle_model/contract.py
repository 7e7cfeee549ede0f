"""The graph's interface, defined once: topic names, message types, frames and QoS.

Plain values only (no rclpy import); ``acm_vehicle_model.ros_io`` turns them into rclpy objects.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

# Frames (REP 103 / REP 105).
ODOM_FRAME = "odom"  # earth-fixed, z up, origin at the start position
BASE_FRAME = "base_link"  # body frame at the centre of gravity


def wheel_frame(corner: str) -> str:
    """Wheel frame: origin at the contact point, x along the wheel heading in the road plane,
    z vertical; it is rotated by the steering angle δ about z relative to base_link."""
    return f"{corner}_wheel"


def steer_joint(corner: str) -> str:
    return f"{corner}_steer_joint"


FRONT_STEER_JOINT = "front_steer"
REAR_STEER_JOINT = "rear_steer"


@dataclass(frozen=True)
class Topic:
    name: str
    type: str  # ROS interface name
    unit: str
    frame: str
    publisher: str


CLOCK = Topic("/clock", "rosgraph_msgs/msg/Clock", "s", "-", "chassis")
ODOM = Topic("/vehicle/odom", "nav_msgs/msg/Odometry", "m, rad, m/s, rad/s",
             f"{ODOM_FRAME} -> {BASE_FRAME} (twist in {BASE_FRAME})", "chassis")
IMU = Topic("/vehicle/imu", "sensor_msgs/msg/Imu", "rad/s, m/s^2", BASE_FRAME, "chassis")
FRONT_STEER_CMD = Topic("/driver/front_steer_cmd", "sensor_msgs/msg/JointState",
                        "rad (position[0] = δf)", "-", "driver")
REAR_STEER_CMD = Topic("/yaw_controller/rear_steer_cmd", "sensor_msgs/msg/JointState",
                       "rad (position[0] = δr)", "-", "yaw controller")


DIAGNOSTICS = Topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray",
                    "status of each corner module: fallback, fault, rejected/saturated/missed "
                    "commands", "-", "corner modules")
ACTIVE_CONTROLLER = Topic("/yaw_controller/active", "std_msgs/msg/String",
                          "node name of the active controller, or 'none'", "-",
                          "yaw controllers")


def controller_signals(node: str) -> Topic:
    return Topic(f"/yaw_controller/{node}/signals", "geometry_msgs/msg/Vector3Stamped",
                 "rad/s, rad (vector.x = Ψ̇des, vector.y = ΔΨ̇ = Ψ̇ − Ψ̇des, vector.z = Kalman "
                 "estimate β̂; 0 for P, which has no estimate)", BASE_FRAME, node)


def corner_state(corner: str) -> Topic:
    """One message per corner and step: the wheel's steering joint with its tire wrench."""
    return Topic(f"/corner/{corner}/state", "sensor_msgs/msg/MultiDOFJointState",
                 "m, rad, rad/s, N (joint_names[0] = <c>_steer_joint; transforms[0]: "
                 "translation = contact point, rotation = δ about z, δ = 2·atan2(q_z, q_w); "
                 "twist[0].angular.z = δ̇; wrench[0].force.y = F_y, .z = F_N in <c>_wheel)",
                 f"{BASE_FRAME} -> {wheel_frame(corner)}", f"corner_{corner}")


@dataclass(frozen=True)
class QosSpec:
    reliable: bool
    transient_local: bool
    depth: int


# Lockstep traffic must not be lost: reliable; transient-local so that a subscriber that
# matches late (discovery race at start-up) still receives what was sent before it matched;
# 1000 samples (5 s at 200 Hz) of history, so that a reader outside the lockstep (the bag
# recorder) may fall that far behind without losing a message.
LOCKSTEP_QOS = QosSpec(reliable=True, transient_local=True, depth=1000)
# Last value for late joiners (which controller is active).
LATCHED_QOS = QosSpec(reliable=True, transient_local=True, depth=1)
# /clock as rclpy's time source expects it (best-effort subscribers are compatible).
# Transient-local: a node that subscribes late (the driver at start-up) still gets the
# step it must answer; the lockstep cannot move on without that answer.
CLOCK_QOS = QosSpec(reliable=True, transient_local=True, depth=1000)
# Writer timing of those QoS in Fast DDS (heartbeat period, NACK suppression): an XML
# profile, because rmw_fastrtps takes these from the default profile only (why: in the file).
FASTDDS_PROFILE = Path(__file__).with_name("data") / "fastdds_profile.xml"
