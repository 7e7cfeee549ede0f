"""Raw CDR for the hot paths: the wire values <-> serialised messages without building Python
message objects, and the canonical CDR of any message with the CDR layout it rests on.

A ``RawCodec`` is the serialised template of one message layout with named numeric slots at
fixed byte offsets (``RawCodec.slots``: name, message path, offset, struct format, from the
message's CDR layout). ``decode`` gives the slots as a named tuple (``v.qz``, not ``v[5]``),
after checking that every byte outside the slots and the padding matches the template.

Fallback: a message that does not fit the template (another publisher's layout — other frame
ids, joint names, array lengths — or a longer buffer) is deserialised in full and copied by
``messages``, about ten times slower. That path is counted per codec (``RawCodec.fallbacks``)
and per process by codec name (``fallback_counts``); the first one of each codec is reported
with the reason (``report_fallbacks_to``: the node's logger in a node process, this module's
``logging`` logger otherwise). As it ends, every node process logs ``codec fallbacks: N``
(``fallback_summary``, from ``acm_ros.runtime.run_node``) into its log, ``<run dir>/<node>.log``;
a graph test (tests/acm_ros/test_canonical_cdr.py) reads it and requires N = 0.
"""

from __future__ import annotations

import logging
import math
import struct
from collections import Counter, namedtuple
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import pairwise
from typing import Any

from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu, JointState

from acm_vehicle_model.exchange import ChassisState, CornerReport, SteerCommand, WheelState
from acm_vehicle_model.geometry import Vec3, steer_angle, steer_quaternion
from acm_vehicle_model.protocol import contract

from . import messages
from .messages import join_ns, split_ns

# struct format of each CDR primitive (little endian, the encapsulation every node writes)
_FORMATS = {"boolean": "?", "octet": "B", "char": "B", "int8": "b", "uint8": "B",
            "int16": "h", "uint16": "H", "int32": "i", "uint32": "I", "float": "f",
            "int64": "q", "uint64": "Q", "double": "d"}


@dataclass(frozen=True)
class Slot:
    name: str  # the field of the decoded named tuple
    path: str  # attribute path in the message, list items by index: "transforms.0.rotation.z"
    offset: int  # in the serialised message, encapsulation header included
    format: str  # struct format, little endian


_FALLBACKS: Counter[str] = Counter()
_report: Callable[[str], None] = logging.getLogger(__name__).warning


def report_fallbacks_to(report: Callable[[str], None]) -> None:
    """Where the first fallback of each codec is reported (a node: its logger's warning)."""
    global _report
    _report = report


def fallback_counts() -> dict[str, int]:
    """Fallbacks taken in this process, by codec name."""
    return dict(_FALLBACKS)


def fallback_summary() -> str:
    """``codec fallbacks: N`` [`` (name count, ...)``]: the line a node logs when it ends."""
    detail = ", ".join(f"{name} {n}" for name, n in sorted(_FALLBACKS.items()))
    return f"codec fallbacks: {sum(_FALLBACKS.values())}" + (f" ({detail})" if detail else "")


class RawCodec:
    """Serialised template of one message layout, with named numeric slots.

    ``slots``: (name, path) of each numeric field, in wire order; offset and type come from
    the template's CDR layout. ``encode`` writes the values (positional, in slot order) into
    a copy of the template; ``decode`` reads them back as a named tuple, or returns ``None``
    for a message of another layout (``fallback`` then decodes it in full). The template is
    the canonical CDR of the message (``canonical_bytes``: padding zero, no bytes after its
    end), so ``encode`` sends exactly what rosbags' ``serialize_cdr`` writes and what a stock
    rclpy publisher sends, padding aside: Fast CDR leaves that as it finds it, so ``decode``
    ignores it.
    """

    def __init__(self, name: str, template: Any, slots: Sequence[tuple[str, str]]) -> None:
        self.name = name
        self.msg_type = type(template)
        layout = cdr_layout(template)
        self.template = canonical_bytes(template)
        table = []
        for slot, path in slots:
            at, typename = layout.fields.get(path, (-1, ""))
            if typename not in _FORMATS:
                raise RuntimeError(f"RawCodec {name}: {path!r} is not a numeric field of "
                                   f"{self.msg_type.__name__}")
            table.append(Slot(slot, path, at, "<" + _FORMATS[typename]))
        if any(b.offset < a.offset + struct.calcsize(a.format) for a, b in pairwise(table)):
            raise RuntimeError(f"RawCodec {name}: slots not in wire order")
        self.slots = tuple(table)
        values: Any = namedtuple(f"{self.msg_type.__name__}Slots",  # type: ignore[misc]
                                 [s.name for s in table])
        self.values = values  # the named tuple ``decode`` returns
        self._make = values._make
        fmt, pos, gaps = "<", 0, []
        for s in table:
            if s.offset > pos:
                fmt += f"{s.offset - pos}x"
                gaps.append((pos, s.offset))
            fmt += s.format[1]
            pos = s.offset + struct.calcsize(s.format)
        if pos < len(self.template):
            gaps.append((pos, len(self.template)))
            fmt += f"{len(self.template) - pos}x"
        self._struct = struct.Struct(fmt)
        # Bytes that must match the template: outside the slots and outside the padding.
        padding = set(layout.padding)
        self._fixed = [run for start, end in gaps for run in _runs(start, end, padding)]
        self._packers = [(struct.Struct(s.format).pack_into, s.offset) for s in table]
        self._fields = sorted((at, path) for path, (at, _) in layout.fields.items())
        self.fallbacks = 0

    def encode(self, *values: float | int) -> bytes:
        buffer = bytearray(self.template)
        for (pack_into, at), value in zip(self._packers, values, strict=True):
            pack_into(buffer, at, value)
        return bytes(buffer)

    def decode(self, data: bytes) -> Any | None:
        """The slots of ``data`` as a named tuple, or None if ``data`` does not fit."""
        template = self.template
        if len(data) != len(template):
            return None
        for start, end in self._fixed:
            if data[start:end] != template[start:end]:
                return None
        return self._make(self._struct.unpack(data))

    def fallback(self, data: bytes) -> Any:
        """``data``, which does not fit the template, deserialised in full: counted, and the
        codec's first one reported with the reason."""
        from rclpy.serialization import deserialize_message

        self.fallbacks += 1
        _FALLBACKS[self.name] += 1
        if self.fallbacks == 1:
            _report(f"raw codec {self.name}: a message does not fit its template "
                    f"({self.misfit(data)}); such messages are decoded in full (slow path), "
                    f"counted in 'codec fallbacks'")
        return deserialize_message(data, self.msg_type)

    def misfit(self, data: bytes) -> str:
        """Why ``data`` does not fit the template: its length, or the first field that
        differs."""
        template = self.template
        if len(data) != len(template):
            return f"{len(data)} bytes, the template has {len(template)}"
        for start, end in self._fixed:
            for at in range(start, end):
                if data[at] != template[at]:
                    where = [path for offset, path in self._fields if offset <= at]
                    return f"byte {at} differs, in {where[-1] if where else 'the CDR header'}"
        return "it fits"


@dataclass(frozen=True)
class CdrLayout:
    padding: list[int]  # byte offsets of the alignment padding
    size: int  # bytes, encapsulation header included, no end padding
    # path -> (offset, rosidl type name): every primitive; a string or sequence at its length
    fields: dict[str, tuple[int, str]]


def canonical_bytes(msg: object) -> bytes:
    """``msg`` as canonical CDR: rosbags' ``serialize_cdr`` of it, byte for byte.

    rclpy's ``serialize_message`` leaves the alignment padding as it finds it and returns a
    buffer as long as rmw_fastrtps estimates, which can exceed the message (a JointState with
    empty velocity and effort: 68 bytes for 60); here the padding is zeroed and the buffer
    cut at the message's end.
    """
    from rclpy.serialization import serialize_message

    data = bytearray(serialize_message(msg))
    layout = cdr_layout(msg)
    if layout.size > len(data):
        raise RuntimeError(f"canonical_bytes: {type(msg).__name__} is {layout.size} bytes, "
                           f"rclpy wrote {len(data)}")
    for at in layout.padding:
        data[at] = 0
    return bytes(data[:layout.size])


def cdr_padding(msg: object) -> list[int]:
    """Byte offsets of the alignment padding in ``msg`` serialised as CDR."""
    return cdr_layout(msg).padding


def cdr_layout(msg: object) -> CdrLayout:
    """The layout of ``msg`` as CDR: after the 4-byte encapsulation header, primitives
    aligned to their size, strings and sequences to their uint32 length, each element of an
    array to its own size; the message ends after its last field (no end padding, as both
    Fast CDR and rosbags write it)."""
    from rosidl_parser.definition import AbstractSequence, AbstractString, Array, BasicType

    pad: list[int] = []
    fields: dict[str, tuple[int, str]] = {}

    def align(pos: int, n: int) -> int:
        while (pos - 4) % n:
            pad.append(pos)
            pos += 1
        return pos

    def field(path: str, kind: object, value: Any, pos: int) -> int:
        if isinstance(kind, BasicType):
            n = struct.calcsize("<" + _FORMATS[kind.typename])
            pos = align(pos, n)
            fields[path] = (pos, kind.typename)
            return pos + n
        if isinstance(kind, AbstractString):
            pos = align(pos, 4)
            fields[path] = (pos, "string")
            return pos + 4 + len(value.encode()) + 1
        if isinstance(kind, AbstractSequence | Array):
            if isinstance(kind, AbstractSequence):
                pos = align(pos, 4)
                fields[path] = (pos, "sequence")
                pos += 4
            for i, element in enumerate(value):
                pos = field(f"{path}.{i}", kind.value_type, element, pos)
            return pos
        return message(f"{path}.", value, pos)  # a nested message

    def message(prefix: str, m: Any, pos: int) -> int:
        for name, kind in zip(m.get_fields_and_field_types(), type(m).SLOT_TYPES, strict=True):
            pos = field(prefix + name, kind, getattr(m, name), pos)
        return pos

    size = message("", msg, 4)
    return CdrLayout(pad, size, fields)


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


# --- the codecs of the graph's per-step messages -----------------------------------------------

STAMP_SLOTS = (("sec", "header.stamp.sec"), ("nanosec", "header.stamp.nanosec"))


def _step(v: Any, dt_ns: int) -> int:
    return round(join_ns(v.sec, v.nanosec) / dt_ns)


def _xyz(prefix: str, path: str) -> list[tuple[str, str]]:
    return [(f"{prefix}{a}", f"{path}.{a}") for a in "xyz"]


class OdometryIO:
    """ChassisState <-> serialised nav_msgs/Odometry."""

    SLOTS = (*STAMP_SLOTS, *_xyz("", "pose.pose.position"),
             *[(f"q{a}", f"pose.pose.orientation.{a}") for a in "xyzw"],
             *_xyz("v", "twist.twist.linear"),
             ("p", "twist.twist.angular.x"), ("q", "twist.twist.angular.y"),
             ("r", "twist.twist.angular.z"))

    def __init__(self) -> None:
        msg = Odometry()
        msg.header.frame_id = contract.ODOM_FRAME
        msg.child_frame_id = contract.BASE_FRAME
        self.codec = RawCodec("odometry", msg, self.SLOTS)

    def encode(self, state: ChassisState, ns: int) -> bytes:
        return self.codec.encode(*split_ns(ns), *state.position, *state.orientation,
                                 *state.linear_velocity, *state.angular_velocity)

    def decode(self, data: bytes, dt_ns: int) -> ChassisState:
        v = self.codec.decode(data)
        if v is None:
            return messages.chassis_state(self.codec.fallback(data), dt_ns)
        return ChassisState(step=_step(v, dt_ns), position=(v.x, v.y, v.z),
                            orientation=(v.qx, v.qy, v.qz, v.qw),
                            linear_velocity=(v.vx, v.vy, v.vz), angular_velocity=(v.p, v.q, v.r))


class CommandIO:
    """SteerCommand <-> serialised sensor_msgs/JointState: one joint for the axle (position
    only), or an entry per wheel (``encode_wheels``, ``messages.per_wheel_msg``). A reader
    for one ``corner`` gets its wheel's angle, any other the axle's (``messages.steer_command``)."""

    SLOTS = (*STAMP_SLOTS, ("angle", "position.0"))
    WHEEL_SLOTS = (*STAMP_SLOTS, ("angle", "position.0"), ("left", "position.1"),
                   ("right", "position.2"))

    def __init__(self, joint: str, corner: str | None = None,
                 wheels: tuple[str, str] | None = None) -> None:
        msg = JointState(name=[joint], position=[0.0])
        self.codec = RawCodec(f"command[{joint}]", msg, self.SLOTS)
        self.corner = corner
        # The axle's two wheels (left, right) addressed one by one: a second layout; the
        # front's also in the full corner's driver command (``DriverCommandIO``), a third.
        self.wheels = wheels
        self.wheel_codec = None if wheels is None else RawCodec(
            f"command[{joint},{','.join(wheels)}]",
            messages.per_wheel_msg(joint, 0.0, wheels, (0.0, 0.0), 0, 1), self.WHEEL_SLOTS)
        self.driver = DriverCommandIO() if wheels == ("fl", "fr") else None

    def encode(self, command: SteerCommand, dt_ns: int) -> bytes:
        return self.codec.encode(*split_ns(command.step * dt_ns), command.angle)

    def encode_wheels(self, command: SteerCommand, left: float, right: float,
                      dt_ns: int) -> bytes:
        """The axle's ``command`` with its wheels' own angles (``wheels``)."""
        assert self.wheel_codec is not None, "CommandIO: no wheels given"
        return self.wheel_codec.encode(*split_ns(command.step * dt_ns), command.angle, left,
                                       right)

    def decode(self, data: bytes, dt_ns: int) -> SteerCommand:
        v = self.codec.decode(data)
        if v is not None:
            return SteerCommand(_step(v, dt_ns), v.angle)
        w = self.wheel_codec.decode(data) if self.wheel_codec is not None else None
        if w is None and self.driver is not None:
            w = self.driver.codec.decode(data)
        if w is not None and self.wheels is not None:
            angle = (w.angle if self.corner not in self.wheels
                     else w.left if self.corner == self.wheels[0] else w.right)
            return SteerCommand(_step(w, dt_ns), angle)
        # another publisher's layout (e.g. a hand-made JointState)
        return messages.steer_command(self.codec.fallback(data), dt_ns, self.corner)


class CornerStateIO:
    """CornerReport <-> serialised MultiDOFJointState (``messages.corner_msg``) of one corner
    (its joint name is part of the layout: a reader needs the codec of the corner it listens
    to); the reader gets the steering angle back as ``steer_angle_on_wire`` of the one sent."""

    SLOTS = (*STAMP_SLOTS, *_xyz("contact_", "transforms.0.translation"),
             ("qz", "transforms.0.rotation.z"), ("qw", "transforms.0.rotation.w"),
             ("steer_rate", "twist.0.angular.z"), ("lateral_force", "wrench.0.force.y"),
             ("normal_force", "wrench.0.force.z"))
    # The full corner's (wire order): the spin joint's angle (quaternion about y) and rate,
    # F_x, the health bits and the friction estimate (the third entry's translation.x, .y).
    FULL_SLOTS = (*STAMP_SLOTS, *_xyz("contact_", "transforms.0.translation"),
                  ("qz", "transforms.0.rotation.z"), ("qw", "transforms.0.rotation.w"),
                  ("spin_qy", "transforms.1.rotation.y"), ("spin_qw", "transforms.1.rotation.w"),
                  ("health", "transforms.2.translation.x"),
                  ("friction", "transforms.2.translation.y"), ("steer_rate", "twist.0.angular.z"),
                  ("wheel_speed", "twist.1.angular.y"), ("longitudinal_force", "wrench.0.force.x"),
                  ("lateral_force", "wrench.0.force.y"), ("normal_force", "wrench.0.force.z"))

    def __init__(self, corner: str, contact: Vec3 = (0.0, 0.0, 0.0),
                 longitudinal: bool = False) -> None:
        self.contact = contact
        self.longitudinal = longitudinal
        template = messages.corner_msg(corner, CornerReport(0, 0.0, 0.0, 0.0, 0.0), 1, contact,
                                       longitudinal)
        self.codec = RawCodec(f"corner_state[{corner}]", template,
                              self.FULL_SLOTS if longitudinal else self.SLOTS)

    def encode(self, report: CornerReport, dt_ns: int) -> bytes:
        _, _, qz, qw = steer_quaternion(report.steer_angle)
        stamp = split_ns(report.step * dt_ns)
        if self.longitudinal:
            return self.codec.encode(
                *stamp, *self.contact, qz, qw, *messages.spin_quaternion(report.wheel_angle),
                float(report.health), report.friction, report.steer_rate, report.wheel_speed,
                report.longitudinal_force, report.lateral_force, report.normal_force)
        return self.codec.encode(*stamp, *self.contact, qz, qw, report.steer_rate,
                                 report.lateral_force, report.normal_force)

    def decode(self, data: bytes, dt_ns: int) -> CornerReport:
        v = self.codec.decode(data)
        if v is None:  # another layout (e.g. a hand-made message): the general path
            return messages.corner_report(self.codec.fallback(data), dt_ns)
        if not self.longitudinal:
            return CornerReport(_step(v, dt_ns), steer_angle((0.0, 0.0, v.qz, v.qw)),
                                v.steer_rate, v.normal_force, v.lateral_force)
        # one constructor call: dataclasses.replace would cost more than the decode
        return CornerReport(_step(v, dt_ns), steer_angle((0.0, 0.0, v.qz, v.qw)),
                            v.steer_rate, v.normal_force, v.lateral_force,
                            v.longitudinal_force, v.wheel_speed,
                            2.0 * math.atan2(v.spin_qy, v.spin_qw), messages.health_bits(v.health),
                            v.friction)


class DriverCommandIO:
    """The full corner's driver command <-> serialised sensor_msgs/JointState
    (``messages.driver_msg``: the front's angles and the four wheel-torque requests, one
    message on ``contract.FRONT_STEER_CMD``); ``CommandIO`` reads its angles."""

    SLOTS = (*STAMP_SLOTS, ("angle", "position.0"), ("left", "position.1"),
             ("right", "position.2"), *[(f"effort_{i}", f"effort.{3 + i}") for i in range(4)])

    def __init__(self) -> None:
        self.codec = RawCodec("driver_command", messages.driver_msg(
            SteerCommand(0, 0.0), 0.0, 0.0, (0.0,) * 4, 1), self.SLOTS)

    def encode(self, command: SteerCommand, left: float, right: float,
               requests: Sequence[float], dt_ns: int) -> bytes:
        return self.codec.encode(*split_ns(command.step * dt_ns), command.angle, left, right,
                                 *requests)

    def decode_torques(self, data: bytes, dt_ns: int) -> tuple[int, tuple[float, ...]]:
        """(step, the wheel-torque requests in corner order)."""
        v = self.codec.decode(data)
        if v is None:  # another publisher's layout: by joint name
            return messages.torque_requests(self.codec.fallback(data), dt_ns)
        return _step(v, dt_ns), (v.effort_0, v.effort_1, v.effort_2, v.effort_3)


class TorqueChangeIO:
    """A controller's four torque changes <-> serialised sensor_msgs/JointState
    (``messages.torque_change_msg``, ``contract.WHEEL_TORQUES``)."""

    SLOTS = (*STAMP_SLOTS, *[(f"effort_{i}", f"effort.{i}") for i in range(4)])

    def __init__(self) -> None:
        self.codec = RawCodec("wheel_torques", messages.torque_change_msg(0, (0.0,) * 4, 1),
                              self.SLOTS)

    def encode(self, step: int, changes: Sequence[float], dt_ns: int) -> bytes:
        return self.codec.encode(*split_ns(step * dt_ns), *changes)

    def decode(self, data: bytes, dt_ns: int) -> tuple[int, tuple[float, ...]]:
        """(step, the changes in corner order; NaN for a corner another layout leaves out)."""
        v = self.codec.decode(data)
        if v is None:
            return messages.torque_requests(self.codec.fallback(data), dt_ns)
        return _step(v, dt_ns), (v.effort_0, v.effort_1, v.effort_2, v.effort_3)


class WheelsIO:
    """The multibody plant's four WheelState <-> serialised MultiDOFJointState
    (``messages.wheels_msg``, ``contract.WHEELS``): every value a float64 slot, γ in
    ``twist[i].angular.x``, so a corner reads back the very floats the plant gave."""

    N_WHEELS = 4
    SLOTS = (*STAMP_SLOTS,
             *[(f"{a}_{i}", f"transforms.{i}.translation.{a}") for i in range(N_WHEELS)
               for a in "xyz"],
             *[s for i in range(N_WHEELS) for s in (
                 (f"vx_{i}", f"twist.{i}.linear.x"), (f"vy_{i}", f"twist.{i}.linear.y"),
                 (f"inclination_{i}", f"twist.{i}.angular.x"))],
             *[(f"load_{i}", f"wrench.{i}.force.z") for i in range(N_WHEELS)])

    def __init__(self) -> None:
        zero = WheelState(0, (0.0, 0.0, 0.0), (0.0, 0.0), 0.0, 0.0)
        template = messages.wheels_msg([zero] * self.N_WHEELS, 0)
        self.codec = RawCodec("wheels", template, self.SLOTS)

    def encode(self, wheels: Sequence[WheelState], ns: int) -> bytes:
        values: list[float | int] = [*split_ns(ns)]
        for w in wheels:
            values += w.contact_point
        for w in wheels:
            values += (*w.contact_velocity, w.inclination)
        values += [w.vertical_load for w in wheels]
        return self.codec.encode(*values)

    def decode(self, data: bytes, dt_ns: int, index: int) -> WheelState:
        """Entry ``index`` (the corner's, ``int(corner)``) of ``data``."""
        v = self.codec.decode(data)
        if v is None:  # another layout (e.g. a hand-made message): the general path
            return messages.wheel_state(self.codec.fallback(data), dt_ns, index)
        return self._wheel(v, _step(v, dt_ns), index)

    def decode_all(self, data: bytes, dt_ns: int) -> tuple[WheelState, ...]:
        """Every entry of ``data``."""
        v = self.codec.decode(data)
        if v is None:
            return messages.wheel_states(self.codec.fallback(data), dt_ns)
        step = _step(v, dt_ns)
        return tuple(self._wheel(v, step, i) for i in range(self.N_WHEELS))

    def _wheel(self, v: Any, step: int, index: int) -> WheelState:
        # Slot order: the stamp (2), the contact points (3 per wheel), v_x, v_y and γ (3 per
        # wheel), the loads (1 per wheel).
        i = 2 + 3 * index
        j = 2 + 3 * self.N_WHEELS + 3 * index
        return WheelState(step, (v[i], v[i + 1], v[i + 2]), (v[j], v[j + 1]),
                          v[2 + 6 * self.N_WHEELS + index], v[j + 2])


class ImuIO:
    """Gyro and accelerometer <-> serialised sensor_msgs/Imu (no orientation)."""

    SLOTS = (*STAMP_SLOTS, *_xyz("gyro_", "angular_velocity"),
             *_xyz("accel_", "linear_acceleration"))

    def __init__(self) -> None:
        msg = Imu()
        msg.header.frame_id = contract.BASE_FRAME
        msg.orientation_covariance[0] = -1.0  # orientation not provided
        self.codec = RawCodec("imu", msg, self.SLOTS)

    def encode(self, ns: int, gyro: tuple[float, float, float],
               accel: tuple[float, float, float]) -> bytes:
        return self.codec.encode(*split_ns(ns), *gyro, *accel)

    def decode_yaw_rate(self, data: bytes, dt_ns: int) -> tuple[int, float]:
        v = self.codec.decode(data)
        if v is None:
            msg = self.codec.fallback(data)
            return messages.step_of(msg.header.stamp, dt_ns), msg.angular_velocity.z
        return _step(v, dt_ns), v.gyro_z


class Vector3IO:
    """Stamped 3-vector (the controller signals) -> serialised geometry_msgs/Vector3Stamped."""

    SLOTS = (*STAMP_SLOTS, *_xyz("", "vector"))

    def __init__(self) -> None:
        msg = Vector3Stamped()
        msg.header.frame_id = contract.BASE_FRAME
        self.codec = RawCodec("signals", msg, self.SLOTS)

    def encode(self, ns: int, x: float, y: float = 0.0, z: float = 0.0) -> bytes:
        return self.codec.encode(*split_ns(ns), x, y, z)


class ClockIO:
    """Sim time [ns] <-> serialised rosgraph_msgs/Clock."""

    SLOTS = (("sec", "clock.sec"), ("nanosec", "clock.nanosec"))

    def __init__(self) -> None:
        from rosgraph_msgs.msg import Clock

        self.codec = RawCodec("clock", Clock(), self.SLOTS)

    def encode(self, ns: int) -> bytes:
        return self.codec.encode(*split_ns(ns))

    def decode_ns(self, data: bytes) -> int:
        v = self.codec.decode(data)
        if v is None:  # a longer buffer: Clock has no variable-length field
            return messages.stamp_ns(self.codec.fallback(data).clock)
        return join_ns(v.sec, v.nanosec)
