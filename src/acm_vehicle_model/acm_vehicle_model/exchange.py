"""What the roles exchange in one lockstep step, as plain values: the state a corner answers
for (``ChassisState``, what a ``Plant`` gives; on the multibody plant also ``WheelState``), a
corner's answer (``CornerReport``), a steer command (``SteerCommand``).

``acm_ros.messages`` copies these fields one-to-one into standard messages (all float64), so
the in-process simulation, which passes these objects directly, computes bit-identical numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

from .geometry import Quat, Vec3


@dataclass(frozen=True, slots=True)
class ChassisState:
    """Body pose in the earth frame and twist in the body frame: nav_msgs/Odometry content."""

    step: int
    position: Vec3  # X, Y, Z of the centre of gravity [m], earth frame ("odom")
    orientation: Quat  # body-to-earth rotation (x, y, z, w)
    linear_velocity: Vec3  # vx, vy, vz [m/s], body frame ("base_link")
    angular_velocity: Vec3  # p, q, r [rad/s], body frame


@dataclass(frozen=True, slots=True)
class WheelState:
    """What the multibody plant gives one corner for a step: its tire's contact state.
    sensor_msgs/MultiDOFJointState content (one entry per wheel)."""

    step: int
    contact_point: Vec3  # earth frame ("odom") [m]
    contact_velocity: tuple[float, float]  # (vx, vy) in the hub frame [m/s]
    vertical_load: float  # F_z of the tire's deflection, positive up [N]
    inclination: float  # γ, rotation about the hub x axis (> 0: top leans right) [rad]


@dataclass(frozen=True, slots=True)
class CornerReport:
    """One corner module's answer for one step: JointState + WrenchStamped content."""

    step: int
    steer_angle: float  # δ_i, road wheel about body z, positive = wheel points left [rad]
    steer_rate: float  # [rad/s], over the last step
    normal_force: float  # F_N, vertical, positive up [N]
    lateral_force: float  # F_y in the wheel frame, positive to the left of the wheel [N]
    # The full corner's (0 at held speed): F_x along the wheel, the wheel's spin and angle.
    longitudinal_force: float = 0.0  # [N], positive forward
    wheel_speed: float = 0.0  # Ω [rad/s], positive rolling forward
    wheel_angle: float = 0.0  # ∫Ω dt [rad]
    health: int = 0  # the fault's health bits (acm_corner_modules.faults H_*), 0: healthy
    # The corner's friction estimate μ̂ (``corner_wheel.friction_of``; NaN at held speed).
    friction: float = float("nan")


@dataclass(frozen=True, slots=True)
class SteerCommand:
    """A steering command for one axle (road-wheel angle [rad]) valid from ``step``."""

    step: int
    angle: float
