"""The yaw-rate controllers as pure, steppable cores (the nodes only wire topics to them).

Both read, at exchange step k, the gyro yaw rate, the driver's front-steer command and the
rear-wheel angle the corner modules report, and return the rear-steer command for step k
(applied by the rear corners from step k+1 on). See ``design.py`` for the sign conventions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .gains import Design
from .reference_model import DesiredYawRate


@dataclass(frozen=True, slots=True)
class ControllerInput:
    step: int
    yaw_rate: float  # gyro r [rad/s]
    front_command: float  # driver's δf [rad]
    rear_angle: float  # applied δr, mean of the rear corners' reported angles [rad]


@dataclass(frozen=True, slots=True)
class ControllerOutput:
    step: int
    rear_command: float  # δr [rad]
    yaw_rate_desired: float  # Ψ̇des [rad/s]
    yaw_rate_error: float  # ΔΨ̇ = Ψ̇ − Ψ̇des [rad/s]
    beta_estimate: float | None  # β̂ [rad] (LQG only)


class YawController:
    """Common part: the desired yaw rate, saturation and bumpless handover."""

    name = "base"

    def __init__(self, design: Design, *, max_angle: float, handover_time: float = 0.1) -> None:
        if not (math.isfinite(handover_time) and handover_time >= 0.0):
            raise ValueError(f"handover_time: must be >= 0 s, got {handover_time!r}")
        if not (math.isfinite(max_angle) and max_angle > 0.0):
            raise ValueError(f"max_angle: must be > 0 rad, got {max_angle!r}")
        self.design = design
        self.reference = DesiredYawRate(design.reference, design.dt)
        self.max_angle = max_angle
        self._decay = math.exp(-design.dt / handover_time) if handover_time > 0.0 else 0.0
        self._offset = 0.0
        self.last_raw = 0.0
        self.last: ControllerOutput | None = None
        self.rejected_inputs = 0

    def _law(self, inp: ControllerInput, error: float) -> tuple[float, float | None]:
        raise NotImplementedError

    def step(self, inp: ControllerInput) -> ControllerOutput:
        if not all(math.isfinite(v) for v in (inp.yaw_rate, inp.front_command, inp.rear_angle)):
            # A non-finite input would poison the reference and the estimate for good: skip
            # the step, keep the state, repeat the last command.
            self.rejected_inputs += 1
            last = self.last
            self.last = ControllerOutput(
                inp.step, 0.0 if last is None else last.rear_command,
                self.reference.value, 0.0 if last is None else last.yaw_rate_error,
                None if last is None else last.beta_estimate)
            return self.last
        desired = self.reference.value
        error = inp.yaw_rate - desired
        raw, beta = self._law(inp, error)
        self.reference.update(inp.front_command)
        self.last_raw = raw
        command = raw + self._offset
        self._offset *= self._decay
        command = max(-self.max_angle, min(self.max_angle, command))
        self.last = ControllerOutput(inp.step, command, desired, error, beta)
        return self.last

    def handover(self, previous_command: float | None) -> None:
        """Becoming active: start from the command in force, fade to our own law."""
        valid = previous_command is not None and math.isfinite(previous_command)
        self._offset = previous_command - self.last_raw if valid else 0.0  # type: ignore[operator]


class PController(YawController):
    """δr = P·(Ψ̇ − Ψ̇des) (thesis 7.2; P = 1.3 s; thesis signs: δr = P·ΔΨ̇)."""

    name = "p"

    def _law(self, inp: ControllerInput, error: float) -> tuple[float, float | None]:
        return self.design.p_gain * error, None


class LqgController(YawController):
    """Kalman estimate of the extended error state from ΔΨ̇ and δr; δr = −L ẑ (thesis 7.3)."""

    name = "lqg"

    def __init__(self, design: Design, *, max_angle: float, handover_time: float = 0.1) -> None:
        super().__init__(design, max_angle=max_angle, handover_time=handover_time)
        self._ad = np.array(design.estimator_a)
        self._bd = np.array(design.estimator_b)
        self._l = np.array(design.lq_gain)
        self._beta = np.array(design.beta_row)
        self.z = np.zeros(self._ad.shape[0])

    def _law(self, inp: ControllerInput, error: float) -> tuple[float, float | None]:
        z = self.z
        command = -float(self._l @ z)
        beta = float(self._beta @ z)
        self.z = self._ad @ z + self._bd @ np.array([inp.rear_angle, error])
        return command, beta


CONTROLLERS: dict[str, type[YawController]] = {"p": PController, "lqg": LqgController}


def create(name: str, design: Design, *, max_angle: float,
           handover_time: float = 0.1) -> YawController:
    try:
        cls = CONTROLLERS[name]
    except KeyError:
        raise ValueError(f"controller: unknown {name!r}; choose one of "
                         f"{', '.join(CONTROLLERS)}") from None
    return cls(design, max_angle=max_angle, handover_time=handover_time)
