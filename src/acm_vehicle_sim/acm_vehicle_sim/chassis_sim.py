"""The chassis side of the lockstep exchange (pure core, used by the node and in-process).

It owns the body state, turns the four corner reports of step k into the state of step k+1,
records the time series and keeps the digest: SHA-256 over the body state (12 float64,
little-endian) at every exchange step.
"""

from __future__ import annotations

import hashlib
import math
import random
import struct
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from acm_vehicle_model.chassis import (
    N_STATES,
    ChassisModel,
    WheelLoad,
    body_slip,
    initial_state,
    to_wire,
)
from acm_vehicle_model.params import VehicleParams
from acm_vehicle_model.wire import ChassisState, CornerReport

_STATE_PACK = struct.Struct(f"<{N_STATES}d")

# Recorded per step: time, 12 states, β, then per corner (δ, F_N, F_y).
CORNER_FIELDS = ("steer_angle", "normal_force", "lateral_force")
N_COLUMNS = 1 + N_STATES + 1 + 4 * len(CORNER_FIELDS)


@dataclass(frozen=True, slots=True)
class ImuSample:
    step: int
    angular_velocity: tuple[float, float, float]  # gyro, body frame [rad/s]
    linear_acceleration: tuple[float, float, float]  # specific force, body frame [m/s²]


class ChassisSim:
    def __init__(self, params: VehicleParams, *, steps: int, gyro_noise_std: float = 0.0,
                 noise_seed: int = 0) -> None:
        if not math.isfinite(gyro_noise_std) or gyro_noise_std < 0.0:
            raise ValueError(f"gyro_noise_std: must be >= 0 rad/s, got {gyro_noise_std!r}")
        self.params = params
        self.model = ChassisModel(params)
        self.dt = params.simulation.dt
        self.dt_ns = params.simulation.dt_ns
        self.substeps = params.simulation.physics_substeps
        self.x = initial_state(params)
        self.step = 0
        self._noise_std = gyro_noise_std
        self._rng = random.Random(noise_seed)
        self._hash = hashlib.sha256()
        # Preallocated: recording an hour-long run does not grow the process.
        self._series = np.full((steps + 1, N_COLUMNS), np.nan)
        self._recorded = 0
        self._last_loads: tuple[WheelLoad, ...] | None = None

    @property
    def time_ns(self) -> int:
        return self.step * self.dt_ns

    def wire_state(self) -> ChassisState:
        return to_wire(self.step, self.x)

    def beta(self) -> float:
        return body_slip(self.x)

    def imu(self) -> ImuSample:
        """Gyro and accelerometer for the current step (specific force from the last loads)."""
        p, q, r = self.x[9], self.x[10], self.x[11]
        if self._noise_std > 0.0:
            p += self._rng.gauss(0.0, self._noise_std)
            q += self._rng.gauss(0.0, self._noise_std)
            r += self._rng.gauss(0.0, self._noise_std)
        if self._last_loads is None:
            accel = (0.0, 0.0, self.params.environment.gravity)
        else:
            accel = self.model.specific_force(self.x, self._last_loads)
        return ImuSample(self.step, (p, q, r), accel)

    def record(self, reports: Sequence[CornerReport]) -> None:
        """Record step k: its state (into the digest) and the corners' answers."""
        for rep in reports:
            if rep.step != self.step:
                raise ValueError(f"corner report for step {rep.step} at step {self.step}")
        if self._recorded >= len(self._series):
            raise ValueError(f"step {self.step}: beyond the {len(self._series) - 1} steps "
                             "this run was sized for")
        self._hash.update(_STATE_PACK.pack(*self.x))
        row: list[float] = [self.time_ns * 1e-9, *self.x, self.beta()]
        for rep in reports:
            row += (rep.steer_angle, rep.normal_force, rep.lateral_force)
        self._series[self._recorded] = row
        self._recorded += 1

    def advance(self, reports: Sequence[CornerReport]) -> None:
        """Integrate from step k to k+1 with the corner forces of step k held (ZOH)."""
        loads = tuple(WheelLoad(r.steer_angle, r.normal_force, r.lateral_force) for r in reports)
        self.x = self.model.step(self.x, loads, self.dt, self.substeps)
        self._last_loads = loads
        self.step += 1

    @property
    def digest(self) -> str:
        return self._hash.hexdigest()

    def series(self) -> np.ndarray:
        return self._series[: self._recorded].copy()
