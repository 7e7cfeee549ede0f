"""Steering actuator of one corner module: first-order lag, rate limit and angle limit.

The thesis closed a PI loop on the actuator force in ADAMS (section 6.2) to obtain the wanted
angle; we model the closed loop as a first-order lag of time constant τ, discretised exactly for
a command held over the exchange step (zero-order hold), followed by the rate and angle limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .jit import kernel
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
        return float(advance(float(angle), float(command), self.gain, self.max_step,
                             self.max_angle))


@kernel
def advance(angle: float, command: float, gain: float, max_step: float,
            max_angle: float) -> float:
    """One actuator step: lag towards ``command``, then the rate and the angle limit."""
    step = gain * (command - angle)
    if step > max_step:
        step = max_step
    elif step < -max_step:
        step = -max_step
    new = angle + step
    if new > max_angle:
        return max_angle
    if new < -max_angle:
        return -max_angle
    return new


@kernel
def corrected_command(driver: float, correction: float) -> float:
    """A front corner's command: the driver's δf plus a four-wheel-steering controller's
    correction Δδf [rad] (the driver's bits untouched where there is none)."""
    return driver + correction if correction != 0.0 else driver


@kernel
def saturate_command(command: float, max_angle: float) -> float:
    """A finite command clamped to ±max_angle (what the corner module accepts) [rad]."""
    if abs(command) > max_angle:
        return math.copysign(max_angle, command)
    return command
