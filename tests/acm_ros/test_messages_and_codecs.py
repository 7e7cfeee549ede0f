"""The raw-CDR codecs of the hot paths write canonical CDR — rosbags' ``serialize_cdr`` of the
equivalent message, byte for byte — and read back what a stock rclpy publisher of the same
layout sends, whatever its padding holds."""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import subprocess
import sys
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from rosidl_parser.definition import AbstractSequence, AbstractString, Array, BasicType
from sensor_msgs.msg import Imu, JointState, MultiDOFJointState
from std_msgs.msg import String

from acm_ros import codecs, messages
from acm_vehicle_model.exchange import ChassisState, CornerReport, SteerCommand, WheelState
from acm_vehicle_model.geometry import steer_angle_on_wire
from acm_vehicle_model.protocol import contract

DT = 5_000_000


TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
NUMPY_TYPES = {"boolean": np.bool_, "octet": np.uint8, "char": np.uint8, "int8": np.int8,
               "uint8": np.uint8, "int16": np.int16, "uint16": np.uint16, "int32": np.int32,
               "uint32": np.uint32, "float": np.float32, "int64": np.int64,
               "uint64": np.uint64, "double": np.float64}


def typename(msg: object) -> str:
    return f"{type(msg).__module__.split('.')[0]}/msg/{type(msg).__name__}"


def to_rosbags(msg: Any) -> Any:
    """The rosbags (Jazzy type store) message with the field values of an rclpy message."""
    fields = {name: _value(kind, getattr(msg, name)) for name, kind in zip(
        msg.get_fields_and_field_types(), type(msg).SLOT_TYPES, strict=True)}
    return TYPESTORE.types[typename(msg)](**fields)


def _value(kind: object, value: Any) -> Any:
    if isinstance(kind, BasicType):
        return value[0] if isinstance(value, bytes) else value  # byte: an int in rosbags
    if isinstance(kind, AbstractString):
        return value
    if isinstance(kind, AbstractSequence | Array):
        element = kind.value_type
        if isinstance(element, BasicType):
            return np.array(value, dtype=NUMPY_TYPES[element.typename])
        return [_value(element, v) for v in value]
    return to_rosbags(value)


def rosbags_bytes(msg: object) -> bytes:
    """rosbags' serialisation of the equivalent message: the canonical bytes."""
    return bytes(TYPESTORE.serialize_cdr(to_rosbags(msg), typename(msg)))


def stock_bytes(msg: object, garbage: int = 0) -> bytes:
    """What a stock rclpy publisher sends: the canonical bytes with ``garbage`` in the padding
    (Fast CDR leaves it as it finds it)."""
    data = bytearray(codecs.canonical_bytes(msg))
    for at in codecs.cdr_padding(msg):
        data[at] = garbage
    return bytes(data)


STATE = ChassisState(step=1234, position=(30.1, -0.2, 0.55),
                     orientation=(0.001, -0.002, 0.3, 0.95), linear_velocity=(25.0, 0.01, -1e-3),
                     angular_velocity=(1e-4, -2e-4, 0.028))


def test_odometry_bytes_equal_rosbags_serialisation() -> None:
    io = codecs.OdometryIO()
    data = io.encode(STATE, STATE.step * DT)
    msg = Odometry()
    messages.fill_odometry(msg, STATE, STATE.step * DT)
    assert data == rosbags_bytes(msg)
    assert io.decode(data, DT) == STATE
    assert io.codec.decode(stock_bytes(msg, 0xA5)) is not None  # another process's padding
    msg.child_frame_id = "another_frame"  # another layout: general path, same values
    assert io.decode(serialize_message(msg), DT) == STATE


def test_command_report_imu_vector_and_clock() -> None:
    cmd = SteerCommand(77, -0.00123)
    io = codecs.CommandIO(contract.REAR_STEER_JOINT)
    data = io.encode(cmd, DT)
    assert data == rosbags_bytes(messages.command_msg(contract.REAR_STEER_JOINT, cmd, DT))
    assert io.decode(stock_bytes(messages.command_msg(contract.REAR_STEER_JOINT, cmd, DT), 0x5A),
                     DT) == cmd
    assert io.decode(data, DT) == cmd
    foreign = JointState(name=["x", "y"], position=[0.5, 0.7])  # e.g. a hand-made command
    foreign.header.stamp = messages.stamp(78 * DT)
    assert io.decode(serialize_message(foreign), DT) == SteerCommand(78, 0.5)

    report = CornerReport(9, 0.0035, 0.1, 3912.5, -240.25)
    contact = (1.3, 0.78, -0.55)
    rio = codecs.CornerStateIO("fl", contact)
    state = rio.encode(report, DT)
    assert state == rosbags_bytes(messages.corner_msg("fl", report, DT, contact))
    reader = codecs.CornerStateIO("fl")  # without the contact point: a slot, not checked
    assert reader.codec.decode(state) is not None  # the raw path
    assert reader.codec.decode(stock_bytes(messages.corner_msg("fl", report, DT), 0xFF))
    back = reader.decode(state, DT)
    assert back == CornerReport(9, steer_angle_on_wire(0.0035), 0.1, 3912.5, -240.25)
    assert back.steer_angle == pytest.approx(0.0035, rel=1e-15)
    msg = deserialize_message(state, MultiDOFJointState)
    assert msg.joint_names == ["fl_steer_joint"] and msg.header.frame_id == "base_link"
    assert msg.transforms[0].translation.y == 0.78
    msg.joint_names = ["another_joint"]  # another layout: general path, same values
    assert rio.decode(serialize_message(msg), DT) == back

    imu = codecs.ImuIO().encode(9 * DT, (0.1, 0.2, 0.3), (0.0, 0.7, 9.81))
    msg = deserialize_message(imu, Imu)
    assert (msg.angular_velocity.z, msg.linear_acceleration.z) == (0.3, 9.81)
    assert msg.orientation_covariance[0] == -1.0 and msg.header.frame_id == "base_link"
    assert codecs.ImuIO().decode_yaw_rate(imu, DT) == (9, 0.3)

    vec = deserialize_message(codecs.Vector3IO().encode(9 * DT, 0.25), Vector3Stamped)
    assert (vec.vector.x, vec.vector.y, vec.header.stamp.nanosec) == (0.25, 0.0, 45_000_000)
    clock = codecs.ClockIO()
    assert deserialize_message(clock.encode(12_345_000_000), Clock).clock.sec == 12
    assert clock.decode_ns(clock.encode(12_345_000_000)) == 12_345_000_000


# The multibody plant's wheels: values whose every bit matters (−0.0, a subnormal, odd ulps).
WHEEL_STATES = tuple(WheelState(412, (30.1 + i, (-1) ** i * 0.78, 1e-3 * i - 0.0),
                          (25.000000000000004, -0.0 if i == 0 else 0.1 / (i + 3)),
                          3900.0 + 7.3 * i, (-1) ** i * 5e-324 if i == 3 else 0.0123 * i)
               for i in range(4))


def test_wheels_round_trip_bit_for_bit() -> None:
    """/vehicle/wheels: each corner reads back its own entry, every float64 with its bits
    (γ a plain number in twist[i].angular.x, no quaternion round trip); the general path for
    another layout gives the same values, counted."""
    io = codecs.WheelsIO()
    data = io.encode(WHEEL_STATES, 412 * DT)
    assert data == rosbags_bytes(messages.wheels_msg(WHEEL_STATES, 412 * DT))

    def bits(w: WheelState) -> bytes:
        return np.array([*w.contact_point, *w.contact_velocity, w.vertical_load,
                         w.inclination]).tobytes()

    back = io.decode_all(data, DT)
    assert back == WHEEL_STATES and [bits(w) for w in back] == [bits(w) for w in WHEEL_STATES]
    for i, wheel in enumerate(WHEEL_STATES):
        assert io.decode(data, DT, i) == wheel and bits(io.decode(data, DT, i)) == bits(wheel)
    stock = stock_bytes(messages.wheels_msg(WHEEL_STATES, 412 * DT), 0xA5)
    assert io.codec.decode(stock) is not None  # another process's padding
    msg = deserialize_message(data, MultiDOFJointState)
    assert msg.header.frame_id == contract.ODOM_FRAME == "odom"
    assert msg.joint_names == ["fl_wheel", "fr_wheel", "rl_wheel", "rr_wheel"]
    assert msg.twist[2].angular.x == WHEEL_STATES[2].inclination
    assert msg.wrench[1].force.z == WHEEL_STATES[1].vertical_load
    assert msg.transforms[3].translation.y == WHEEL_STATES[3].contact_point[1]
    assert [(q.x, q.y, q.z, q.w) for q in (t.rotation for t in msg.transforms)] == [
        (0.0, 0.0, 0.0, 1.0)] * 4
    assert messages.wheel_states(msg, DT) == WHEEL_STATES
    before = io.codec.fallbacks
    msg.header.frame_id = "map"  # another layout: general path, same values
    assert io.decode(serialize_message(msg), DT, 2) == WHEEL_STATES[2]
    assert io.decode_all(serialize_message(msg), DT) == WHEEL_STATES
    assert io.codec.fallbacks == before + 2


def test_wheels_is_a_per_step_topic_of_the_multibody_plant_only() -> None:
    assert contract.WHEELS.name not in contract.per_step_topics()
    assert contract.WHEELS.name in contract.per_step_topics("multibody")
    assert contract.WHEELS.name in contract.lockstep_topics()  # watched on either plant


def _imu(ns: int, gyro: tuple[float, float, float], accel: tuple[float, float, float]) -> Imu:
    msg = Imu()
    msg.header.stamp, msg.header.frame_id = messages.stamp(ns), contract.BASE_FRAME
    msg.orientation_covariance[0] = -1.0
    (msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z) = gyro
    (msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z) = accel
    return msg


def _vector(ns: int, x: float, y: float, z: float) -> Vector3Stamped:
    msg = Vector3Stamped()
    msg.header.stamp, msg.header.frame_id = messages.stamp(ns), contract.BASE_FRAME
    msg.vector.x, msg.vector.y, msg.vector.z = x, y, z
    return msg


def _diagnostics() -> DiagnosticArray:
    """Like a corner's: a byte level before strings of every length modulo 4."""
    msg = DiagnosticArray()
    msg.header.stamp = messages.stamp(200 * DT)
    msg.status = [DiagnosticStatus(
        level=DiagnosticStatus.WARN, name="acm/corner_rl", message="no valid command: hold",
        hardware_id="acm_rl", values=[KeyValue(key=k, value=v) for k, v in (
            ("fallback", "hold"), ("fault", "none"), ("command_age_s", "0.0550"),
            ("rejected_commands", "0"), ("missed_commands", "12"))])]
    return msg


REPORT = CornerReport(9, 0.0035, 0.1, 3912.5, -240.25)
CONTACT = (1.3, 0.78, -0.55)
CODECS = {  # codec output, and the message it stands for
    "front command": (lambda: codecs.CommandIO(contract.FRONT_STEER_JOINT).encode(
        SteerCommand(77, 0.02), DT), lambda: messages.command_msg(
        contract.FRONT_STEER_JOINT, SteerCommand(77, 0.02), DT)),
    "rear command": (lambda: codecs.CommandIO(contract.REAR_STEER_JOINT).encode(
        SteerCommand(77, -0.00123), DT), lambda: messages.command_msg(
        contract.REAR_STEER_JOINT, SteerCommand(77, -0.00123), DT)),
    "front command, per wheel": (lambda: codecs.CommandIO(
        contract.FRONT_STEER_JOINT, wheels=("fl", "fr")).encode_wheels(
        SteerCommand(77, 0.02), 0.01, 0.03, DT), lambda: messages.per_wheel_msg(
        contract.FRONT_STEER_JOINT, 0.02, ("fl", "fr"), (0.01, 0.03), 77, DT)),
    "driver command, full corner": (lambda: codecs.DriverCommandIO().encode(
        SteerCommand(77, 0.02), 0.01, 0.03, (-900.0, -900.0, -420.5, -420.5), DT),
        lambda: messages.driver_msg(SteerCommand(77, 0.02), 0.01, 0.03,
                                    (-900.0, -900.0, -420.5, -420.5), DT)),
    "full corner state": (lambda: codecs.CornerStateIO("rr", CONTACT, True).encode(
        dataclasses.replace(REPORT, longitudinal_force=-812.5, wheel_speed=80.25,
                            wheel_angle=3.5, health=13), DT),
        lambda: messages.corner_msg("rr", dataclasses.replace(
            REPORT, longitudinal_force=-812.5, wheel_speed=80.25, wheel_angle=3.5,
            health=13), DT, CONTACT, True)),
    "corner state": (lambda: codecs.CornerStateIO("rr", CONTACT).encode(REPORT, DT),
                     lambda: messages.corner_msg("rr", REPORT, DT, CONTACT)),
    "odometry": (lambda: codecs.OdometryIO().encode(STATE, STATE.step * DT),
                 lambda: messages.fill_odometry(Odometry(), STATE, STATE.step * DT)),
    "imu": (lambda: codecs.ImuIO().encode(9 * DT, (0.1, 0.2, 0.3), (0.0, 0.7, 9.81)),
            lambda: _imu(9 * DT, (0.1, 0.2, 0.3), (0.0, 0.7, 9.81))),
    "signals": (lambda: codecs.Vector3IO().encode(9 * DT, 0.25, -0.5, 1e-3),
                lambda: _vector(9 * DT, 0.25, -0.5, 1e-3)),
    "wheels": (lambda: codecs.WheelsIO().encode(WHEEL_STATES, 412 * DT),
               lambda: messages.wheels_msg(WHEEL_STATES, 412 * DT)),
    "clock": (lambda: codecs.ClockIO().encode(12_345_000_000),
              lambda: Clock(clock=messages.stamp(12_345_000_000))),
}


@pytest.mark.parametrize("name", CODECS)
def test_each_codec_writes_what_rosbags_serialises(name: str) -> None:
    encode, message = CODECS[name]
    data = encode()
    assert data == rosbags_bytes(message())
    msg = TYPESTORE.deserialize_cdr(data, typename(message()))  # the stock reader accepts it
    assert bytes(TYPESTORE.serialize_cdr(msg, typename(message()))) == data


def test_a_joint_state_is_as_long_as_a_stock_publisher_sends_it() -> None:
    """rclpy's buffer for a JointState without velocity and effort is 8 bytes longer than the
    message (60 bytes on the wire from a stock publisher); the codec sends the 60, and takes
    the general path for the long buffer."""
    msg = messages.command_msg(contract.FRONT_STEER_JOINT, SteerCommand(5, 0.01), DT)
    io = codecs.CommandIO(contract.FRONT_STEER_JOINT)
    assert (len(serialize_message(msg)), len(io.encode(SteerCommand(5, 0.01), DT))) == (68, 60)
    assert io.codec.decode(serialize_message(msg)) is None
    assert io.decode(serialize_message(msg), DT) == SteerCommand(5, 0.01)


def test_a_message_that_does_not_fit_is_counted_logged_once_and_still_decoded(
        caplog: pytest.LogCaptureFixture) -> None:
    """The general path is the slow one (it once cost 35 %): each codec counts it, reports
    its first one with the reason, and decodes the message in full."""
    io = codecs.CommandIO(contract.REAR_STEER_JOINT)
    name = io.codec.name
    before = codecs.fallback_counts().get(name, 0)
    assert io.decode(io.encode(SteerCommand(4, 0.03), DT), DT) == SteerCommand(4, 0.03)
    assert io.codec.fallbacks == 0  # the raw path is not counted
    other_joint = messages.command_msg("front_steer", SteerCommand(5, 0.01), DT)  # same length
    long_buffer = serialize_message(messages.command_msg(contract.REAR_STEER_JOINT,
                                                         SteerCommand(6, -0.02), DT))
    with caplog.at_level(logging.WARNING, logger=codecs.__name__):
        assert io.decode(codecs.canonical_bytes(other_joint), DT) == SteerCommand(5, 0.01)
        assert io.decode(long_buffer, DT) == SteerCommand(6, -0.02)
    assert io.codec.fallbacks == 2
    assert codecs.fallback_counts()[name] == before + 2
    assert f"{name} {before + 2}" in codecs.fallback_summary()
    reports = [r.getMessage() for r in caplog.records if r.name == codecs.__name__]
    assert len(reports) == 1, reports  # once per codec, with the reason of the first
    assert name in reports[0] and "differs, in name.0" in reports[0], reports[0]
    assert io.codec.misfit(long_buffer) == "68 bytes, the template has 60"


def test_codec_slots_are_named_after_the_message_fields() -> None:
    io = codecs.OdometryIO()
    slots = {s.name: s for s in io.codec.slots}
    v = io.codec.decode(io.encode(STATE, STATE.step * DT))
    assert (v.x, v.qw, v.vx, v.r) == (30.1, 0.95, 25.0, 0.028)
    assert slots["r"].path == "twist.twist.angular.z" and slots["r"].format == "<d"
    assert slots["sec"].format == "<i" and slots["nanosec"].format == "<I"
    with pytest.raises(RuntimeError, match=r"'pose\.pose\.position\.w' is not a numeric field"):
        codecs.RawCodec("bad", Odometry(), [("w", "pose.pose.position.w")])


PLAIN = {"diagnostics": _diagnostics(), "no diagnostics": DiagnosticArray(),
         "none": String(data="none"), "yaw_lqg": String(data="yaw_lqg"),
         "yaw_p": String(data="yaw_p"), "empty string": String(), "joint state": JointState()}


# rclpy serialises into fresh malloc'd memory: the padding (and any bytes after the message)
# hold whatever the heap held. A child process serialises the messages with glibc's malloc
# filling every allocation with one byte (perturb on; the tcache, which skips it, off): that
# garbage is there for certain, and the tests below cannot pass without seeing it.
DIRTY_HEAP_CHILD = """
import importlib, json, sys
from rclpy.serialization import deserialize_message, serialize_message
from {module} import canonical_bytes
out = []
for name, data in json.load(sys.stdin):
    package, _, kind = name.split("/")
    msg_type = getattr(importlib.import_module(package + ".msg"), kind)
    msg = deserialize_message(bytes.fromhex(data), msg_type)
    out.append((serialize_message(msg).hex(), canonical_bytes(msg).hex()))
print(json.dumps(out))
"""
GARBAGE = (0xA5, 0x5A)  # every fresh byte of the heap, one child process each
PADDED = {"rear command": messages.command_msg(contract.REAR_STEER_JOINT, SteerCommand(3, 0.1), DT),
          "front command": messages.command_msg(contract.FRONT_STEER_JOINT, SteerCommand(3, 0.1),
                                              DT),
          "corner state": messages.corner_msg("rl", CornerReport(3, 0.01, 0.0, 4000.0, -20.0), DT),
          "odometry": messages.fill_odometry(Odometry(), STATE, STATE.step * DT),
          "wheels": messages.wheels_msg(WHEEL_STATES, 412 * DT),
          "diagnostics": PLAIN["diagnostics"]}


@pytest.fixture(scope="module")
def dirty() -> dict[int, dict[str, tuple[bytes, bytes]]]:
    """garbage -> message name -> (rclpy's serialize_message, canonical_bytes) on a heap whose
    every fresh byte is ``garbage``."""
    messages = {**PADDED, **PLAIN}
    stdin = json.dumps([(typename(m), rosbags_bytes(m).hex()) for m in messages.values()])
    code = DIRTY_HEAP_CHILD.format(module=codecs.canonical_bytes.__module__)
    out = {}
    for garbage in GARBAGE:
        tunables = f"glibc.malloc.tcache_count=0:glibc.malloc.perturb={garbage ^ 0xFF}"
        proc = subprocess.run([sys.executable, "-c", code], input=stdin, capture_output=True,
                              text=True, timeout=120,
                              env={**os.environ, "GLIBC_TUNABLES": tunables})
        assert proc.returncode == 0, proc.stderr
        out[garbage] = {name: (bytes.fromhex(raw), bytes.fromhex(canonical)) for name, (
            raw, canonical) in zip(messages, json.loads(proc.stdout), strict=True)}
    return out


@pytest.mark.parametrize("name", PLAIN)
def test_canonical_bytes_are_rosbags_serialisation(
        name: str, dirty: dict[int, dict[str, tuple[bytes, bytes]]]) -> None:
    """What the nodes publish through ``canonical_bytes`` instead of a plain publish."""
    msg = PLAIN[name]
    padding = codecs.cdr_padding(msg)
    for garbage, out in dirty.items():
        raw, canonical = out[name]
        assert [raw[at] for at in padding] == [garbage] * len(padding)  # rclpy left garbage
        assert canonical == rosbags_bytes(msg)  # which canonical_bytes removed


def test_padding_model_matches_what_rclpy_leaves_undefined(
        dirty: dict[int, dict[str, tuple[bytes, bytes]]]) -> None:
    """rclpy serialises into a fresh malloc'd buffer and leaves the CDR padding as it finds
    it: on a heap of garbage, every byte ``cdr_padding`` names holds the garbage and every
    other byte of the message is rosbags' (so ``stock_bytes`` is what a stock publisher
    sends)."""
    for name, msg in PADDED.items():
        canonical = rosbags_bytes(msg)
        padding = codecs.cdr_padding(msg)
        assert padding, name
        for garbage, out in dirty.items():
            raw = bytearray(out[name][0][:len(canonical)])
            assert [raw[at] for at in padding] == [garbage] * len(padding), (name, garbage)
            for at in padding:
                raw[at] = 0
            assert raw == canonical, (name, garbage)


def test_each_wheel_of_an_axle_is_addressable_and_the_axle_reader_gets_the_axle() -> None:
    """A steering command may address the wheels one by one (``<c>_steer_joint`` entries):
    each corner reads its own, a reader of the axle's command (a controller, a bag) the
    axle's entry — or the wheels' mean where the message has none; the axle's one-entry
    form serves both wheels, as before."""
    joint, wheels = contract.REAR_STEER_JOINT, ("rl", "rr")
    readers = {c: codecs.CommandIO(joint, corner=c, wheels=wheels) for c in wheels}
    axle = codecs.CommandIO(joint, wheels=wheels)
    both = codecs.CommandIO(joint).encode(SteerCommand(5, 0.004), DT)
    assert {c: r.decode(both, DT).angle for c, r in readers.items()} == {"rl": 0.004, "rr": 0.004}
    each = axle.encode_wheels(SteerCommand(5, 0.002), -0.001, 0.005, DT)
    assert [readers[c].decode(each, DT) for c in wheels] == [SteerCommand(5, -0.001),
                                                             SteerCommand(5, 0.005)]
    assert axle.decode(each, DT) == SteerCommand(5, 0.002)
    # A hand-made message with the two wheels only, in the other order: by name.
    made = JointState(name=["rr_steer_joint", "rl_steer_joint"], position=[0.03, -0.01])
    made.header.stamp = messages.stamp(6 * DT)
    data = serialize_message(made)
    assert readers["rl"].decode(data, DT) == SteerCommand(6, -0.01)
    assert readers["rr"].decode(data, DT) == SteerCommand(6, 0.03)
    assert axle.decode(data, DT).angle == pytest.approx(0.01)
    # What `ros2 topic pub` sends: a position and no name — the axle's, for every reader.
    bare = JointState(position=[0.02])
    bare.header.stamp = messages.stamp(7 * DT)
    assert readers["rl"].decode(serialize_message(bare), DT) == SteerCommand(7, 0.02)
    # The full corner state carries the health bits; a value no corner sends reads as all.
    report = dataclasses.replace(REPORT, health=13)
    io = codecs.CornerStateIO("rr", CONTACT, longitudinal=True)
    assert io.decode(io.encode(report, DT), DT).health == 13
    assert messages.health_bits(2.5) == messages.health_bits(float("nan")) == 2**16 - 1


def test_the_full_corners_driver_command_gives_each_reader_its_part() -> None:
    """One message per step with the full corner: the axle's δf for its readers (the
    controllers, a bag), each front wheel's angle for its corner, every corner's torque."""
    data = codecs.DriverCommandIO().encode(SteerCommand(8, 0.02), 0.015, 0.025,
                                           (10.0, 20.0, 30.0, 40.0), DT)
    front = contract.FRONT_STEER_JOINT
    assert codecs.CommandIO(front, wheels=("fl", "fr")).decode(data, DT) == SteerCommand(8, 0.02)
    assert codecs.CommandIO(front, corner="fr", wheels=("fl", "fr")).decode(
        data, DT) == SteerCommand(8, 0.025)
    assert codecs.DriverCommandIO().decode_torques(data, DT) == (8, (10.0, 20.0, 30.0, 40.0))
    generic = deserialize_message(data, JointState)  # what a stock reader makes of it
    assert messages.steer_command(generic, DT) == SteerCommand(8, 0.02)
    assert messages.steer_command(generic, DT, "fl") == SteerCommand(8, 0.015)
    assert messages.torque_requests(generic, DT) == (8, (10.0, 20.0, 30.0, 40.0))
