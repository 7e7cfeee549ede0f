"""The vehicle's derived constants: what its parameter file implies — weight, each corner's
contact point and static load, the axles' cornering stiffnesses, the understeer gradient —
computed once per vehicle into one frozen object (``constants``), so that the corners, the
plants, the reference, the design and the metrics all read the same numbers."""

from __future__ import annotations

import functools
from dataclasses import dataclass

from .corners import CORNERS, Corner, CornerGeometry, corner_geometry
from .params import VehicleParams
from .tire import cornering_stiffness


@dataclass(frozen=True)
class VehicleConstants:
    weight: float  # m·g [N]
    corners: tuple[CornerGeometry, ...]  # FL, FR, RL, RR: contact point, static load
    front_cornering_stiffness: float  # C_f: the front axle's two tires at their static load
    rear_cornering_stiffness: float  # C_r [N/rad]
    understeer_gradient: float  # K_us = m (b/C_f − a/C_r) / L [rad·s²/m]

    def corner(self, corner: Corner) -> CornerGeometry:
        return self.corners[int(corner)]


@functools.lru_cache(maxsize=256)
def constants(params: VehicleParams) -> VehicleConstants:
    """The constants of ``params`` (kept per vehicle: a parameter set is immutable)."""
    body = params.body
    corners = tuple(corner_geometry(params, c) for c in CORNERS)
    c_f = 2.0 * cornering_stiffness(params.tire, corners[Corner.FL].static_load)
    c_r = 2.0 * cornering_stiffness(params.tire, corners[Corner.RL].static_load)
    k_us = body.mass * (body.cg_to_rear_axle / c_f - body.cg_to_front_axle / c_r) / body.wheelbase
    return VehicleConstants(body.mass * params.environment.gravity, corners, c_f, c_r, k_us)
