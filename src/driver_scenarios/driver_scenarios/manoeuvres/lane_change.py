"""The thesis's lane change (Fig. 6.1): one sine period of front steer."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class LaneChange:
    """One full sine period of front steer (thesis Fig. 6.1): ±0.2° at 90 km/h.

    With the thesis's Kr ≈ 8 1/s this gives a yaw-rate peak of about 1.6 °/s and moves the car
    about 3.4 m sideways; the lane change is over 6.5 s into the run (~160 m). Its lateral
    acceleration, ≈ 0.69 m/s², is what μ = 0.07 can just carry: on ice the tires saturate.
    """

    amplitude: float = math.radians(0.2)
    start: float = 1.0
    period: float = 5.5
    name: str = "lane_change"
    duration: float = 10.0

    def front_steer(self, t: float) -> float:
        tau = t - self.start
        if tau <= 0.0 or tau >= self.period:
            return 0.0
        return self.amplitude * math.sin(2.0 * math.pi * tau / self.period)
