"""Ramp to a constant front steer and hold it (steady-state yaw-rate gain)."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class StepSteer:
    """Ramp to a constant front steer and hold it: the steady-state yaw-rate gain test."""

    amplitude: float = math.radians(0.2)
    start: float = 1.0
    ramp: float = 0.2
    name: str = "step_steer"
    duration: float = 10.0

    def front_steer(self, t: float) -> float:
        tau = t - self.start
        if tau <= 0.0:
            return 0.0
        if tau >= self.ramp:
            return self.amplitude
        return self.amplitude * tau / self.ramp
