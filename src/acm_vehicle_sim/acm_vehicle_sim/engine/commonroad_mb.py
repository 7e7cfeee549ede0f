"""Peer baseline for ``acm-sim bench``: CommonRoad's multi-body model on the thesis lane change.

Runs ``vehiclemodels.vehicle_dynamics_mb`` (commonroad-vehicle-models 3.0.2, 29 states) with
``parameters_vehicle2()`` (BMW 320i), started straight at 25 m/s by ``init_mb``, through
``LaneChange`` from driver_scenarios. Integration is classical fixed-step RK4 in plain Python,
four calls of ``vehicle_dynamics_mb`` per step, so the timing is that of CommonRoad's own code.

Input mapping: CommonRoad's input is u = [steering velocity, longitudinal acceleration]. The
steering velocity is a one-step tracking law, (δf(t_{k+1}) − δ_model)/h, held over the step, so
the model's steering state follows our road-wheel angle to within RK4 error; CommonRoad clips it
internally (``steering_constraints``: ±0.4 rad/s, and 0 beyond ±1.066 rad, far above the
lane change's ≈ 0.004 rad/s peak rate). The acceleration is 0 (no drive torque: the car coasts).

Only used as the comparison figure in the benchmark; nothing else depends on it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from vehiclemodels.init_mb import init_mb  # type: ignore[import-untyped]
from vehiclemodels.parameters_vehicle2 import parameters_vehicle2  # type: ignore[import-untyped]
from vehiclemodels.vehicle_dynamics_mb import vehicle_dynamics_mb  # type: ignore[import-untyped]

from driver_scenarios.manoeuvres import LaneChange

SPEED = 25.0  # [m/s], 90 km/h
Y, DELTA, YAW_RATE = 1, 2, 5  # indices into CommonRoad's MB state vector


@dataclass(frozen=True)
class BaselineRun:
    name: str
    sim_time_s: float
    wall_time_s: float
    steps: int
    yaw_rate_peak_deg_s: float
    lateral_offset_m: float  # final global y

    @property
    def real_time_factor(self) -> float:
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0.0 else math.inf


def run_lane_change(duration: float = 10.0, rate_hz: float = 1000.0) -> BaselineRun:
    """Integrate the lane change; only the RK4 loop is timed."""
    manoeuvre = LaneChange()
    p = parameters_vehicle2()
    x: list[float] = [float(v) for v in init_mb([0.0, 0.0, 0.0, SPEED, 0.0, 0.0, 0.0], p)]
    h = 1.0 / rate_hz
    steps = round(duration * rate_hz)
    peak = 0.0

    def f(state: list[float], u: list[float]) -> list[float]:
        return list(vehicle_dynamics_mb(state, u, p))

    start = time.perf_counter()
    for k in range(steps):
        u = [(manoeuvre.front_steer((k + 1) * h) - x[DELTA]) / h, 0.0]
        k1 = f(x, u)
        k2 = f([xi + 0.5 * h * di for xi, di in zip(x, k1, strict=True)], u)
        k3 = f([xi + 0.5 * h * di for xi, di in zip(x, k2, strict=True)], u)
        k4 = f([xi + h * di for xi, di in zip(x, k3, strict=True)], u)
        x = [
            xi + h / 6.0 * (a + 2.0 * b + 2.0 * c + d)
            for xi, a, b, c, d in zip(x, k1, k2, k3, k4, strict=True)
        ]
        peak = max(peak, abs(x[YAW_RATE]))
    wall = time.perf_counter() - start

    return BaselineRun(
        name="commonroad_mb",
        sim_time_s=steps * h,
        wall_time_s=wall,
        steps=steps,
        yaw_rate_peak_deg_s=math.degrees(peak),
        lateral_offset_m=x[Y],
    )
