"""The chassis side of the lockstep exchange (pure core, used by the node and in-process).

It holds the plant (``acm_vehicle_model.plant``), turns the four corner reports of step k into
the state of step k+1, records the series and keeps the digest (``acm_vehicle_model.series``).
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from acm_vehicle_model.aero import Crosswind
from acm_vehicle_model.exchange import ChassisState, CornerReport
from acm_vehicle_model.jit import kernel
from acm_vehicle_model.params import VehicleParams
from acm_vehicle_model.plant import PLANTS, Plant, RigidBodyPlant
from acm_vehicle_model.rigid_body import Road
from acm_vehicle_model.series import (
    N_COLUMNS,
    N_FULL_COLUMNS,
    WHEEL_SPEEDS,
    Digest,
    record_row,
    record_wheels,
)


@dataclass(frozen=True, slots=True)
class ImuSample:
    step: int
    angular_velocity: tuple[float, float, float]  # gyro, body frame [rad/s]
    linear_acceleration: tuple[float, float, float]  # specific force, body frame [m/s²]


@kernel
def gyro_reading(rate: float, noise: float) -> float:
    """A gyro axis as read: the true rate plus its noise sample, the rate itself (keeping
    −0.0) when there is no noise — for the chassis node and the engine alike."""
    return rate + noise if noise != 0.0 else rate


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


def make_plant(kind: str, params: VehicleParams, wind: Crosswind | None = None,
               road: Road | None = None, start_speed: float | None = None) -> Plant:
    """The plant ``kind`` (one of ``PLANTS``) for ``params``, in ``wind`` if any; ``road``:
    the speed is free, on that road (the full corner), from ``start_speed`` [m/s] if given
    (else the run's speed)."""
    if kind == "simple":
        return RigidBodyPlant(params, wind, road, start_speed)
    if kind == "multibody":
        from acm_vehicle_model.multibody import MultibodyPlant  # MuJoCo only when asked

        return MultibodyPlant(params, wind, road, start_speed)
    raise ValueError(f"plant: unknown {kind!r}; choose one of {', '.join(PLANTS)}")


class ChassisSim:
    """The chassis of a run; ``road`` given: the full corner's free speed on that road (the
    corners' F_x act, the series has the wheel columns, the digest covers the wheels)."""

    def __init__(self, params: VehicleParams, *, steps: int, gyro_noise_std: float = 0.0,
                 noise_seed: int = 0, plant: Plant | str = "simple",
                 wind: Crosswind | None = None, road: Road | None = None,
                 start_speed: float | None = None) -> None:
        self.noise = GyroNoise(gyro_noise_std, noise_seed)
        self.params = params
        self.plant = (make_plant(plant, params, wind, road, start_speed)
                      if isinstance(plant, str) else plant)
        self.dt_ns = params.simulation.dt_ns
        self.longitudinal = road is not None
        self._digest = Digest()
        # Preallocated: recording an hour-long run does not grow the process.
        columns = N_FULL_COLUMNS if self.longitudinal else N_COLUMNS
        self._series = np.full((steps + 1, columns), np.nan)
        self._recorded = 0
        fields = 4 if self.longitudinal else 3  # (δ, F_N, F_y[, F_x]) per corner
        self._reported = np.zeros((4, fields))  # of the step recorded last
        self._loads = np.zeros((4, fields))  # of the step integrated last
        self._has_loads = False

    @property
    def step(self) -> int:
        return self.plant.step

    @property
    def time_ns(self) -> int:
        return self.step * self.dt_ns

    def wire_state(self) -> ChassisState:
        return self.plant.corner_inputs()

    def imu(self) -> ImuSample:
        """Gyro and accelerometer for the current step (specific force from the last loads)."""
        p, q, r = self.plant.state[9:12].tolist()
        n_p, n_q, n_r = self.noise.sample()
        gyro = (gyro_reading(p, n_p), gyro_reading(q, n_q), gyro_reading(r, n_r))
        if not self._has_loads:
            accel = (0.0, 0.0, self.params.environment.gravity)
        else:
            accel = self.plant.specific_force(self._loads)
        return ImuSample(self.step, gyro, accel)

    def record(self, reports: Sequence[CornerReport]) -> None:
        """Record step k: its state (into the digest) and the corners' answers."""
        for rep in reports:
            if rep.step != self.step:
                raise ValueError(f"corner report for step {rep.step} at step {self.step}")
        if self._recorded >= len(self._series):
            raise ValueError(f"step {self.step}: beyond the {len(self._series) - 1} steps "
                             "this run was sized for")
        row = self._series[self._recorded]
        loads = _fill_loads(self._reported, reports)
        record_row(row, self.time_ns * 1e-9, self.plant.state, loads)
        if self.longitudinal:
            record_wheels(row, loads[:, 3], np.array([r.wheel_speed for r in reports]))
            self._digest.add(np.concatenate([self.plant.digest_state, row[WHEEL_SPEEDS]]))
        else:
            self._digest.add(self.plant.digest_state)
        self._recorded += 1

    def advance(self, reports: Sequence[CornerReport]) -> None:
        """Integrate from step k to k+1 with the corner forces of step k held (ZOH)."""
        self._has_loads = True
        self.plant.integrate(_fill_loads(self._loads, reports))

    @property
    def digest(self) -> str:
        return self._digest.hexdigest()

    def series(self) -> npt.NDArray[np.float64]:
        return self._series[: self._recorded].copy()


def _fill_loads(loads: npt.NDArray[np.float64], reports: Sequence[CornerReport]
                ) -> npt.NDArray[np.float64]:
    """``loads`` (4, 3) := each corner's (δ, F_N, F_y), in corner order, and F_x where it
    has a fourth column; returns it."""
    for i, r in enumerate(reports):
        loads[i, 0], loads[i, 1], loads[i, 2] = r.steer_angle, r.normal_force, r.lateral_force
        if loads.shape[1] > 3:
            loads[i, 3] = r.longitudinal_force
    return loads


def warm_up(params: VehicleParams, plant: str = "simple") -> None:
    """Step a throwaway chassis so that its kernels are compiled/loaded before a run."""
    sim = ChassisSim(params, steps=1, gyro_noise_std=1e-3, plant=plant)
    reports = [CornerReport(0, 0.0, 0.0, 4000.0, 0.0) for _ in range(4)]
    sim.imu()
    sim.record(reports)
    sim.advance(reports)
    sim.imu()
