"""Sine with dwell (FMVSS 126 S7.9, UN R140 Annex 3 §5.9): the ESC oversteer test.

Source: FMVSS No. 126 S7.9 (49 CFR 571.126) and its Figure 1: a 0.7 Hz sine of the
steering-wheel angle with a 500 ms dwell at the second peak, at 80 ± 2 km/h (coasting in
the standard; here the model's constant speed). With f = frequency, A = amplitude
(road-wheel here; hand-wheel = road-wheel · steering ratio), d = dwell, τ = t − start and
s = direction (+1: the first lobe to the left, the standard's counter-clockwise run):

    δf = s·A·sin(2πfτ)              0 ≤ τ < 3/(4f)            (first half, second peak)
    δf = −s·A                       3/(4f) ≤ τ < 3/(4f) + d   (the dwell)
    δf = s·A·sin(2πf(τ − d))        3/(4f) + d ≤ τ < 1/f + d  (the last quarter)
    δf = 0                          otherwise

The steer ends at T0 = start + 1/f + d (1.929 s after the start at 0.7 Hz, 0.5 s); the
yaw-rate ratios are taken at T0 + 1.00 s and T0 + 1.75 s
(``acm_vehicle_model.standards.sine_with_dwell``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class SineWithDwell:
    """0.7 Hz sine with a 0.5 s dwell at its second peak; ``amplitude`` road-wheel [rad]."""

    amplitude: float = math.radians(1.0)
    frequency: float = 0.7
    dwell: float = 0.5
    start: float = 1.0
    direction: float = 1.0
    name: str = "sine_with_dwell"
    duration: float = 7.0

    @property
    def end_of_steer(self) -> float:
        """T0 [s]: the time the steer returns to zero."""
        return self.start + 1.0 / self.frequency + self.dwell

    def front_steer(self, t: float) -> float:
        tau = t - self.start
        f, d = self.frequency, self.dwell
        peak2 = 0.75 / f
        if not tau > 0.0 or tau >= 1.0 / f + d:
            return 0.0
        a = self.direction * self.amplitude
        if tau < peak2:
            return a * math.sin(2.0 * math.pi * f * tau)
        if tau < peak2 + d:
            return -a
        return a * math.sin(2.0 * math.pi * f * (tau - d))


@dataclass(frozen=True)
class SineWithDwellCoasting(SineWithDwell):
    """The sine with dwell as FMVSS 126 S7.9.2 runs it: the driver holds 80 km/h (the run's
    speed) until the steer starts, then releases the throttle: the car coasts through the
    test (the full corner; ``sine_with_dwell`` is the thesis model's constant-speed
    variant)."""

    name: str = "sine_with_dwell_coasting"
    longitudinal = True

    def pedals(self, t: float) -> tuple[float, float] | None:
        """(accelerator, brake) at time t; None while the driver holds the speed."""
        return None if t < self.start else (0.0, 0.0)
