"""The core's wire values (``acm_vehicle_model.exchange``) <-> standard ROS messages, copied field
by field (float64 to float64): graph and in-process runs compute the same bits.

The general path: the raw codecs (``codecs``) write the same bytes without building messages,
and come here for a message that does not fit their template.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Transform, Twist, Wrench
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState, MultiDOFJointState

from acm_vehicle_model.exchange import ChassisState, CornerReport, SteerCommand, WheelState
from acm_vehicle_model.geometry import Vec3, steer_angle, steer_quaternion
from acm_vehicle_model.protocol import contract

NS_PER_S = 1_000_000_000


def split_ns(ns: int) -> tuple[int, int]:
    """(sec, nanosec) of a stamp [ns]."""
    return ns // NS_PER_S, ns % NS_PER_S


def join_ns(sec: float | int, nanosec: float | int) -> int:
    """The stamp [ns] from (sec, nanosec), of a Time or of a codec's slots (inverse of
    ``split_ns``)."""
    return int(sec) * NS_PER_S + int(nanosec)


def stamp(ns: int) -> Time:
    sec, nanosec = split_ns(ns)
    return Time(sec=sec, nanosec=nanosec)


def stamp_ns(t: Time) -> int:
    return join_ns(t.sec, t.nanosec)


def step_of(t: Time, dt_ns: int) -> int:
    return round(stamp_ns(t) / dt_ns)


# --- chassis state <-> nav_msgs/Odometry ------------------------------------------------------

def fill_odometry(msg: Odometry, state: ChassisState, ns: int) -> Odometry:
    msg.header.stamp = stamp(ns)
    msg.header.frame_id = contract.ODOM_FRAME
    msg.child_frame_id = contract.BASE_FRAME
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y, p.z = state.position
    q.x, q.y, q.z, q.w = state.orientation
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    lin.x, lin.y, lin.z = state.linear_velocity
    ang.x, ang.y, ang.z = state.angular_velocity
    return msg


def chassis_state(msg: Odometry, dt_ns: int) -> ChassisState:
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    return ChassisState(
        step=step_of(msg.header.stamp, dt_ns),
        position=(p.x, p.y, p.z),
        orientation=(q.x, q.y, q.z, q.w),
        linear_velocity=(lin.x, lin.y, lin.z),
        angular_velocity=(ang.x, ang.y, ang.z),
    )


# --- steering commands <-> sensor_msgs/JointState ---------------------------------------------

def command_msg(joint: str, command: SteerCommand, dt_ns: int) -> JointState:
    msg = JointState()
    msg.header.stamp = stamp(command.step * dt_ns)
    msg.name = [joint]
    msg.position = [command.angle]
    return msg


def steer_command(msg: JointState, dt_ns: int, corner: str | None = None) -> SteerCommand:
    """The command in a JointState for ``corner`` (its own ``<c>_steer_joint`` entry where the
    message addresses the wheels one by one, ``per_wheel_msg``), else for the axle: the entry
    that names no wheel, or the mean of the wheels' where every entry names one; NaN if it
    carries no position (rejected downstream)."""
    step = step_of(msg.header.stamp, dt_ns)
    positions = [float(p) for p in msg.position]
    names = [*msg.name, *([""] * len(positions))][:len(positions)]  # unnamed: the axle's
    wheels = {n: p for n, p in zip(names, positions, strict=True) if n.endswith(_STEER_SUFFIX)}
    if corner is not None and contract.steer_joint(corner) in wheels:
        return SteerCommand(step, wheels[contract.steer_joint(corner)])
    axle = [p for n, p in zip(names, positions, strict=True)
            if n not in wheels and not n.endswith(_SPIN_SUFFIX)]
    if axle:
        return SteerCommand(step, axle[0])
    if wheels:
        return SteerCommand(step, math.fsum(wheels.values()) / len(wheels))
    return SteerCommand(step, positions[0] if positions else math.nan)


_STEER_SUFFIX = contract.steer_joint("")
_SPIN_SUFFIX = contract.spin_joint("")


def per_wheel_msg(joint: str, axle: float, corners: Sequence[str], angles: Sequence[float],
                  step: int, dt_ns: int) -> JointState:
    """A steering command that addresses each wheel of ``corners`` by its own angle, after
    the axle's ``joint`` and angle (what a reader of the axle's command takes)."""
    msg = JointState()
    msg.header.stamp = stamp(step * dt_ns)
    msg.name = [joint, *(contract.steer_joint(c) for c in corners)]
    msg.position = [float(axle), *(float(a) for a in angles)]
    return msg


# --- corner report <-> sensor_msgs/MultiDOFJointState -----------------------------------------

def corner_msg(corner: str, report: CornerReport, dt_ns: int,
               contact: Vec3 = (0.0, 0.0, 0.0),
               longitudinal: bool = False) -> MultiDOFJointState:
    """The corner's steering joint (contact point, δ about z, δ̇) with its tire wrench; the
    full corner (``longitudinal``) adds F_x and its spin joint (θ about y, Ω)."""
    msg = MultiDOFJointState()
    msg.header.stamp = stamp(report.step * dt_ns)
    msg.header.frame_id = contract.BASE_FRAME
    msg.joint_names = [contract.steer_joint(corner)]
    transform = Transform()
    transform.translation.x, transform.translation.y, transform.translation.z = contact
    q = transform.rotation
    q.x, q.y, q.z, q.w = steer_quaternion(report.steer_angle)
    twist = Twist()
    twist.angular.z = report.steer_rate
    wrench = Wrench()
    wrench.force.y = report.lateral_force
    wrench.force.z = report.normal_force
    msg.transforms, msg.twist, msg.wrench = [transform], [twist], [wrench]
    if longitudinal:
        wrench.force.x = report.longitudinal_force
        msg.joint_names.append(contract.spin_joint(corner))
        spin = Transform()
        spin.rotation.y, spin.rotation.w = spin_quaternion(report.wheel_angle)
        spin_twist = Twist()
        spin_twist.angular.y = report.wheel_speed
        msg.transforms.append(spin)
        msg.twist.append(spin_twist)
        msg.wrench.append(Wrench())
        msg.joint_names.append(contract.health_entry(corner))
        health = Transform()
        health.translation.x = float(report.health)
        health.translation.y = report.friction
        msg.transforms.append(health)
        msg.twist.append(Twist())
        msg.wrench.append(Wrench())
    return msg


def spin_quaternion(angle: float) -> tuple[float, float]:
    """(q_y, q_w) of a rotation by ``angle`` about y."""
    return math.sin(0.5 * angle), math.cos(0.5 * angle)


def corner_report(msg: MultiDOFJointState, dt_ns: int) -> CornerReport:
    q, twist, force = msg.transforms[0].rotation, msg.twist[0], msg.wrench[0].force
    report = CornerReport(step_of(msg.header.stamp, dt_ns), steer_angle((q.x, q.y, q.z, q.w)),
                          twist.angular.z, force.z, force.y)
    if len(msg.transforms) < 2 or len(msg.twist) < 2:
        return report
    spin = msg.transforms[1].rotation
    health = msg.transforms[2].translation.x if len(msg.transforms) > 2 else 0.0
    friction = msg.transforms[2].translation.y if len(msg.transforms) > 2 else math.nan
    return dataclasses.replace(report, longitudinal_force=force.x,
                               wheel_speed=msg.twist[1].angular.y,
                               wheel_angle=2.0 * math.atan2(spin.y, spin.w),
                               health=health_bits(health), friction=friction)


def health_bits(value: float) -> int:
    """The health bits of a received value (a value that is not a small whole number, from
    another publisher, reads as every bit set: the corner cannot be trusted)."""
    if math.isfinite(value) and value == int(value) and 0 <= value < 2**16:
        return int(value)
    return 2**16 - 1


# --- the full corner's driver command <-> sensor_msgs/JointState --------------------------------

def driver_msg(command: SteerCommand, left: float, right: float, requests: Sequence[float],
               dt_ns: int) -> JointState:
    """The driver's whole command with the full corner (``contract.FRONT_STEER_CMD``): the
    front axle's angle and each front wheel's (positions of ``front_steer``,
    ``fl_steer_joint``, ``fr_steer_joint``), then each corner's wheel-torque request
    (efforts of ``<c>_spin_joint``, corner order); 0 where an entry has no such value (the
    steering entries' efforts, the spin entries' positions: unused, every value finite)."""
    from acm_vehicle_model.corners import CORNERS  # corners -> numba: only when asked

    msg = JointState()
    msg.header.stamp = stamp(command.step * dt_ns)
    msg.name = [contract.FRONT_STEER_JOINT, contract.steer_joint("fl"),
                contract.steer_joint("fr"), *(contract.spin_joint(c.label) for c in CORNERS)]
    msg.position = [float(command.angle), float(left), float(right), 0.0, 0.0, 0.0, 0.0]
    msg.effort = [0.0, 0.0, 0.0, *(float(t) for t in requests)]
    return msg


def torque_change_msg(step: int, changes: Sequence[float], dt_ns: int) -> JointState:
    """A controller's torque changes (``contract.WHEEL_TORQUES``): an entry per corner
    (``<c>_spin_joint``, corner order), the change in its effort, its position 0."""
    from acm_vehicle_model.corners import CORNERS  # corners -> numba: only when asked

    msg = JointState()
    msg.header.stamp = stamp(step * dt_ns)
    msg.name = [contract.spin_joint(c.label) for c in CORNERS]
    msg.position = [0.0] * len(CORNERS)
    msg.effort = [float(t) for t in changes]
    return msg


def torque_requests(msg: JointState, dt_ns: int) -> tuple[int, tuple[float, ...]]:
    """(step, the four requests in corner order) of a JointState; a corner it names no
    effort for gets NaN (rejected downstream)."""
    from acm_vehicle_model.corners import CORNERS

    by_name = dict(zip(msg.name, msg.effort, strict=False))
    return step_of(msg.header.stamp, dt_ns), tuple(
        float(by_name.get(contract.spin_joint(c.label), math.nan)) for c in CORNERS)


# --- the multibody plant's wheel states <-> sensor_msgs/MultiDOFJointState ----------------------

def wheels_msg(wheels: Sequence[WheelState], ns: int) -> MultiDOFJointState:
    """The four wheels' contact states (``contract.WHEELS``: one entry per corner, in corner
    order), every value copied as it is; γ in ``twist[i].angular.x``."""
    from acm_vehicle_model.corners import CORNERS  # corners -> numba: only when asked

    msg = MultiDOFJointState()
    msg.header.stamp = stamp(ns)
    msg.header.frame_id = contract.ODOM_FRAME
    msg.joint_names = [contract.wheel_joint(c.label) for c in CORNERS]
    transforms, twists, wrenches = [], [], []
    for wheel in wheels:
        transform = Transform()
        p = transform.translation
        p.x, p.y, p.z = wheel.contact_point
        twist = Twist()
        twist.linear.x, twist.linear.y = wheel.contact_velocity
        twist.angular.x = wheel.inclination
        wrench = Wrench()
        wrench.force.z = wheel.vertical_load
        transforms.append(transform)
        twists.append(twist)
        wrenches.append(wrench)
    msg.transforms, msg.twist, msg.wrench = transforms, twists, wrenches
    return msg


def wheel_state(msg: MultiDOFJointState, dt_ns: int, index: int) -> WheelState:
    """Entry ``index`` (the corner's, ``int(corner)``) of a WHEELS message."""
    p, twist = msg.transforms[index].translation, msg.twist[index]
    return WheelState(step_of(msg.header.stamp, dt_ns), (p.x, p.y, p.z),
                      (twist.linear.x, twist.linear.y), msg.wrench[index].force.z,
                      twist.angular.x)


def wheel_states(msg: MultiDOFJointState, dt_ns: int) -> tuple[WheelState, ...]:
    """Every entry of a WHEELS message, in its order."""
    return tuple(wheel_state(msg, dt_ns, i) for i in range(len(msg.transforms)))
