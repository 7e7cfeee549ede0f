"""Manoeuvre library: the driver's road-wheel front steering angle δf(t) (pure core).

Angles are road-wheel angles [rad] (no steering-wheel ratio), positive = steer left.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol


class Manoeuvre(Protocol):
    @property
    def name(self) -> str: ...

    @property
    def duration(self) -> float:
        """Default length of the run [s]."""
        ...

    def front_steer(self, t: float) -> float: ...


@dataclass(frozen=True)
class Straight:
    name: str = "straight"
    duration: float = 10.0

    def front_steer(self, t: float) -> float:
        return 0.0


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


@dataclass(frozen=True)
class RepeatedLaneChange:
    """Straight driving with the thesis lane change every ``every`` seconds (soak test)."""

    every: float = 20.0
    lane_change: LaneChange = LaneChange()
    name: str = "soak"
    duration: float = 3600.0

    def front_steer(self, t: float) -> float:
        if not math.isfinite(t) or t < 0.0:
            return 0.0
        return self.lane_change.front_steer(math.fmod(t, self.every))


SCENARIOS: dict[str, Manoeuvre] = {
    m.name: m for m in (LaneChange(), StepSteer(), Straight(), RepeatedLaneChange())
}


def get(name: str) -> Manoeuvre:
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ValueError(
            f"scenario: unknown {name!r}; choose one of {', '.join(SCENARIOS)}"
        ) from None
