"""Crosswind: the aerodynamic side force and yaw moment of a wind section (docs/standard_tests.md).

Linear in the aerodynamic slip angle β_a = atan2(v_rel,y, v_rel,x) of the air relative to the
body (Hucho, *Aerodynamics of Road Vehicles*, ch. 4: C_Y = C_Y'·β_a, C_N = C_N'·β_a for small
β_a), on the frontal area A:

    F_y = −½ ρ A C_Y' β_a |v_rel|²,   M_z = −½ ρ A L C_N' β_a |v_rel|²   (L the wheelbase)

applied as F_y at the centre of pressure x_cp = L·C_N'/C_Y' ahead of the CG (which gives M_z),
at ``aerodynamics.pressure_centre_height`` above the road. Wind from the left (w > 0) blows
towards −y: the force pushes the car to the right and, with the centre of pressure ahead of
the CG, turns its nose right. The section covers X in [start, start + length]; the force grows
with the share of the car's length inside it (entering and leaving take one car length).
Held over the exchange step like the corners' forces.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .jit import kernel
from .params import ParameterError, VehicleParams, check_dimensions

Array = npt.NDArray[np.float64]

# The crosswind constants as the chassis kernels take them (float64, these indices).
W_SPEED, W_START, W_END, W_GAIN, W_ARM, W_HEIGHT, W_FRONT, W_REAR = range(8)
N_WIND = 8


@dataclass(frozen=True)
class Crosswind:
    """A wind section: ``speed`` [m/s] from the left (> 0) or right, over ``length`` metres
    of road from X = ``start``."""

    speed: float
    start: float
    length: float


def crosswind_params(params: VehicleParams, wind: Crosswind | None) -> Array:
    """The N_WIND constants of ``wind`` for ``params`` (all zero without wind)."""
    if wind is None or wind.speed == 0.0:
        return np.zeros(N_WIND)
    aero = params.aerodynamics
    if aero is None:
        raise ParameterError("aerodynamics: missing section (a crosswind needs it; the "
                             "packaged vehicle.yaml has one to copy)")
    dims = check_dimensions(params)
    body = params.body
    gain = 0.5 * aero.air_density * aero.frontal_area * aero.side_force_derivative
    arm = body.wheelbase * aero.yaw_moment_derivative / aero.side_force_derivative
    return np.array([wind.speed, wind.start, wind.start + wind.length, gain, arm,
                     aero.pressure_centre_height - body.cg_height,
                     body.cg_to_front_axle + dims.front_overhang,
                     body.cg_to_rear_axle + dims.rear_overhang])


@kernel
def crosswind_force(wp: Array, x: Array) -> float:
    """The side force [N] (road frame, + = left) of the wind ``wp`` on the car in state ``x``
    (the chassis state layout: X, Y, Z, Φ, Θ, Ψ, body-frame velocity, ...)."""
    w = wp[W_SPEED]
    if w == 0.0:
        return 0.0
    front, rear = x[0] + wp[W_FRONT], x[0] - wp[W_REAR]
    inside = min(front, wp[W_END]) - max(rear, wp[W_START])
    if inside <= 0.0:
        return 0.0
    share = min(1.0, inside / (wp[W_FRONT] + wp[W_REAR]))
    yaw = x[5]
    # Air relative to the body: the car's velocity minus the wind's (0, −w) in body axes.
    rel_x = x[6] + w * math.sin(yaw)
    rel_y = x[7] + w * math.cos(yaw)
    beta = math.atan2(rel_y, rel_x)
    return float(-wp[W_GAIN] * beta * (rel_x * rel_x + rel_y * rel_y) * share)
