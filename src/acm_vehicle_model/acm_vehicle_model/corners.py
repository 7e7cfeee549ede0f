"""Corner geometry and the per-corner force computation shared by the corner modules and the
fully coupled reference model (thesis sections 5.3–5.5).

Slip angles use the rigid-body velocity of each contact point, v_i = v + ω × r_i. The thesis
prints vx1..vx4 as vx ± √(a²+c²)·sin(atan(c/a))·Ψ̇ (front) and vx ± √(b²+c²)·cos(atan(c/b))·Ψ̇
(rear), i.e. vx + c·Ψ̇ for the left front wheel and vx + b·Ψ̇ for the left rear: the correct
values are vx − c·Ψ̇ for both left wheels (inner wheels of a left turn are slower) and
vx + c·Ψ̇ for the right ones. Its rear slip angles α3,4 = −δ3,4 − atan(·) use a rear steering
angle of opposite sign; here every δ_i is the rotation of wheel i about the body z axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

from . import suspension, tire
from .geometry import Vec3, cross, mat_vec, quaternion_to_matrix
from .params import VehicleParams
from .wire import ChassisState


class Corner(IntEnum):
    """Corner order used everywhere (arrays, digests): the thesis's wheels 1–4."""

    FL = 0
    FR = 1
    RL = 2
    RR = 3

    @property
    def label(self) -> str:
        return self.name.lower()

    @property
    def is_front(self) -> bool:
        return self in (Corner.FL, Corner.FR)

    @classmethod
    def parse(cls, label: str) -> Corner:
        try:
            return cls[label.upper()]
        except KeyError:
            raise ValueError(
                f"corner: {label!r} is not one of {', '.join(c.label for c in cls)}"
            ) from None


CORNERS: tuple[Corner, ...] = tuple(Corner)


@dataclass(frozen=True)
class CornerGeometry:
    corner: Corner
    position: Vec3  # contact point relative to the CG in the body frame [m]
    static_load: float  # F_N at rest [N]


def corner_geometry(params: VehicleParams, corner: Corner) -> CornerGeometry:
    """Contact point (x_i, y_i, −h) in body axes and the static load of a corner.

    The contact point is treated as fixed in the body (small suspension travel), as in the
    thesis's z_i = h + (Z − aΘ + cΦ).
    """
    body = params.body
    weight = body.mass * params.environment.gravity
    length = body.wheelbase
    if corner.is_front:
        x, c = body.cg_to_front_axle, body.half_track_front
        load = 0.5 * weight * body.cg_to_rear_axle / length
    else:
        x, c = -body.cg_to_rear_axle, body.half_track_rear
        load = 0.5 * weight * body.cg_to_front_axle / length
    y = c if corner in (Corner.FL, Corner.RL) else -c
    return CornerGeometry(corner, (x, y, -body.cg_height), load)


@dataclass(frozen=True, slots=True)
class CornerForces:
    normal_force: float
    lateral_force: float
    slip_angle: float


def corner_forces(
    params: VehicleParams, geom: CornerGeometry, state: ChassisState, steer_angle: float
) -> CornerForces:
    """Normal force, lateral force and slip angle of one corner for a chassis state."""
    rot = quaternion_to_matrix(state.orientation)
    v_point = cross(state.angular_velocity, geom.position)
    v_body = (
        state.linear_velocity[0] + v_point[0],
        state.linear_velocity[1] + v_point[1],
        state.linear_velocity[2] + v_point[2],
    )
    v_earth = mat_vec(rot, v_body)
    height = state.position[2] + mat_vec(rot, geom.position)[2]
    susp = params.suspension_front if geom.corner.is_front else params.suspension_rear
    fn = suspension.normal_force(susp, geom.static_load, height, v_earth[2])
    # Slip angle in the road plane: the contact velocity in the heading (yaw-only) frame.
    yaw = math.atan2(rot[1][0], rot[0][0])
    cy, sy = math.cos(yaw), math.sin(yaw)
    vh_x = cy * v_earth[0] + sy * v_earth[1]
    vh_y = -sy * v_earth[0] + cy * v_earth[1]
    alpha = steer_angle - math.atan2(vh_y, vh_x)
    fy = tire.lateral_force(params.tire, alpha, fn, params.environment.friction_coefficient)
    return CornerForces(fn, fy, alpha)
