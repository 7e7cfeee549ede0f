"""The thin ROS layer shared by every node: QoS, parameters, message <-> core-value copies,
and the executor loop. Everything numeric stays in the pure cores; this module only copies
float64 fields, so graph and in-process runs compute the same bits.
"""

from __future__ import annotations

import math
import os
import signal
import struct
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Transform, Twist, Vector3Stamped, Wrench
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future
from sensor_msgs.msg import Imu, JointState, MultiDOFJointState

from . import contract
from .geometry import Vec3, steer_angle, steer_quaternion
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


def float_parameter(node: Node, name: str, default: float) -> float:
    """Declare a float parameter that also takes an integer (``-p speed:=25``: ROS users
    type integers, and a plain float declaration refuses them with a traceback)."""
    value = node.declare_parameter(
        name, float(default), ParameterDescriptor(dynamic_typing=True)).value
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(f"{name}: expected a number, got {value!r}")
    return float(value)


def declare_vehicle_params(node: Node) -> VehicleParams:
    """Declare the common parameters (file + overrides) and load the vehicle parameters.

    ``vehicle_file`` empty = the packaged V70-like car; ``mu``, ``speed`` [m/s] and
    ``exchange_rate`` [Hz] override the file when > 0.
    """
    vehicle_file = node.declare_parameter("vehicle_file", "").value
    mu = float_parameter(node, "mu", 0.0)
    speed = float_parameter(node, "speed", 0.0)
    rate = float_parameter(node, "exchange_rate", 0.0)
    for name, value in (("mu", mu), ("speed", speed), ("exchange_rate", rate)):
        if not math.isfinite(value) or value < 0.0:
            raise ParameterError(f"{name}: must be > 0 (or 0 = from the vehicle file), "
                                 f"got {value!r}")
    params = load(Path(vehicle_file) if vehicle_file else None)
    return params.with_overrides(
        mu=mu if mu > 0.0 else None,
        speed=speed if speed > 0.0 else None,
        exchange_rate=rate if rate > 0.0 else None,
    )


def positive_parameter(node: Node, name: str, default: float) -> float:
    """Declare a float parameter that must be finite and > 0 (ParameterError otherwise)."""
    value = float_parameter(node, name, default)
    if not math.isfinite(value) or value <= 0.0:
        raise ParameterError(f"{name}: must be a finite number > 0, got {value!r}")
    return value


class IdleWatch:
    """Ends a node that hears nothing from the graph: ``idle_timeout`` wall seconds without
    an input — from start-up (no graph ever came) or since the last one or since it found
    the graph (``touch``: the chassis is gone) — and the node exits with code 4. While it
    has had nothing yet it says every 5 s what it waits for."""

    def __init__(self, node: Node, waiting_for: str, default: float = 30.0,
                 start: bool = True) -> None:
        from rclpy.clock import Clock, ClockType

        self.node = node
        self.waiting_for = waiting_for
        self.timeout = positive_parameter(node, "idle_timeout", default)
        self.started: float | None = None
        self.last: float | None = None
        self.said = 0.0
        if start:
            self.start()
        node.create_timer(0.25, self._check, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def start(self) -> None:
        """Start the idle clock (a lifecycle node: once configured)."""
        if self.started is None:
            self.started = self.said = time.monotonic()

    def touch(self) -> None:
        self.last = time.monotonic()

    def _check(self) -> None:
        if self.started is None:
            return
        now = time.monotonic()
        since = self.last if self.last is not None else self.started
        if self.last is None and now - self.said >= 5.0:
            self.said = now
            self.node.get_logger().info(
                f"waiting for {self.waiting_for} (idle exit after {self.timeout:g} s, "
                f"{max(0.0, self.timeout - (now - self.started)):.0f} s left)")
        if now - since > self.timeout:
            what = ("the chassis is gone" if self.last is not None
                    else f"no {self.waiting_for} ever came")
            self.node.get_logger().error(
                f"no input for {self.timeout:g} s: {what}; exiting")
            self.node.exit_code = 4  # type: ignore[attr-defined]
            self.node.finished = True  # type: ignore[attr-defined]


def stamp(ns: int) -> Time:
    sec, nanosec = _split(ns)
    return Time(sec=sec, nanosec=nanosec)


def stamp_ns(t: Time) -> int:
    return _join(t.sec, t.nanosec)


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


# --- corner report <-> sensor_msgs/MultiDOFJointState -----------------------------------------

def corner_msg(corner: str, report: CornerReport, dt_ns: int,
               contact: Vec3 = (0.0, 0.0, 0.0)) -> MultiDOFJointState:
    """The corner's steering joint (contact point, δ about z, δ̇) with its tire wrench."""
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
    return msg


def corner_report(msg: MultiDOFJointState, dt_ns: int) -> CornerReport:
    q, twist, force = msg.transforms[0].rotation, msg.twist[0], msg.wrench[0].force
    return CornerReport(step_of(msg.header.stamp, dt_ns), steer_angle((q.x, q.y, q.z, q.w)),
                        twist.angular.z, force.z, force.y)


# --- process entry -----------------------------------------------------------------------------

SCHED_POLICIES = {"batch": getattr(os, "SCHED_BATCH", None), "normal": None}


def apply_scheduling() -> None:
    """``ACM_SIM_SCHED=batch`` (the launcher's default): every thread of this process, and
    those it starts afterwards (rclpy's, Fast DDS's), run as SCHED_BATCH (no privilege needed).

    Why: on a machine with fewer cores than the graph has processes, a woken thread otherwise
    preempts its waker; a node publishing to three readers was preempted by each of them in
    turn while it still held the Fast DDS shared-memory port lock, and the readers then
    blocked on that lock (py-spy: a quarter of a corner's wall time in ``Port::try_push``).
    As batch tasks the readers run when the writer is done. ``normal`` or unset: unchanged.
    """
    name = os.environ.get("ACM_SIM_SCHED", "normal") or "normal"
    if name not in SCHED_POLICIES:
        raise ParameterError(f"ACM_SIM_SCHED: {name!r} is not one of {', '.join(SCHED_POLICIES)}")
    policy = SCHED_POLICIES[name]
    if policy is not None:  # the threads imports started too (numpy's), not only this one
        for tid in os.listdir("/proc/self/task"):
            os.sched_setscheduler(int(tid), policy, os.sched_param(0))


def run_node(factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """Create and spin a node; parameter errors exit with code 2 and one clear line.

    SIGINT and SIGTERM end the spin loop between callbacks (never inside one), then the node
    is destroyed and the context shut down, so every process leaves cleanly. The executor
    spins in slices of 0.1 s (``spin_until_future_complete`` on a future nobody completes),
    not one ``spin_once`` per event: a Python loop iteration per message was a quarter of a
    node's own CPU time. A node ends by setting ``finished`` (seen within 0.1 s).
    """
    try:
        apply_scheduling()  # first: the threads rclpy and Fast DDS start inherit it
    except (ParameterError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr, flush=True)
        return 2
    from .graph_guard import enclave_args

    stop: list[int] = []
    argv = list(sys.argv if args is None else args)
    if "--enclave" not in argv and "-e" not in argv:  # an explicit enclave wins
        argv += enclave_args()
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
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
        never: Future = Future()
        while not stop and rclpy.ok() and not getattr(node, "finished", False):
            executor.spin_until_future_complete(never, timeout_sec=0.1)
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


# --- raw CDR for the hot paths -----------------------------------------------------------------

class RawCodec:
    """Serialised template of one message layout, with numeric slots at fixed byte offsets.

    Built once from a real message: each slot (an attribute path such as
    ``pose.pose.position.x``) is set to a sentinel, the message is serialised and the
    sentinel's bytes are located. ``encode`` then writes the values into a copy of the template
    (no Python message objects, no rclpy serialisation) and ``decode`` reads them back — after
    checking that every byte outside the slots matches the template (same frame ids, names and
    array lengths); a message of another layout returns ``None`` and the caller takes the
    general path. The template is the canonical CDR of the message (``canonical_bytes``:
    padding zero, no bytes after its end), so ``encode`` sends exactly what rosbags'
    ``serialize_cdr`` writes and what a stock rclpy publisher sends, padding aside: Fast CDR
    leaves that as it finds it, so ``decode`` ignores it.
    """

    _KINDS = {"d": "<d", "i": "<i", "I": "<I"}  # float64, int32, uint32

    def __init__(self, template: object, slots: list[tuple[str, str]]) -> None:
        self.msg_type = type(template)
        offsets: list[tuple[int, str]] = []
        for i, (path, kind) in enumerate(slots):
            fmt = self._KINDS[kind]
            sentinel: float | int = (
                1.0e300 * (1.0 + 1e-3 * (i + 1)) if kind == "d" else 0x3A5A5A00 + i)
            original = _get(template, path)
            _set(template, path, sentinel)
            data = canonical_bytes(template)
            _set(template, path, original)
            needle = struct.pack(fmt, sentinel)
            at = data.find(needle)
            if at < 0 or data.find(needle, at + 1) >= 0:
                raise RuntimeError(f"RawCodec: cannot locate {path} in {self.msg_type.__name__}")
            offsets.append((at, fmt))
        self.template = canonical_bytes(template)
        padding = set(cdr_padding(template))
        order = sorted(range(len(offsets)), key=lambda i: offsets[i][0])
        self._offsets = offsets
        layout, pos, gaps = "<", 0, []
        for i in order:
            at, fmt = offsets[i]
            if at > pos:
                layout += f"{at - pos}x"
                gaps.append((pos, at))
            layout += fmt[1]
            pos = at + struct.calcsize(fmt)
        if pos < len(self.template):
            gaps.append((pos, len(self.template)))
            layout += f"{len(self.template) - pos}x"
        # Bytes that must match the template: outside the slots and outside the padding.
        self._fixed = [run for start, end in gaps for run in _runs(start, end, padding)]
        self._struct = struct.Struct(layout)
        self._inverse = [order.index(i) for i in range(len(order))]
        self._packers = [(struct.Struct(fmt).pack_into, at) for at, fmt in offsets]

    def encode(self, *values: float | int) -> bytes:
        buffer = bytearray(self.template)
        for (pack_into, at), value in zip(self._packers, values, strict=True):
            pack_into(buffer, at, value)
        return bytes(buffer)

    def decode(self, data: bytes) -> tuple[float | int, ...] | None:
        template = self.template
        if len(data) != len(template):
            return None
        for start, end in self._fixed:
            if data[start:end] != template[start:end]:
                return None
        raw = self._struct.unpack(data)
        return tuple(raw[j] for j in self._inverse)


def canonical_bytes(msg: object) -> bytes:
    """``msg`` as canonical CDR: rosbags' ``serialize_cdr`` of it, byte for byte.

    rclpy's ``serialize_message`` leaves the alignment padding as it finds it and returns a
    buffer as long as rmw_fastrtps estimates, which can exceed the message (a JointState with
    empty velocity and effort: 68 bytes for 60); here the padding is zeroed and the buffer
    cut at the message's end.
    """
    from rclpy.serialization import serialize_message

    data = bytearray(serialize_message(msg))
    padding, size = _cdr_layout(msg)
    if size > len(data):
        raise RuntimeError(f"canonical_bytes: {type(msg).__name__} is {size} bytes, "
                           f"rclpy wrote {len(data)}")
    for at in padding:
        data[at] = 0
    return bytes(data[:size])


_CDR_SIZES = {"boolean": 1, "octet": 1, "char": 1, "int8": 1, "uint8": 1, "int16": 2,
              "uint16": 2, "int32": 4, "uint32": 4, "float": 4, "int64": 8, "uint64": 8,
              "double": 8}


def cdr_padding(msg: object) -> list[int]:
    """Byte offsets of the alignment padding in ``msg`` serialised as CDR."""
    return _cdr_layout(msg)[0]


def _cdr_layout(msg: object) -> tuple[list[int], int]:
    """(padding offsets, size) of ``msg`` as CDR: after the 4-byte encapsulation header,
    primitives aligned to their size, strings and sequences to their uint32 length, each
    element of an array to its own size; the message ends after its last field (no end
    padding, as both Fast CDR and rosbags write it)."""
    from rosidl_parser.definition import AbstractSequence, AbstractString, Array, BasicType

    pad: list[int] = []

    def align(pos: int, n: int) -> int:
        while (pos - 4) % n:
            pad.append(pos)
            pos += 1
        return pos

    def field(kind: object, value: Any, pos: int) -> int:
        if isinstance(kind, BasicType):
            n = _CDR_SIZES[kind.typename]
            return align(pos, n) + n
        if isinstance(kind, AbstractString):
            return align(pos, 4) + 4 + len(value.encode()) + 1
        if isinstance(kind, AbstractSequence | Array):
            if isinstance(kind, AbstractSequence):
                pos = align(pos, 4) + 4
            for element in value:
                pos = field(kind.value_type, element, pos)
            return pos
        return message(value, pos)  # a nested message

    def message(m: Any, pos: int) -> int:
        for name, kind in zip(m.__slots__, type(m).SLOT_TYPES, strict=False):
            pos = field(kind, getattr(m, name), pos)
        return pos

    return pad, message(msg, 4)


def _runs(start: int, end: int, skip: set[int]) -> list[tuple[int, int]]:
    """[start, end) without the offsets in ``skip``, as maximal (start, end) runs."""
    runs, run_start = [], start
    for at in range(start, end):
        if at in skip:
            if at > run_start:
                runs.append((run_start, at))
            run_start = at + 1
    if end > run_start:
        runs.append((run_start, end))
    return runs


def _get(obj: object, path: str) -> object:
    for part in path.split("."):
        obj = obj[int(part)] if part.isdigit() else getattr(obj, part)  # type: ignore[index]
    return obj


def _set(obj: object, path: str, value: object) -> None:
    *parents, last = path.split(".")
    for part in parents:
        obj = obj[int(part)] if part.isdigit() else getattr(obj, part)  # type: ignore[index]
    if last.isdigit():
        obj[int(last)] = value  # type: ignore[index]
    else:
        setattr(obj, last, value)


def _split(ns: int) -> tuple[int, int]:
    return ns // 1_000_000_000, ns % 1_000_000_000


def _join(sec: float | int, nanosec: float | int) -> int:
    """The stamp [ns] from (sec, nanosec), of a Time or of a codec's slots (inverse of _split)."""
    return int(sec) * 1_000_000_000 + int(nanosec)


def _stamp_slots() -> list[tuple[str, str]]:
    return [("header.stamp.sec", "i"), ("header.stamp.nanosec", "I")]


def _xyz(prefix: str) -> list[tuple[str, str]]:
    return [(f"{prefix}.{a}", "d") for a in "xyz"]


class OdometryIO:
    """ChassisState <-> serialised nav_msgs/Odometry."""

    def __init__(self) -> None:
        msg = Odometry()
        msg.header.frame_id = contract.ODOM_FRAME
        msg.child_frame_id = contract.BASE_FRAME
        self.codec = RawCodec(msg, [
            *_stamp_slots(), *_xyz("pose.pose.position"),
            *[(f"pose.pose.orientation.{a}", "d") for a in "xyzw"],
            *_xyz("twist.twist.linear"), *_xyz("twist.twist.angular")])

    def encode(self, state: ChassisState, ns: int) -> bytes:
        return self.codec.encode(*_split(ns), *state.position, *state.orientation,
                                 *state.linear_velocity, *state.angular_velocity)

    def decode(self, data: bytes, dt_ns: int) -> ChassisState:
        v = self.codec.decode(data)
        if v is None:
            from rclpy.serialization import deserialize_message
            return chassis_state(deserialize_message(data, Odometry), dt_ns)
        return ChassisState(
            step=round(_join(v[0], v[1]) / dt_ns),
            position=(float(v[2]), float(v[3]), float(v[4])),
            orientation=(float(v[5]), float(v[6]), float(v[7]), float(v[8])),
            linear_velocity=(float(v[9]), float(v[10]), float(v[11])),
            angular_velocity=(float(v[12]), float(v[13]), float(v[14])))


class CommandIO:
    """SteerCommand <-> serialised sensor_msgs/JointState (one joint, position only)."""

    def __init__(self, joint: str) -> None:
        msg = JointState(name=[joint], position=[0.0])
        self.codec = RawCodec(msg, [*_stamp_slots(), ("position.0", "d")])

    def encode(self, command: SteerCommand, dt_ns: int) -> bytes:
        return self.codec.encode(*_split(command.step * dt_ns), command.angle)

    def decode(self, data: bytes, dt_ns: int) -> SteerCommand:
        v = self.codec.decode(data)
        if v is None:  # another publisher's layout (e.g. a hand-made JointState)
            from rclpy.serialization import deserialize_message
            return steer_command(deserialize_message(data, JointState), dt_ns)
        return SteerCommand(round(_join(v[0], v[1]) / dt_ns), float(v[2]))


class CornerStateIO:
    """CornerReport <-> serialised MultiDOFJointState (``corner_msg``) of one corner (its
    joint name is part of the layout: a reader needs the codec of the corner it listens
    to); the reader gets the steering angle back as ``steer_angle_on_wire`` of the one sent."""

    def __init__(self, corner: str, contact: Vec3 = (0.0, 0.0, 0.0)) -> None:
        self.contact = contact
        self.codec = RawCodec(corner_msg(corner, CornerReport(0, 0.0, 0.0, 0.0, 0.0), 1,
                                         contact), [
            *_stamp_slots(), *_xyz("transforms.0.translation"),
            ("transforms.0.rotation.z", "d"), ("transforms.0.rotation.w", "d"),
            ("twist.0.angular.z", "d"), ("wrench.0.force.y", "d"), ("wrench.0.force.z", "d")])

    def encode(self, report: CornerReport, dt_ns: int) -> bytes:
        _, _, qz, qw = steer_quaternion(report.steer_angle)
        return self.codec.encode(*_split(report.step * dt_ns), *self.contact, qz, qw,
                                 report.steer_rate, report.lateral_force, report.normal_force)

    def decode(self, data: bytes, dt_ns: int) -> CornerReport:
        v = self.codec.decode(data)
        if v is None:  # another layout (e.g. a hand-made message): the general path
            from rclpy.serialization import deserialize_message
            return corner_report(deserialize_message(data, MultiDOFJointState), dt_ns)
        step = round(_join(v[0], v[1]) / dt_ns)
        return CornerReport(step, steer_angle((0.0, 0.0, v[5], v[6])), float(v[7]),
                            float(v[9]), float(v[8]))


class ImuIO:
    """Gyro and accelerometer <-> serialised sensor_msgs/Imu (no orientation)."""

    def __init__(self) -> None:
        msg = Imu()
        msg.header.frame_id = contract.BASE_FRAME
        msg.orientation_covariance[0] = -1.0  # orientation not provided
        self.codec = RawCodec(msg, [*_stamp_slots(), *_xyz("angular_velocity"),
                                    *_xyz("linear_acceleration")])

    def encode(self, ns: int, gyro: tuple[float, float, float],
               accel: tuple[float, float, float]) -> bytes:
        return self.codec.encode(*_split(ns), *gyro, *accel)

    def decode_yaw_rate(self, data: bytes, dt_ns: int) -> tuple[int, float]:
        v = self.codec.decode(data)
        if v is None:
            from rclpy.serialization import deserialize_message
            msg = deserialize_message(data, Imu)
            return step_of(msg.header.stamp, dt_ns), msg.angular_velocity.z
        return round(_join(v[0], v[1]) / dt_ns), float(v[4])


class Vector3IO:
    """Stamped 3-vector (the controller signals) -> serialised geometry_msgs/Vector3Stamped."""

    def __init__(self) -> None:
        msg = Vector3Stamped()
        msg.header.frame_id = contract.BASE_FRAME
        self.codec = RawCodec(msg, [*_stamp_slots(), *_xyz("vector")])

    def encode(self, ns: int, x: float, y: float = 0.0, z: float = 0.0) -> bytes:
        return self.codec.encode(*_split(ns), x, y, z)


class ClockIO:
    def __init__(self) -> None:
        from rosgraph_msgs.msg import Clock

        self.codec = RawCodec(Clock(), [("clock.sec", "i"), ("clock.nanosec", "I")])

    def encode(self, ns: int) -> bytes:
        return self.codec.encode(*_split(ns))

    def decode_ns(self, data: bytes) -> int:
        v = self.codec.decode(data)
        assert v is not None  # Clock has no variable-length field
        return _join(v[0], v[1])
