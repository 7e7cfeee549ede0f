"""In-process simulation: the same corner, chassis and driver cores as the node graph, called
in the order of the lockstep exchange, with the same one-step actuation delay.

Step k:  chassis publishes state k  ->  driver answers with δf(t_k)  ->  each corner advances its
actuator with the command of step k-1 and answers with its forces for state k  ->  the chassis
integrates to k+1 with those forces held.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from acm_corner_modules.corner_module import CornerModule
from acm_vehicle_model.corners import CORNERS
from acm_vehicle_model.params import VehicleParams
from driver_scenarios.manoeuvres import Manoeuvre

from .chassis_sim import ChassisSim
from .results import RunResult


@dataclass(frozen=True)
class RunConfig:
    params: VehicleParams
    manoeuvre: Manoeuvre
    duration: float
    gyro_noise_std: float = 0.0
    noise_seed: int = 0

    @property
    def steps(self) -> int:
        return round(self.duration / self.params.simulation.dt)


def simulate(config: RunConfig) -> RunResult:
    params = config.params
    start = time.perf_counter()
    chassis = ChassisSim(params, gyro_noise_std=config.gyro_noise_std,
                         noise_seed=config.noise_seed)
    corners = [CornerModule(params, c) for c in CORNERS]
    dt_ns = params.simulation.dt_ns
    for k in range(config.steps + 1):
        state = chassis.wire_state()
        chassis.imu()  # drawn every step so noisy runs match the graph
        front = config.manoeuvre.front_steer(k * dt_ns * 1e-9)
        reports = [corner.step(state) for corner in corners]
        chassis.record(reports)
        if k == config.steps:
            break
        chassis.advance(reports)
        for corner in corners:
            if corner.corner.is_front:
                corner.set_command(front)
    return RunResult(
        series=chassis.series(),
        digest=chassis.digest,
        wall_time_s=time.perf_counter() - start,
        scenario=config.manoeuvre.name,
        mode="inprocess",
        mu=params.environment.friction_coefficient,
        speed=params.simulation.speed,
        rate_hz=params.simulation.exchange_rate,
    )
