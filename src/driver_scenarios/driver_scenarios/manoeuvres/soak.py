"""Straight driving with the thesis lane change every 20 s (the soak test)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .lane_change import LaneChange


@dataclass(frozen=True)
class RepeatedLaneChange:
    """Straight driving with the thesis lane change every ``every`` seconds (soak test)."""

    every: float = 20.0
    lane_change: LaneChange = field(default_factory=LaneChange)
    name: str = "soak"
    duration: float = 3600.0

    def front_steer(self, t: float) -> float:
        if not math.isfinite(t) or t < 0.0:
            return 0.0
        return self.lane_change.front_steer(math.fmod(t, self.every))
