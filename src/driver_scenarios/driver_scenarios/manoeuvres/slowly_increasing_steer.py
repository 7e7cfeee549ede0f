"""Slowly increasing steer (FMVSS 126 S7.6, UN R140 Annex 3 §5.6; also the steer input of
ISO 4138's constant-speed method): a hand-wheel ramp at constant speed.

Source: FMVSS No. 126 S7.6 (49 CFR 571.126): at 80 ± 2 km/h the steering wheel angle is
increased at 13.5 °/s until the lateral acceleration reaches about 0.5 g; the test gives
"A", the hand-wheel angle at 0.3 g (linear regression in the standard; here linear
interpolation, ``acm_vehicle_sim.studies.standard_tests``).

    δ_hw(t) = direction · rate · (t − start)   for start < t, at most ``max_angle``
    δf(t)   = δ_hw(t) / ratio                  (road wheel; ratio = params.steering.ratio)

The ratio is a field so the manoeuvre stays a pure function of t (the CLI spec carries it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class SlowlyIncreasingSteer:
    """Hand-wheel ramp of ``rate`` [rad/s] from ``start`` [s] up to ``max_angle`` [rad,
    hand-wheel], divided by the steering ``ratio``; ``direction`` +1 left, −1 right."""

    rate: float = math.radians(13.5)
    start: float = 1.0
    max_angle: float = math.radians(270.0)
    ratio: float = 15.5
    direction: float = 1.0
    name: str = "slowly_increasing_steer"
    duration: float = 12.0

    @property
    def amplitude(self) -> float:
        """The largest road-wheel angle [rad]: ``max_angle`` / ``ratio``."""
        return self.max_angle / self.ratio

    def hand_wheel(self, t: float) -> float:
        tau = t - self.start
        if not tau > 0.0:
            return 0.0
        return self.direction * min(self.rate * tau, self.max_angle)

    def front_steer(self, t: float) -> float:
        return self.hand_wheel(t) / self.ratio
