"""The chassis side of the lockstep exchange (pure core, used by the node and in-process).

It owns the body state, turns the four corner reports of step k into the state of step k+1,
records the time series and keeps the digest: SHA-256 over the body state (12 float64,
little-endian) at every exchange step.
"""

from __future__ import annotations

import hashlib
import math
import random
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from acm_vehicle_model.chassis import (
    N_STATES,
    chassis_params,
    initial_state,
    rk4_step,
    specific_force,
    to_wire,
)
from acm_vehicle_model.jit import kernel
from acm_vehicle_model.params import VehicleParams
from acm_vehicle_model.wire import ChassisState, CornerReport

# Recorded per step: time, 12 states, β, then per corner (δ, F_N, F_y).
CORNER_FIELDS = ("steer_angle", "normal_force", "lateral_force")
N_COLUMNS = 1 + N_STATES + 1 + 4 * len(CORNER_FIELDS)


@kernel
def record_row(row: npt.NDArray[np.float64], time_s: float, x: npt.NDArray[np.float64],
               loads: npt.NDArray[np.float64]) -> None:
    """One row of the series: t, the state, β = atan(vy / vx) (thesis eq. 6.1), then the
    (4, 3) corner loads (δ, F_N, F_y) row by row — for the node and the engine alike."""
    row[0] = time_s
    row[1:1 + N_STATES] = x
    row[1 + N_STATES] = math.atan2(x[7], x[6])
    for i in range(4):
        for j in range(3):
            row[2 + N_STATES + 3 * i + j] = loads[i, j]


@dataclass(frozen=True, slots=True)
class ImuSample:
    step: int
    angular_velocity: tuple[float, float, float]  # gyro, body frame [rad/s]
    linear_acceleration: tuple[float, float, float]  # specific force, body frame [m/s²]


class GyroNoise:
    """White noise on the three gyro axes, seeded: the same sequence in every path."""

    def __init__(self, std: float, seed: int) -> None:
        if not math.isfinite(std) or std < 0.0:
            raise ValueError(f"gyro_noise_std: must be >= 0 rad/s, got {std!r}")
        self.std = std
        self._rng = random.Random(seed)

    def sample(self) -> tuple[float, float, float]:
        """Noise (p, q, r) of the next step [rad/s]; all zero (no draw) for std = 0."""
        if self.std == 0.0:
            return (0.0, 0.0, 0.0)
        g = self._rng.gauss
        return (g(0.0, self.std), g(0.0, self.std), g(0.0, self.std))


class ChassisSim:
    def __init__(self, params: VehicleParams, *, steps: int, gyro_noise_std: float = 0.0,
                 noise_seed: int = 0) -> None:
        self.noise = GyroNoise(gyro_noise_std, noise_seed)
        self.params = params
        self._packed = chassis_params(params)
        self.dt = params.simulation.dt
        self.dt_ns = params.simulation.dt_ns
        self.substeps = params.simulation.physics_substeps
        self.x = np.array(initial_state(params))  # float64, little-endian like the digest
        self.step = 0
        self._hash = hashlib.sha256()
        # Preallocated: recording an hour-long run does not grow the process.
        self._series = np.full((steps + 1, N_COLUMNS), np.nan)
        self._recorded = 0
        self._reported = np.zeros((4, 3))  # per corner (δ, F_N, F_y) of the step recorded last
        self._loads = np.zeros((4, 3))  # per corner (δ, F_N, F_y) of the step integrated last
        self._has_loads = False

    @property
    def time_ns(self) -> int:
        return self.step * self.dt_ns

    def wire_state(self) -> ChassisState:
        return to_wire(self.step, self.x)

    def imu(self) -> ImuSample:
        """Gyro and accelerometer for the current step (specific force from the last loads)."""
        p, q, r = self.x[9:12].tolist()
        if self.noise.std > 0.0:
            n_p, n_q, n_r = self.noise.sample()
            p, q, r = p + n_p, q + n_q, r + n_r
        if not self._has_loads:
            accel = (0.0, 0.0, self.params.environment.gravity)
        else:
            accel = specific_force(self._packed, self.x, self._loads)
        return ImuSample(self.step, (p, q, r), accel)

    def record(self, reports: Sequence[CornerReport]) -> None:
        """Record step k: its state (into the digest) and the corners' answers."""
        for rep in reports:
            if rep.step != self.step:
                raise ValueError(f"corner report for step {rep.step} at step {self.step}")
        if self._recorded >= len(self._series):
            raise ValueError(f"step {self.step}: beyond the {len(self._series) - 1} steps "
                             "this run was sized for")
        self._hash.update(self.x.astype("<f8", copy=False).data)
        record_row(self._series[self._recorded], self.time_ns * 1e-9, self.x,
                   _fill_loads(self._reported, reports))
        self._recorded += 1

    def advance(self, reports: Sequence[CornerReport]) -> None:
        """Integrate from step k to k+1 with the corner forces of step k held (ZOH)."""
        self._has_loads = True
        self.x = rk4_step(self._packed, self.x, _fill_loads(self._loads, reports), self.dt,
                          self.substeps)
        self.step += 1

    @property
    def digest(self) -> str:
        return self._hash.hexdigest()

    def series(self) -> np.ndarray:
        return self._series[: self._recorded].copy()


def _fill_loads(loads: npt.NDArray[np.float64], reports: Sequence[CornerReport]
                ) -> npt.NDArray[np.float64]:
    """``loads`` (4, 3) := each corner's (δ, F_N, F_y), in corner order; returns it."""
    for i, r in enumerate(reports):
        loads[i, 0], loads[i, 1], loads[i, 2] = r.steer_angle, r.normal_force, r.lateral_force
    return loads


def warm_up(params: VehicleParams) -> None:
    """Step a throwaway chassis so that its kernels are compiled/loaded before a run."""
    sim = ChassisSim(params, steps=1)
    reports = [CornerReport(0, 0.0, 0.0, 4000.0, 0.0) for _ in range(4)]
    sim.record(reports)
    sim.advance(reports)
    sim.imu()
