"""The thin ROS layer shared by every node: QoS, parameters, message <-> core-value copies,
and the executor loop. Everything numeric stays in the pure cores; this module only copies
float64 fields, so graph and in-process runs compute the same bits.
"""

from __future__ import annotations

import math
import signal
import sys
from collections.abc import Callable
from pathlib import Path

import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState

from . import contract
from .params import ParameterError, VehicleParams, load
from .wire import ChassisState, CornerReport, SteerCommand


def qos(spec: contract.QosSpec) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=spec.depth,
        reliability=ReliabilityPolicy.RELIABLE if spec.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if spec.transient_local
                    else DurabilityPolicy.VOLATILE),
    )


def declare_vehicle_params(node: Node) -> VehicleParams:
    """Declare the common parameters (file + overrides) and load the vehicle parameters.

    ``vehicle_file`` empty = the packaged V70-like car; ``mu``, ``speed`` [m/s] and
    ``exchange_rate`` [Hz] override the file when > 0.
    """
    vehicle_file = node.declare_parameter("vehicle_file", "").value
    mu = float(node.declare_parameter("mu", 0.0).value)
    speed = float(node.declare_parameter("speed", 0.0).value)
    rate = float(node.declare_parameter("exchange_rate", 0.0).value)
    params = load(Path(vehicle_file) if vehicle_file else None)
    return params.with_overrides(
        mu=mu if mu > 0.0 else None,
        speed=speed if speed > 0.0 else None,
        exchange_rate=rate if rate > 0.0 else None,
    )


def stamp(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_ns(t: Time) -> int:
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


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


def steer_command(msg: JointState, dt_ns: int) -> SteerCommand:
    """The command in a JointState; NaN if it carries no position (rejected downstream)."""
    angle = float(msg.position[0]) if len(msg.position) > 0 else math.nan
    return SteerCommand(step_of(msg.header.stamp, dt_ns), angle)


# --- corner report <-> JointState + WrenchStamped ---------------------------------------------

def corner_msgs(corner: str, report: CornerReport, dt_ns: int) -> tuple[JointState, WrenchStamped]:
    t = stamp(report.step * dt_ns)
    joint = JointState()
    joint.header.stamp = t
    joint.header.frame_id = contract.BASE_FRAME
    joint.name = [contract.steer_joint(corner)]
    joint.position = [report.steer_angle]
    joint.velocity = [report.steer_rate]
    wrench = WrenchStamped()
    wrench.header.stamp = t
    wrench.header.frame_id = contract.wheel_frame(corner)
    wrench.wrench.force.y = report.lateral_force
    wrench.wrench.force.z = report.normal_force
    return joint, wrench


def corner_report(joint: JointState, wrench: WrenchStamped, dt_ns: int) -> CornerReport:
    return CornerReport(
        step=step_of(joint.header.stamp, dt_ns),
        steer_angle=float(joint.position[0]),
        steer_rate=float(joint.velocity[0]),
        normal_force=wrench.wrench.force.z,
        lateral_force=wrench.wrench.force.y,
    )


def body_slip_msg(beta: float, ns: int) -> Vector3Stamped:
    msg = Vector3Stamped()
    msg.header.stamp = stamp(ns)
    msg.header.frame_id = contract.BASE_FRAME
    msg.vector.x = beta
    return msg


# --- process entry -----------------------------------------------------------------------------

def run_node(factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """Create and spin a node; parameter errors exit with code 2 and one clear line.

    SIGINT and SIGTERM end the spin loop between callbacks (never inside one), then the node
    is destroyed and the context shut down, so every process leaves cleanly.
    """
    stop: list[int] = []
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    previous = {s: signal.signal(s, lambda signum, _frame: stop.append(signum))
                for s in (signal.SIGINT, signal.SIGTERM)}
    node: Node | None = None
    try:
        try:
            node = factory()
        except (ParameterError, ValueError) as exc:
            print(f"error: {exc}", file=sys.stderr, flush=True)
            return 2
        executor = _executor()
        executor.add_node(node)
        while not stop and rclpy.ok() and not getattr(node, "finished", False):
            executor.spin_once(timeout_sec=0.1)
        return int(getattr(node, "exit_code", 0))
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.try_shutdown()


def _executor() -> rclpy.executors.Executor:
    # EventsExecutor is ~2.5x faster for lockstep ping-pong than the standard executors.
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:  # pragma: no cover - older rclpy
        return rclpy.executors.SingleThreadedExecutor()
    return EventsExecutor()
