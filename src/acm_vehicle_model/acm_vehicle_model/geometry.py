"""Rotations for ISO 8855 / REP 103 axes (x forward, y left, z up), Z-Y-X Euler angles.

R(Φ, Θ, Ψ) = Rz(Ψ) · Ry(Θ) · Rx(Φ) maps body-frame vectors to the earth frame (thesis eq. 5.3).
Roll Φ > 0 lifts the left side, pitch Θ > 0 lowers the nose, yaw Ψ > 0 turns left.
"""

from __future__ import annotations

import math

from .jit import kernel

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]
Quat = tuple[float, float, float, float]  # (x, y, z, w), geometry_msgs order


@kernel
def euler_to_quaternion(roll: float, pitch: float, yaw: float) -> Quat:
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


@kernel
def euler_to_matrix(roll: float, pitch: float, yaw: float) -> Mat3:
    """R(Φ, Θ, Ψ) = Rz(Ψ) · Ry(Θ) · Rx(Φ), body to earth."""
    cy, sy = math.cos(yaw), math.sin(yaw)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cr, sr = math.cos(roll), math.sin(roll)
    return (
        (cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
        (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
        (-sp, cp * sr, cp * cr),
    )


@kernel
def quaternion_to_matrix(q: Quat) -> Mat3:
    """Body-to-earth rotation matrix of a unit quaternion (x, y, z, w)."""
    x, y, z, w = q
    return (
        (1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)),
        (2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)),
        (2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)),
    )


@kernel
def quaternion_to_euler(q: Quat) -> Vec3:
    """(roll, pitch, yaw) of a unit quaternion, Z-Y-X convention."""
    x, y, z, w = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    sin_pitch = max(-1.0, min(1.0, 2.0 * (w * y - z * x)))
    pitch = math.asin(sin_pitch)
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


@kernel
def mat_vec(m: Mat3, v: Vec3) -> Vec3:
    return (
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    )


@kernel
def cross(a: Vec3, b: Vec3) -> Vec3:
    return (
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )


@kernel
def steer_quaternion(angle: float) -> Quat:
    """Rotation by ``angle`` about z (a steering angle as a joint transform carries it)."""
    return (0.0, 0.0, math.sin(0.5 * angle), math.cos(0.5 * angle))


@kernel
def steer_angle(q: Quat) -> float:
    """The angle of a rotation about z (``steer_quaternion``'s inverse, to within 2 ulp)."""
    return 2.0 * math.atan2(q[2], q[3])


@kernel
def steer_angle_on_wire(angle: float) -> float:
    """The steering angle every reader of a corner's state computes from the transform it
    receives: in-process runs use it too, so that both paths read the same bits."""
    return steer_angle(steer_quaternion(angle))
