"""Acceleration from rest (the full corner): the car stands, steering straight, until
``start``, then the accelerator is pressed to ``pedal`` and held. On a slippery road
traction control keeps each driven wheel's slip at the peak its friction estimate gives
(``--no-traction-control``: the wheels spin up). ``start_speed`` [m/s] is the speed it
starts at (0: at rest)."""

from __future__ import annotations

from dataclasses import dataclass

from .straight_braking import check_pedal


@dataclass(frozen=True)
class Acceleration:
    pedal: float = 1.0  # accelerator, 0..1
    start: float = 0.5  # [s]
    start_speed: float = 0.0  # [m/s]
    name: str = "acceleration"
    duration: float = 15.0
    longitudinal = True

    def __post_init__(self) -> None:
        check_pedal(self.name, self.pedal, self.start, "start")
        check_start_speed(self.name, self.start_speed)

    def front_steer(self, t: float) -> float:
        return 0.0

    def pedals(self, t: float) -> tuple[float, float]:
        """(accelerator, brake) at time t: nothing pressed before ``start``."""
        return (self.pedal, 0.0) if t >= self.start else (0.0, 0.0)


def check_start_speed(name: str, speed: float) -> None:
    if not 0.0 <= speed <= 100.0:
        raise ValueError(f"scenario {name}: start_speed must be in [0, 100] m/s, got {speed!r}")
