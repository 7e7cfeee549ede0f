"""One Autonomous Corner Module: steering actuator, suspension and tire of one wheel (pure core).

Lockstep contract (the same in the node graph and in-process): at exchange step k the module
first advances its actuator over [t_{k-1}, t_k] with the command in force, then evaluates its
forces for the chassis state of step k. The command in force is the one received for step
k-1 (a one-step actuation delay, as on a real by-wire bus).

Command validation: a non-finite command is rejected (the last valid one stays in force), an
out-of-range one is saturated to the actuator's angle limit; both are counted. The actuator
then rate-limits every move.

Watchdog (sim time, so graph and in-process agree): when the command in force is older than
``command_max_age`` — the controller or driver went silent — the module falls back:
  rear:  steer to neutral (0 rad) within the actuator's rate limit;
  front: hold the last valid command for ``front_hold_time`` (the driver may be back within
         a few steps), then steer to neutral within the rate limit: with a silent driver the
         car goes straight rather than keep turning.

Faults (``faults``): of the steering actuator, and of the full corner's motor and brake;
the corner reports the health bits of the one acting in its state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from acm_vehicle_model.actuator import ActuatorStep, advance, corrected_command, saturate_command
from acm_vehicle_model.corners import (
    P_MU,
    Corner,
    camber_shift,
    contact_forces,
    contact_point,
    corner_params,
    wheel_forces,
    wheel_frame,
)
from acm_vehicle_model.exchange import ChassisState, CornerReport, WheelState
from acm_vehicle_model.geometry import Quat, Vec3
from acm_vehicle_model.jit import kernel
from acm_vehicle_model.params import FULL_CORNER_SECTIONS, VehicleParams
from acm_vehicle_model.vehicle import constants

from .corner_wheel import (
    W_ANGLE,
    W_OMEGA,
    friction_of,
    initial_wheel,
    start_rolling,
    wheel_params,
    wheel_phase,
)
from .faults import (
    F_DEAD,
    F_FREE,
    F_NONE,
    F_OFFSET,
    F_REDUCED_RATE,
    F_STUCK,
    NO_FAULT,
    Fault,
    FaultKind,
)


@kernel
def actuate(angle: float, target: float, fault: int, fault_value: float, stuck_angle: float,
            gain: float, max_step: float, max_angle: float) -> tuple[float, float]:
    """(new angle, stuck angle) after one step towards ``target`` with an active ``fault``
    (F_NONE if none); ``stuck_angle`` is NaN until a stuck fault has frozen the wheel."""
    if fault == F_STUCK:
        if math.isnan(stuck_angle):
            stuck_angle = angle
        return stuck_angle, stuck_angle
    if fault == F_FREE or fault == F_DEAD:
        return advance(angle, 0.0, gain, max_step, max_angle), stuck_angle
    if fault == F_OFFSET:
        return advance(angle, target + fault_value, gain, max_step, max_angle), stuck_angle
    if fault == F_REDUCED_RATE:
        return advance(angle, target, gain, max_step * fault_value, max_angle), stuck_angle
    return advance(angle, target, gain, max_step, max_angle), stuck_angle


@kernel
def corner_step(step: int, advance_actuator: bool, angle: float, stuck_angle: float,
                target: float, fault: int, fault_value: float, fault_step: int, gain: float,
                max_step: float, max_angle: float, packed: npt.NDArray[np.float64],
                position: Vec3, orientation: Quat, velocity: Vec3, omega: Vec3
                ) -> tuple[float, float, float, float]:
    """The corner's part of exchange step ``step`` — in the node and in the engine alike:
    the actuator moves over [t_{k-1}, t_k] towards ``target`` (the command in force; not at
    the first step answered), the fault acting from ``fault_step`` on; then the tire forces
    for the chassis state of step k. Returns (angle, stuck angle, F_N, F_y)."""
    angle, stuck_angle = steer_phase(step, advance_actuator, angle, stuck_angle, target, fault,
                                     fault_value, fault_step, gain, max_step, max_angle)
    fn, fy, _ = contact_forces(packed, position, orientation, velocity, omega, angle)
    return angle, stuck_angle, fn, fy


@kernel
def steer_phase(step: int, advance_actuator: bool, angle: float, stuck_angle: float,
                target: float, fault: int, fault_value: float, fault_step: int, gain: float,
                max_step: float, max_angle: float) -> tuple[float, float]:
    """The actuator's part of a step: (angle, stuck angle) over [t_{k-1}, t_k]."""
    if advance_actuator:
        active = fault if step >= fault_step else F_NONE
        angle, stuck_angle = actuate(angle, target, active, fault_value, stuck_angle, gain,
                                     max_step, max_angle)
    return angle, stuck_angle


@kernel
def wheel_corner_step(step: int, advance_actuator: bool, angle: float, stuck_angle: float,
                      target: float, fault: int, fault_value: float, fault_step: int,
                      gain: float, max_step: float, max_angle: float,
                      packed: npt.NDArray[np.float64], velocity_x: float, velocity_y: float,
                      load: float, inclination: float, previous_slip: float, dt: float
                      ) -> tuple[float, float, float, float, float]:
    """``corner_step`` on the multibody plant: the actuator as there, then the tire forces
    for the wheel state the plant reports (its vertical load is the corner's F_N).
    Returns (angle, stuck angle, F_N, F_y, α)."""
    angle, stuck_angle = steer_phase(step, advance_actuator, angle, stuck_angle, target, fault,
                                     fault_value, fault_step, gain, max_step, max_angle)
    fy, alpha = wheel_forces(packed, angle, velocity_x, velocity_y, load, inclination,
                             previous_slip, dt)
    return angle, stuck_angle, load, fy, alpha


@kernel
def full_corner_step(step: int, advance_actuator: bool, angle: float, stuck_angle: float,
                     target: float, fault: int, fault_value: float, fault_step: int,
                     gain: float, max_step: float, max_angle: float,
                     packed: npt.NDArray[np.float64], position: Vec3, orientation: Quat,
                     velocity: Vec3, omega: Vec3, wheel: npt.NDArray[np.float64],
                     wheel_packed: npt.NDArray[np.float64], request: float, dt: float
                     ) -> tuple[float, float, float, float, float]:
    """``corner_step`` of the corner that drives and brakes: the actuator as there, then its
    wheel over [t_k, t_{k+1}] for the chassis state of step k (``corner_wheel``), towards the
    torque ``request`` in force. Returns (angle, stuck angle, F_N, F_x, F_y)."""
    angle, stuck_angle = steer_phase(step, advance_actuator, angle, stuck_angle, target, fault,
                                     fault_value, fault_step, gain, max_step, max_angle)
    fn, vh_x, vh_y = contact_point(packed, position, orientation, velocity, omega)
    vx, vy = wheel_frame(vh_x, vh_y, angle)
    if step == 0:
        start_rolling(wheel, wheel_packed, vx)
    fx, fy = wheel_phase(wheel, wheel_packed, packed, vx, vy, fn, request, dt,
                         fault if step >= fault_step else F_NONE)
    return angle, stuck_angle, fn, fx, fy


@kernel
def full_wheel_corner_step(step: int, advance_actuator: bool, angle: float,
                           stuck_angle: float, target: float, fault: int, fault_value: float,
                           fault_step: int, gain: float, max_step: float, max_angle: float,
                           packed: npt.NDArray[np.float64], velocity_x: float,
                           velocity_y: float, load: float, inclination: float,
                           wheel: npt.NDArray[np.float64],
                           wheel_packed: npt.NDArray[np.float64], request: float, dt: float
                           ) -> tuple[float, float, float, float, float]:
    """``full_corner_step`` on the multibody plant, from the wheel state it reports (the
    contact velocity in the hub's frame, the tire's load, the inclination γ: its camber
    thrust as the held corner's, a shift of the slip angle)."""
    angle, stuck_angle = steer_phase(step, advance_actuator, angle, stuck_angle, target, fault,
                                     fault_value, fault_step, gain, max_step, max_angle)
    vx, vy = wheel_frame(velocity_x, velocity_y, angle)
    if step == 0:
        start_rolling(wheel, wheel_packed, vx)
    shift = camber_shift(packed, inclination, load)
    fx, fy = wheel_phase(wheel, wheel_packed, packed, vx, vy, load, request, dt,
                         fault if step >= fault_step else F_NONE, shift)
    return angle, stuck_angle, load, fx, fy




@dataclass(frozen=True, slots=True)
class CornerStatus:
    """What the diagnostics report."""

    fallback: str  # "", "hold" or "neutral"
    fault: str
    command_age: float  # sim time since the command in force was sent [s]; inf if none
    rejected_commands: int
    saturated_commands: int
    missed_commands: int
    health: int = 0  # the health bits in force (faults.H_*)


class CornerModule:
    """One corner: ``longitudinal`` makes it the full corner (its wheel spins, drives and
    brakes: ``corner_wheel``; ABS and traction control switchable), else the thesis's
    steering corner at held speed."""

    def __init__(self, params: VehicleParams, corner: Corner, *,
                 command_max_age: float = 0.05, front_hold_time: float = 1.0,
                 longitudinal: bool = False, abs_on: bool = True,
                 tcs_on: bool = True, friction: float | None = None) -> None:
        for name, value in (("command_max_age", command_max_age),
                            ("front_hold_time", front_hold_time)):
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name}: must be >= 0 s, got {value!r}")
        self.params = params
        self.corner = corner
        self.geometry = constants(params).corner(corner)
        self.packed = corner_params(params, self.geometry)
        if friction is not None:  # the road's μ under this corner (μ-split), else the car's
            self.packed[P_MU] = _check_friction(friction)
        actuator = params.actuator_front if corner.is_front else params.actuator_rear
        self._dt = params.simulation.dt
        self.actuator = ActuatorStep.create(actuator, self._dt)
        self._max_angle = actuator.max_angle
        # Ages are counted in whole steps: deterministic, no float comparisons of times.
        self._max_age_steps = round(command_max_age / self._dt)
        self._hold_steps = round(front_hold_time / self._dt)
        self.angle = 0.0
        self.command = 0.0
        self.command_step: int | None = None  # step the command in force was sent for
        self.rejected_commands = 0
        self.saturated_commands = 0
        self.missed_commands = 0
        self.fault = NO_FAULT
        self.fault_step = 0
        self.fallback = ""
        self._stuck_angle = math.nan  # set when a stuck fault freezes the wheel
        self._last_step: int | None = None
        self._slip = math.nan  # α of the last step (multibody plant: relaxation state)
        # The full corner: its wheel (state and constants), the torque request in force.
        self.wheel_packed: npt.NDArray[np.float64] | None = None
        self.wheel = np.zeros(0)
        self.torque_request = 0.0
        self.torque_step: int | None = None  # the step the request in force was sent for
        self.rejected_torques = 0
        if longitudinal:
            self.wheel_packed = wheel_params(params, corner, abs_on=abs_on, tcs_on=tcs_on)
            self.wheel = initial_wheel(self.wheel_packed, params.simulation.speed)

    @property
    def longitudinal(self) -> bool:
        return self.wheel_packed is not None

    def set_torque_request(self, torque: float, step: int | None = None) -> None:
        """Accept a signed wheel-torque request [N*m] sent for ``step`` (> 0 drives, < 0
        brakes; the motor and the brake saturate it); a non-finite one is rejected, the last
        stays in force. One older than ``command_max_age`` gives way to no torque."""
        if not math.isfinite(torque):
            self.rejected_torques += 1
            return
        self.torque_request = torque
        self.torque_step = step

    def torque_in_force(self, step: int) -> float:
        """The request in force at ``step`` (the watchdog's 0 N*m once it is too old)."""
        if self.torque_step is not None and (step - 1) - self.torque_step > self._max_age_steps:
            return 0.0
        return self.torque_request

    def set_command(self, angle: float, step: int | None = None) -> None:
        """Accept a road-wheel angle command [rad] sent for ``step``."""
        if not math.isfinite(angle):
            self.rejected_commands += 1
            return
        if abs(angle) > self._max_angle:
            self.saturated_commands += 1
        self.command = saturate_command(angle, self._max_angle)
        self.command_step = step

    def set_fault(self, fault: Fault) -> None:
        """Inject ``fault`` (ValueError if its offset exceeds the actuator's range, or if it
        is the wheel's and the corner is not the full one)."""
        if fault.kind is FaultKind.OFFSET and abs(fault.value) > self.actuator.max_angle:
            raise ValueError(f"fault: offset {fault.value!r} rad exceeds the actuator's range "
                             f"(±{self.actuator.max_angle:g} rad)")
        if fault.kind.wheel and not self.longitudinal:
            raise ValueError(f"fault: {fault.kind.value} is a fault of the wheel's motor or "
                             "brake: it needs the full corner (--longitudinal)")
        self.fault = fault
        self.fault_step = self.params.simulation.step_at(fault.start)  # first step it acts in
        self._stuck_angle = math.nan

    def health(self, step: int) -> int:
        """The health bits (``faults.H_*``) the corner reports at ``step``: its fault's, once
        it acts."""
        return self.fault.health if step >= self.fault_step else 0

    def command_age_steps(self, step: int) -> float:
        """Steps between the command in force and the one step k-1 should have brought."""
        if self.command_step is None:
            return math.inf
        return (step - 1) - self.command_step

    def _target(self, step: int) -> float:
        age = self.command_age_steps(step)
        if age <= self._max_age_steps:
            self.fallback = ""
            return self.command
        if not self.corner.is_front:
            self.fallback = "neutral"
            return 0.0
        if self.command_step is not None and age <= self._max_age_steps + self._hold_steps:
            self.fallback = "hold"
            return self.command
        self.fallback = "neutral"
        return 0.0

    def step(self, state: ChassisState) -> CornerReport:
        """Answer exchange step ``state.step`` (simple plant: the corner's own suspension)."""
        previous = self.angle
        advance = self._last_step is not None
        target = self._target(state.step) if advance else self.command
        act = self.actuator
        if self.wheel_packed is not None:
            self.angle, self._stuck_angle, fn, fx, fy = full_corner_step(
                state.step, advance, self.angle, self._stuck_angle, target,
                self.fault.kind.code, self.fault.value, self.fault_step, act.gain,
                act.max_step, act.max_angle, self.packed, state.position, state.orientation,
                state.linear_velocity, state.angular_velocity, self.wheel, self.wheel_packed,
                self.torque_in_force(state.step), self._dt)
            return self._report(state.step, previous, fn, fy, fx)
        self.angle, self._stuck_angle, fn, fy = corner_step(
            state.step, advance, self.angle, self._stuck_angle, target, self.fault.kind.code,
            self.fault.value, self.fault_step, act.gain, act.max_step, act.max_angle,
            self.packed, state.position, state.orientation, state.linear_velocity,
            state.angular_velocity)
        return self._report(state.step, previous, fn, fy)

    def step_wheel(self, wheel: WheelState) -> CornerReport:
        """Answer exchange step ``wheel.step`` on the multibody plant (its wheel state)."""
        previous = self.angle
        advance = self._last_step is not None
        target = self._target(wheel.step) if advance else self.command
        act = self.actuator
        vx, vy = wheel.contact_velocity
        if self.wheel_packed is not None:
            self.angle, self._stuck_angle, fn, fx, fy = full_wheel_corner_step(
                wheel.step, advance, self.angle, self._stuck_angle, target,
                self.fault.kind.code, self.fault.value, self.fault_step, act.gain,
                act.max_step, act.max_angle, self.packed, vx, vy, wheel.vertical_load,
                wheel.inclination, self.wheel, self.wheel_packed,
                self.torque_in_force(wheel.step), self._dt)
            return self._report(wheel.step, previous, fn, fy, fx)
        self.angle, self._stuck_angle, fn, fy, self._slip = wheel_corner_step(
            wheel.step, advance, self.angle, self._stuck_angle, target, self.fault.kind.code,
            self.fault.value, self.fault_step, act.gain, act.max_step, act.max_angle,
            self.packed, vx, vy, wheel.vertical_load, wheel.inclination, self._slip, self._dt)
        return self._report(wheel.step, previous, fn, fy)

    def _report(self, step: int, previous: float, fn: float, fy: float,
                fx: float | None = None) -> CornerReport:
        self._last_step = step
        rate = (self.angle - previous) / self._dt
        if fx is None:
            return CornerReport(step, self.angle, rate, fn, fy)
        return CornerReport(step, self.angle, rate, fn, fy, fx, float(self.wheel[W_OMEGA]),
                            float(self.wheel[W_ANGLE]), self.health(step),
                            friction_of(self.wheel))

    def status(self, step: int) -> CornerStatus:
        age = self.command_age_steps(step)
        return CornerStatus(
            fallback=self.fallback,
            fault=self.fault.kind.value,
            command_age=age * self._dt if math.isfinite(age) else math.inf,
            rejected_commands=self.rejected_commands,
            saturated_commands=self.saturated_commands,
            missed_commands=self.missed_commands,
            health=self.health(step),
        )


def _check_friction(mu: float) -> float:
    if not (math.isfinite(mu) and 0.0 < mu <= 2.0):
        raise ValueError(f"friction: the road's μ under a corner must be in (0, 2], got {mu!r}")
    return mu


def warm_up(params: VehicleParams, plant: str = "simple") -> None:
    """Step a throwaway module (every fault kind) so that its kernels are compiled/loaded;
    on the multibody ``plant`` through ``step_wheel``."""
    from acm_vehicle_model.rigid_body import initial_state, to_wire

    corrected_command(0.01, 0.001)  # the front corners' driver + correction (corner_node)
    state = to_wire(0, initial_state(params))
    wheel = WheelState(0, (0.0, 0.0, 0.0), (params.simulation.speed, 0.0), 4000.0, 0.0)
    for kind in (k for k in FaultKind if not k.wheel):
        module = CornerModule(params, Corner.RL)
        module.set_fault(Fault(kind, 0.5 * module.actuator.max_angle))  # within range
        module.set_command(0.01, 0)
        if plant == "multibody":
            module.step_wheel(wheel)
            module.step_wheel(replace(wheel, step=1))
        else:
            module.step(state)
            module.step(replace(state, step=1))
    if all(getattr(params, section) is not None for section in FULL_CORNER_SECTIONS):
        full = CornerModule(params, Corner.RL, longitudinal=True)  # the full corner's too
        full.set_torque_request(-100.0, 0)
        if plant == "multibody":
            full.step_wheel(replace(wheel, inclination=0.01))
            full.step_wheel(replace(wheel, step=1, inclination=0.01))
        else:
            full.step(state)
            full.step(replace(state, step=1))
