"""Corner geometry and the per-corner force computation shared by the corner modules and the
fully coupled reference model (thesis sections 5.3–5.5).

Slip angles use the rigid-body velocity of each contact point, v_i = v + ω × r_i; every δ_i
is the rotation of wheel i about the body z axis. Where the thesis's signs differ (its wheel
speeds vx1..vx4 and rear slip angles): docs/model.md#sign-conventions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import TypeVar

import numpy as np
import numpy.typing as npt

from . import tire
from .exchange import ChassisState
from .geometry import Quat, Vec3, cross, mat_vec, quaternion_to_matrix
from .jit import kernel
from .params import VehicleParams
from .suspension import spring_damper_force
from .tire import mf_lateral_force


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

AxleValue = TypeVar("AxleValue", float, npt.NDArray[np.float64])


@kernel
def axle_angle(left: AxleValue, right: AxleValue) -> AxleValue:
    """An axle's steer angle: the mean of its two corners' (δf, δr of the single-track
    model; what the controllers read and the metrics report)."""
    return 0.5 * (left + right)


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


# One corner's constants as the compiled kernel takes them (float64 vector, these indices).
P_X, P_Y, P_Z, P_STATIC_LOAD, P_STIFFNESS, P_DAMPING, P_MU = range(7)
P_TIRE = 7  # five Magic-Formula coefficients from here: C, E, p_Ky1, p_Ky2, Fz0
# The multibody plant's tire terms (0 without a multibody section).
P_CAMBER = P_TIRE + 5  # camber stiffness factor K_γ/F_z [1/rad]
P_RELAXATION = P_TIRE + 6  # lateral relaxation length σ [m]
N_CORNER_PARAMS = P_TIRE + 7


def corner_params(params: VehicleParams, geom: CornerGeometry) -> npt.NDArray[np.float64]:
    susp = params.suspension_front if geom.corner.is_front else params.suspension_rear
    mb, transient = params.multibody, params.tire_transient
    camber = 0.0 if mb is None else mb.camber_stiffness_factor
    relaxation = (0.0 if mb is None or transient is None
                  else transient.lateral_relaxation_length)
    return np.array([*geom.position, geom.static_load, susp.stiffness, susp.damping,
                     params.environment.friction_coefficient, *tire.coefficients(params.tire),
                     camber, relaxation])


@kernel
def contact_point(cp: npt.NDArray[np.float64], position: Vec3, orientation: Quat,
                  linear_velocity: Vec3, angular_velocity: Vec3) -> tuple[float, float, float]:
    """(F_N, v_x, v_y) of the corner with constants ``cp`` for a chassis state (wire form):
    its suspension's normal force and its contact point's velocity in the road plane, in
    the heading (yaw-only) frame."""
    rot = quaternion_to_matrix(orientation)
    r_i = (cp[P_X], cp[P_Y], cp[P_Z])
    v_point = cross(angular_velocity, r_i)
    v_body = (linear_velocity[0] + v_point[0], linear_velocity[1] + v_point[1],
              linear_velocity[2] + v_point[2])
    v_earth = mat_vec(rot, v_body)
    height = position[2] + mat_vec(rot, r_i)[2]
    fn = spring_damper_force(cp[P_STATIC_LOAD], cp[P_STIFFNESS], cp[P_DAMPING], height,
                             v_earth[2])
    # Slip angle in the road plane: the contact velocity in the heading (yaw-only) frame.
    yaw = math.atan2(rot[1][0], rot[0][0])
    cy, sy = math.cos(yaw), math.sin(yaw)
    vh_x = cy * v_earth[0] + sy * v_earth[1]
    vh_y = -sy * v_earth[0] + cy * v_earth[1]
    return fn, vh_x, vh_y


@kernel
def contact_forces(cp: npt.NDArray[np.float64], position: Vec3, orientation: Quat,
                   linear_velocity: Vec3, angular_velocity: Vec3,
                   steer_angle: float) -> tuple[float, float, float]:
    """(F_N, F_y, α) of the corner with constants ``cp`` for a chassis state (wire form)."""
    fn, vh_x, vh_y = contact_point(cp, position, orientation, linear_velocity,
                                   angular_velocity)
    alpha = steer_angle - math.atan2(vh_y, vh_x)
    t = P_TIRE
    fy = mf_lateral_force(alpha, fn, cp[P_MU], cp[t], cp[t + 1], cp[t + 2], cp[t + 3],
                          cp[t + 4])
    return fn, fy, alpha


@kernel
def wheel_frame(vh_x: float, vh_y: float, steer_angle: float) -> tuple[float, float]:
    """A heading-frame velocity (v_x, v_y) in the frame of the wheel steered by δ."""
    cd, sd = math.cos(steer_angle), math.sin(steer_angle)
    return cd * vh_x + sd * vh_y, -sd * vh_x + cd * vh_y


@kernel
def camber_shift(cp: npt.NDArray[np.float64], inclination: float, load: float) -> float:
    """The camber thrust's shift of the slip angle S_H = −K_γ γ / K [rad]
    (``tire.mf_lateral_force_cambered``), 0 without camber."""
    if inclination == 0.0 or cp[P_CAMBER] == 0.0:
        return 0.0
    t = P_TIRE
    stiffness = tire.mf_cornering_stiffness(load, cp[t + 2], cp[t + 3], cp[t + 4])
    if not stiffness > 0.0:
        return 0.0
    return float(-cp[P_CAMBER] * load * inclination / stiffness)


@kernel
def wheel_forces(cp: npt.NDArray[np.float64], steer_angle: float, velocity_x: float,
                 velocity_y: float, load: float, inclination: float, previous_slip: float,
                 dt: float) -> tuple[float, float]:
    """(F_y, α) of the corner with constants ``cp`` on the multibody plant, from the wheel
    state it receives: the contact point's hub-frame velocity, the tire's vertical load and
    the inclination γ. The slip angle relaxes towards the kinematic one over the relaxation
    length σ, dα/dt = |v_x|/σ · (α_kin − α), exactly for α_kin held over the step
    (``previous_slip``: α of the step before, NaN at the first step)."""
    kinematic = steer_angle - math.atan2(velocity_y, velocity_x)
    sigma = cp[P_RELAXATION]
    alpha = kinematic
    if sigma > 0.0 and not math.isnan(previous_slip):
        gain = -math.expm1(-abs(velocity_x) * dt / sigma)
        alpha = previous_slip + gain * (kinematic - previous_slip)
    t = P_TIRE
    fy = tire.mf_lateral_force_cambered(alpha, inclination, load, cp[P_MU], cp[t], cp[t + 1],
                                        cp[t + 2], cp[t + 3], cp[t + 4], cp[P_CAMBER])
    return fy, alpha


def corner_forces(
    params: VehicleParams, geom: CornerGeometry, state: ChassisState, steer_angle: float,
    cp: npt.NDArray[np.float64] | None = None,
) -> CornerForces:
    """Normal force, lateral force and slip angle of one corner for a chassis state
    (``cp``: the corner's packed constants, if the caller keeps them)."""
    if cp is None:
        cp = corner_params(params, geom)
    fn, fy, alpha = contact_forces(cp, state.position, state.orientation,
                                   state.linear_velocity, state.angular_velocity,
                                   float(steer_angle))
    return CornerForces(fn, fy, alpha)
