"""Logarithmic sine sweep (chirp) of the front steer: the continuous-sinusoidal input of
ISO 7401:2011 (lateral transient response, frequency response) from 0.1 to 3 Hz.

Source: ISO 7401:2011 §6.3 (sinusoidal / random steer input, frequency response of yaw rate
and lateral acceleration to the steering-wheel angle up to at least 2 Hz; small amplitude in
the linear range). A sweep of instantaneous frequency f(τ) = f0·k^(τ/T), k = f1/f0, over
T = ``sweep`` seconds from ``start``:

    δf(t) = A·sin(φ(τ)),  φ(τ) = 2π·f0·T/ln k · (k^(τ/T) − 1),  0 < τ < T;  0 otherwise

A logarithmic sweep spends the same time per octave, so the low frequencies (long periods)
get enough cycles. The amplitude is road-wheel [rad]; mind the front actuator's rate
limit, peak rate 2π·f1·A (40 °/s allows A ≤ 2.1° at 3 Hz).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Chirp:
    amplitude: float = math.radians(0.5)
    f_start: float = 0.1
    f_end: float = 3.0
    sweep: float = 60.0
    start: float = 1.0
    name: str = "chirp"
    duration: float = 64.0

    def front_steer(self, t: float) -> float:
        tau = t - self.start
        if not tau > 0.0 or tau >= self.sweep:
            return 0.0
        k = self.f_end / self.f_start
        if k == 1.0:
            phase = 2.0 * math.pi * self.f_start * tau
        else:
            phase = (2.0 * math.pi * self.f_start * self.sweep / math.log(k)
                     * (k ** (tau / self.sweep) - 1.0))
        return self.amplitude * math.sin(phase)
