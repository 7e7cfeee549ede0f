"""Steering actuator of one corner module: first-order lag, rate limit and angle limit.

The thesis closed a PI loop on the actuator force in ADAMS (section 6.2) to obtain the wanted
angle; we model the closed loop as a first-order lag of time constant τ, discretised exactly for
a command held over the exchange step (zero-order hold), followed by the rate and angle limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .params import Actuator


@dataclass(frozen=True)
class ActuatorStep:
    """Precomputed constants of the discrete actuator for one step length."""

    gain: float  # 1 − exp(−dt/τ); 1 for τ = 0 (no lag)
    max_step: float  # rate limit × dt [rad]
    max_angle: float  # [rad]

    @classmethod
    def create(cls, actuator: Actuator, dt: float) -> ActuatorStep:
        tau = actuator.time_constant
        gain = 1.0 if tau == 0.0 else -math.expm1(-dt / tau)
        return cls(gain=gain, max_step=actuator.max_rate * dt, max_angle=actuator.max_angle)

    def advance(self, angle: float, command: float) -> float:
        """Angle after one step from ``angle`` with ``command`` held over the step."""
        step = self.gain * (command - angle)
        if step > self.max_step:
            step = self.max_step
        elif step < -self.max_step:
            step = -self.max_step
        new = angle + step
        if new > self.max_angle:
            return self.max_angle
        if new < -self.max_angle:
            return -self.max_angle
        return new


def saturate(command: float, actuator: Actuator) -> float:
    """Clamp a command to the actuator's angle range."""
    return max(-actuator.max_angle, min(actuator.max_angle, command))
