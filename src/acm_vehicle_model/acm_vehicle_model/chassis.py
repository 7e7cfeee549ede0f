"""6-DOF rigid body of the chassis (thesis sections 5.3, 5.6, 5.7) at constant forward speed.

State x = (X, Y, Z, Φ, Θ, Ψ, vx, vy, vz, p, q, r): earth-frame position of the CG, Z-Y-X Euler
angles, body-frame velocity and body-frame angular velocity. Newton–Euler in the body frame
with the ω× terms (eq. 5.2):

    m (v̇ + ω × v) = Σ F_i + m g_body,    J ω̇ + ω × (J ω) = Σ r_i × F_i

Wheel forces act in the road plane (lateral force F_y,i ⟂ to the wheel heading Ψ + δ_i) and
vertically (normal force F_N,i); they are projected into body axes with the exact rotation
Rx(Φ)ᵀ Ry(Θ)ᵀ. The thesis prints a small-angle version of that projection (section 5.3) in
which the sign of the F_c sin δ · sin Θ term in F_z differs and cross terms are dropped.

Constant forward speed (as in the thesis): v̇x = 0 is imposed; the longitudinal force that this
takes is supplied by the corner modules' drives and acts through the CG (no pitch moment).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from .corners import CORNERS, CornerGeometry, corner_geometry
from .geometry import euler_to_quaternion
from .params import VehicleParams
from .wire import ChassisState

STATE_NAMES: tuple[str, ...] = (
    "X", "Y", "Z", "roll", "pitch", "yaw", "vx", "vy", "vz", "p", "q", "r",
)
N_STATES = len(STATE_NAMES)
State = tuple[float, ...]


@dataclass(frozen=True, slots=True)
class WheelLoad:
    """What the chassis needs from one corner: its steering angle and tire forces."""

    steer_angle: float
    normal_force: float
    lateral_force: float


def initial_state(params: VehicleParams) -> State:
    """Straight-ahead static equilibrium at the configured speed."""
    return (0.0, 0.0, params.body.cg_height, 0.0, 0.0, 0.0,
            params.simulation.speed, 0.0, 0.0, 0.0, 0.0, 0.0)


class ChassisModel:
    """The body equations for one parameter set; geometry is precomputed once."""

    def __init__(self, params: VehicleParams) -> None:
        self.params = params
        self.geometry: tuple[CornerGeometry, ...] = tuple(
            corner_geometry(params, c) for c in CORNERS
        )
        body = params.body
        self._mass = body.mass
        self._j = (body.inertia_xx, body.inertia_yy, body.inertia_zz)
        self._weight = body.mass * params.environment.gravity

    def derivative(self, x: State, loads: Sequence[WheelLoad]) -> State:
        """ẋ for the state ``x`` and the four corners' forces."""
        _, _, _, roll, pitch, yaw, vx, vy, vz, p, q, r = x
        cphi, sphi = math.cos(roll), math.sin(roll)
        cth, sth = math.cos(pitch), math.sin(pitch)
        cpsi, spsi = math.cos(yaw), math.sin(yaw)

        fx = fy = fz = 0.0
        mx = my = mz = 0.0
        for geom, load in zip(self.geometry, loads, strict=True):
            # Road-frame force (x along the heading, z up) -> body frame: Rx(Φ)ᵀ Ry(Θ)ᵀ.
            cd, sd = math.cos(load.steer_angle), math.sin(load.steer_angle)
            rx_, ry_, rz_ = -load.lateral_force * sd, load.lateral_force * cd, load.normal_force
            gx = cth * rx_ - sth * rz_
            gz = sth * rx_ + cth * rz_
            bx = gx
            by = cphi * ry_ + sphi * gz
            bz = -sphi * ry_ + cphi * gz
            px, py, pz = geom.position
            fx += bx
            fy += by
            fz += bz
            mx += py * bz - pz * by
            my += pz * bx - px * bz
            mz += px * by - py * bx

        # Gravity in body axes: Rx(Φ)ᵀ Ry(Θ)ᵀ (0, 0, −m g).
        w = self._weight
        fx += w * sth
        fy += -w * cth * sphi
        fz += -w * cth * cphi

        m = self._mass
        vy_dot = fy / m - (r * vx - p * vz)
        vz_dot = fz / m - (p * vy - q * vx)
        jx, jy, jz = self._j
        p_dot = (mx - (jz - jy) * q * r) / jx
        q_dot = (my - (jx - jz) * r * p) / jy
        r_dot = (mz - (jy - jx) * p * q) / jz

        # Euler-angle kinematics (Z-Y-X) and earth-frame velocity v_XYZ = R v_xyz (eq. 5.3).
        tth = sth / cth
        roll_dot = p + (q * sphi + r * cphi) * tth
        pitch_dot = q * cphi - r * sphi
        yaw_dot = (q * sphi + r * cphi) / cth
        r00, r01, r02 = cpsi * cth, cpsi * sth * sphi - spsi * cphi, cpsi * sth * cphi + spsi * sphi
        r10, r11, r12 = spsi * cth, spsi * sth * sphi + cpsi * cphi, spsi * sth * cphi - cpsi * sphi
        r20, r21, r22 = -sth, cth * sphi, cth * cphi
        return (
            r00 * vx + r01 * vy + r02 * vz,
            r10 * vx + r11 * vy + r12 * vz,
            r20 * vx + r21 * vy + r22 * vz,
            roll_dot, pitch_dot, yaw_dot,
            0.0, vy_dot, vz_dot,
            p_dot, q_dot, r_dot,
        )

    def step(self, x: State, loads: Sequence[WheelLoad], dt: float, substeps: int) -> State:
        """Advance ``dt`` with classical RK4 in ``substeps`` steps, corner forces held (ZOH)."""
        h = dt / substeps
        for _ in range(substeps):
            k1 = self.derivative(x, loads)
            k2 = self.derivative(_axpy(0.5 * h, k1, x), loads)
            k3 = self.derivative(_axpy(0.5 * h, k2, x), loads)
            k4 = self.derivative(_axpy(h, k3, x), loads)
            x = tuple(
                xi + (h / 6.0) * (a + 2.0 * b + 2.0 * c + d)
                for xi, a, b, c, d in zip(x, k1, k2, k3, k4, strict=True)
            )
        return x

    def specific_force(self, x: State, loads: Sequence[WheelLoad]) -> tuple[float, float, float]:
        """What an accelerometer at the CG reads: (ΣF_i)/m in body axes (gravity excluded)."""
        xdot = self.derivative(x, loads)
        _, _, _, roll, pitch, _, vx, vy, vz, p, q, r = x
        g = self.params.environment.gravity
        cth = math.cos(pitch)
        # Specific force = a − g_body with a = v̇ + ω × v, g_body = (g sΘ, −g cΘ sΦ, −g cΘ cΦ).
        ax = xdot[6] + (q * vz - r * vy)
        ay = xdot[7] + (r * vx - p * vz)
        az = xdot[8] + (p * vy - q * vx)
        return (ax - g * math.sin(pitch), ay + g * cth * math.sin(roll),
                az + g * cth * math.cos(roll))


def _axpy(a: float, dx: State, x: State) -> State:
    return tuple(xi + a * di for xi, di in zip(x, dx, strict=True))


def to_wire(step: int, x: State) -> ChassisState:
    """The chassis state as published (nav_msgs/Odometry fields)."""
    return ChassisState(
        step=step,
        position=(x[0], x[1], x[2]),
        orientation=euler_to_quaternion(x[3], x[4], x[5]),
        linear_velocity=(x[6], x[7], x[8]),
        angular_velocity=(x[9], x[10], x[11]),
    )


def body_slip(x: State) -> float:
    """β = atan(vy / vx) (thesis eq. 6.1) [rad]."""
    return math.atan2(x[7], x[6])
