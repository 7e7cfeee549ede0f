"""One Autonomous Corner Module: steering actuator, suspension and tire of one wheel (pure core).

Lockstep contract (the same in the node graph and in-process): at exchange step k the module
first advances its actuator over [t_{k-1}, t_k] with the command it received for step k-1 (a
one-step actuation delay, as on a real by-wire bus), then evaluates its forces for the chassis
state of step k. A command that never arrived leaves the previous command in place; the rear
axle starts at neutral (0 rad).
"""

from __future__ import annotations

import math

from acm_vehicle_model.actuator import ActuatorStep
from acm_vehicle_model.corners import Corner, corner_forces, corner_geometry
from acm_vehicle_model.params import VehicleParams
from acm_vehicle_model.wire import ChassisState, CornerReport


class CornerModule:
    def __init__(self, params: VehicleParams, corner: Corner) -> None:
        self.params = params
        self.corner = corner
        self.geometry = corner_geometry(params, corner)
        actuator = params.actuator_front if corner.is_front else params.actuator_rear
        self._dt = params.simulation.dt
        self._actuator = ActuatorStep.create(actuator, self._dt)
        self._max_angle = actuator.max_angle
        self.angle = 0.0
        self.command = 0.0
        self.rejected_commands = 0
        self.saturated_commands = 0
        self._last_step: int | None = None

    def set_command(self, angle: float) -> None:
        """Accept a road-wheel angle command [rad]: non-finite is rejected, range saturated."""
        if not math.isfinite(angle):
            self.rejected_commands += 1
            return
        if abs(angle) > self._max_angle:
            self.saturated_commands += 1
            angle = math.copysign(self._max_angle, angle)
        self.command = angle

    def step(self, state: ChassisState) -> CornerReport:
        """Answer exchange step ``state.step``."""
        previous = self.angle
        if self._last_step is not None:
            self.angle = self._actuator.advance(self.angle, self.command)
        self._last_step = state.step
        forces = corner_forces(self.params, self.geometry, state, self.angle)
        return CornerReport(
            step=state.step,
            steer_angle=self.angle,
            steer_rate=(self.angle - previous) / self._dt,
            normal_force=forces.normal_force,
            lateral_force=forces.lateral_force,
        )
