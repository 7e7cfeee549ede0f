"""The raw-CDR codecs of the hot paths write what rclpy would (padding aside: zeros, where
rclpy leaves whatever its fresh buffer held) and read it back whatever the padding holds."""

from __future__ import annotations

import pytest
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState, MultiDOFJointState

from acm_vehicle_model import contract, ros_io
from acm_vehicle_model.geometry import steer_angle_on_wire
from acm_vehicle_model.wire import ChassisState, CornerReport, SteerCommand

DT = 5_000_000


def rclpy_bytes(msg: object, garbage: int = 0) -> bytes:
    """rclpy's serialisation with the padding set to ``garbage`` (0: as our codecs send it)."""
    data = bytearray(serialize_message(msg))
    for at in ros_io.cdr_padding(msg, len(data)):
        data[at] = garbage
    return bytes(data)
STATE = ChassisState(step=1234, position=(30.1, -0.2, 0.55),
                     orientation=(0.001, -0.002, 0.3, 0.95), linear_velocity=(25.0, 0.01, -1e-3),
                     angular_velocity=(1e-4, -2e-4, 0.028))


def test_odometry_bytes_equal_rclpy_serialisation() -> None:
    io = ros_io.OdometryIO()
    data = io.encode(STATE, STATE.step * DT)
    msg = Odometry()
    ros_io.fill_odometry(msg, STATE, STATE.step * DT)
    assert data == rclpy_bytes(msg)
    assert io.decode(data, DT) == STATE
    assert io.codec.decode(rclpy_bytes(msg, 0xA5)) is not None  # another process's padding
    msg.child_frame_id = "another_frame"  # another layout: general path, same values
    assert io.decode(serialize_message(msg), DT) == STATE


def test_command_report_imu_vector_and_clock() -> None:
    cmd = SteerCommand(77, -0.00123)
    io = ros_io.CommandIO(contract.REAR_STEER_JOINT)
    data = io.encode(cmd, DT)
    assert data == rclpy_bytes(ros_io.command_msg(contract.REAR_STEER_JOINT, cmd, DT))
    assert io.decode(rclpy_bytes(ros_io.command_msg(contract.REAR_STEER_JOINT, cmd, DT), 0x5A),
                     DT) == cmd
    assert io.decode(data, DT) == cmd
    foreign = JointState(name=["x", "y"], position=[0.5, 0.7])  # e.g. a hand-made command
    foreign.header.stamp = ros_io.stamp(78 * DT)
    assert io.decode(serialize_message(foreign), DT) == SteerCommand(78, 0.5)

    report = CornerReport(9, 0.0035, 0.1, 3912.5, -240.25)
    contact = (1.3, 0.78, -0.55)
    rio = ros_io.CornerStateIO("fl", contact)
    state = rio.encode(report, DT)
    assert state == rclpy_bytes(ros_io.corner_msg("fl", report, DT, contact))
    reader = ros_io.CornerStateIO("fl")  # without the contact point: a slot, not checked
    assert reader.codec.decode(state) is not None  # the raw path
    assert reader.codec.decode(rclpy_bytes(ros_io.corner_msg("fl", report, DT), 0xFF))
    back = reader.decode(state, DT)
    assert back == CornerReport(9, steer_angle_on_wire(0.0035), 0.1, 3912.5, -240.25)
    assert back.steer_angle == pytest.approx(0.0035, rel=1e-15)
    msg = deserialize_message(state, MultiDOFJointState)
    assert msg.joint_names == ["fl_steer_joint"] and msg.header.frame_id == "base_link"
    assert msg.transforms[0].translation.y == 0.78
    msg.joint_names = ["another_joint"]  # another layout: general path, same values
    assert rio.decode(serialize_message(msg), DT) == back

    imu = ros_io.ImuIO().encode(9 * DT, (0.1, 0.2, 0.3), (0.0, 0.7, 9.81))
    msg = deserialize_message(imu, Imu)
    assert (msg.angular_velocity.z, msg.linear_acceleration.z) == (0.3, 9.81)
    assert msg.orientation_covariance[0] == -1.0 and msg.header.frame_id == "base_link"
    assert ros_io.ImuIO().decode_yaw_rate(imu, DT) == (9, 0.3)

    vec = deserialize_message(ros_io.Vector3IO().encode(9 * DT, 0.25), Vector3Stamped)
    assert (vec.vector.x, vec.vector.y, vec.header.stamp.nanosec) == (0.25, 0.0, 45_000_000)
    clock = ros_io.ClockIO()
    assert deserialize_message(clock.encode(12_345_000_000), Clock).clock.sec == 12
    assert clock.decode_ns(clock.encode(12_345_000_000)) == 12_345_000_000



def test_padding_model_matches_what_rclpy_leaves_undefined() -> None:
    """rclpy serialises into a fresh malloc'd buffer and leaves the CDR padding as it finds
    it: dirty the heap with different bytes, serialise again; only ``cdr_padding`` may
    change, and every codec still takes its raw path."""
    from acm_vehicle_model.wire import CornerReport

    messages = [ros_io.command_msg(contract.REAR_STEER_JOINT, SteerCommand(3, 0.1), DT),
                ros_io.command_msg(contract.FRONT_STEER_JOINT, SteerCommand(3, 0.1), DT),
                ros_io.corner_msg("rl", CornerReport(3, 0.01, 0.0, 4000.0, -20.0), DT),
                ros_io.fill_odometry(Odometry(), STATE, STATE.step * DT)]
    for msg in messages:
        variants = set()
        for fill in (0x00, 0xA5, 0x5A, 0xFF):
            _dirty_heap(fill)
            data = bytearray(serialize_message(msg))
            for at in ros_io.cdr_padding(msg, len(data)):
                data[at] = 0
            variants.add(bytes(data))
        assert len(variants) == 1, type(msg).__name__


def _dirty_heap(fill: int) -> None:
    """Leave freed malloc chunks of every small size filled with ``fill``."""
    import ctypes

    libc = ctypes.CDLL(None)
    libc.malloc.restype = ctypes.c_void_p
    libc.free.argtypes = [ctypes.c_void_p]
    chunks = []
    for size in range(16, 2048, 8):
        for _ in range(4):
            ptr = libc.malloc(size)
            ctypes.memset(ptr, fill, size)
            chunks.append(ptr)
    for ptr in chunks:
        libc.free(ptr)
