"""In-process simulation: the same corner, chassis, driver and controller cores as the node
graph, called in the order of the lockstep exchange, with the same one-step actuation delay.

Step k:  chassis publishes state k  ->  driver answers with δf(t_k)  ->  each corner advances
its actuator with the command of step k-1 and answers with its forces for state k  ->  the
yaw controller answers with δr(t_k) from the gyro, δf(t_k) and the rear angle of step k  ->
the chassis integrates to k+1 with the corner forces held.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from acm_corner_modules.corner_module import CornerModule, Fault
from acm_vehicle_model.corners import CORNERS, Corner
from acm_vehicle_model.params import VehicleParams
from driver_scenarios.manoeuvres import Manoeuvre
from yaw_controller.controllers import ControllerInput, YawController, create
from yaw_controller.gains import Design

from .chassis_sim import ChassisSim
from .results import RunResult


@dataclass(frozen=True)
class Swap:
    """Hot-standby swap: ``controller`` becomes active at the first step with t >= ``time``."""

    time: float
    controller: str


@dataclass(frozen=True)
class RunConfig:
    params: VehicleParams
    manoeuvre: Manoeuvre
    duration: float
    gyro_noise_std: float = 0.0
    noise_seed: int = 0
    controller: str | None = None  # active from the start: "p", "lqg" or None
    swaps: Sequence[Swap] = field(default_factory=tuple)
    design: Design | None = None
    handover_time: float = 0.1
    faults: Sequence[tuple[Corner, Fault]] = field(default_factory=tuple)

    @property
    def steps(self) -> int:
        return round(self.duration / self.params.simulation.dt)

    @property
    def controllers(self) -> list[str]:
        """Every controller of the run, in start order."""
        names = [] if self.controller is None else [self.controller]
        for swap in self.swaps:
            if swap.controller not in names:
                names.append(swap.controller)
        return names


def make_controllers(config: RunConfig) -> dict[str, YawController]:
    if not config.controllers:
        return {}
    design = config.design
    if design is None:
        from yaw_controller.design import design as compute_design
        design = compute_design(config.params)
    limit = config.params.actuator_rear.max_angle
    return {name: create(name, design, max_angle=limit, handover_time=config.handover_time)
            for name in config.controllers}


def simulate(config: RunConfig) -> RunResult:
    params = config.params
    controllers = make_controllers(config)
    start = time.perf_counter()
    chassis = ChassisSim(params, steps=config.steps, gyro_noise_std=config.gyro_noise_std,
                         noise_seed=config.noise_seed)
    corners = [CornerModule(params, c) for c in CORNERS]
    for which, fault in config.faults:
        corners[which].set_fault(fault)
    dt_ns = params.simulation.dt_ns
    active = config.controller
    swaps = sorted(config.swaps, key=lambda s: s.time)
    control_rows: list[tuple[float, ...]] = []
    for k in range(config.steps + 1):
        t = k * dt_ns * 1e-9
        state = chassis.wire_state()
        imu = chassis.imu()
        front = config.manoeuvre.front_steer(t)
        reports = [corner.step(state) for corner in corners]
        chassis.record(reports)
        rear_command: float | None = None
        if controllers:
            while swaps and t >= swaps[0].time:
                new = swaps.pop(0).controller
                previous = controllers[active].last if active is not None else None
                controllers[new].handover(None if previous is None else previous.rear_command)
                active = new
            rear = 0.5 * (reports[Corner.RL].steer_angle + reports[Corner.RR].steer_angle)
            inp = ControllerInput(k, imu.angular_velocity[2], front, rear)
            outputs = {name: c.step(inp) for name, c in controllers.items()}
            if active is not None:
                out = outputs[active]
                rear_command = out.rear_command
                beta = out.beta_estimate
                control_rows.append((t, list(controllers).index(active), out.rear_command,
                                     out.yaw_rate_desired, out.yaw_rate_error,
                                     np.nan if beta is None else beta))
        if k == config.steps:
            break
        chassis.advance(reports)
        for corner in corners:
            if corner.corner.is_front:
                corner.set_command(front, k)
            elif rear_command is not None:
                corner.set_command(rear_command, k)
    return RunResult(
        series=chassis.series(),
        digest=chassis.digest,
        wall_time_s=time.perf_counter() - start,
        scenario=config.manoeuvre.name,
        mode="inprocess",
        params=params,
        mu=params.environment.friction_coefficient,
        speed=params.simulation.speed,
        rate_hz=params.simulation.exchange_rate,
        controller=config.controller,
        control=np.asarray(control_rows, dtype=np.float64).reshape(-1, 6),
    )
