"""Straight braking: steering straight, the brake pedal pressed fully at ``brake_at`` and held
to standstill (the full corner: the speed is free, the car coasts until then). ``toe`` [rad]:
from ``brake_at`` the front wheels also toe in by it (maximum toe, the ACM's third brake:
the left wheel steers −toe, the right +toe; saturated at the actuator's range)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class StraightBraking:
    brake_at: float = 1.0  # [s]
    pedal: float = 1.0  # brake pedal, 0..1
    toe: float = 0.0  # [rad] front toe-in from brake_at
    name: str = "straight_braking"
    duration: float = 8.0
    longitudinal = True

    def __post_init__(self) -> None:
        check_pedal(self.name, self.pedal, self.brake_at)
        if not 0.0 <= self.toe <= 0.7:
            raise ValueError(f"scenario {self.name}: toe must be in [0, 0.7] rad, "
                             f"got {self.toe!r}")

    def front_steer(self, t: float) -> float:
        return 0.0

    def pedals(self, t: float) -> tuple[float, float]:
        """(accelerator, brake) at time t."""
        return 0.0, self.pedal if t >= self.brake_at else 0.0

    def toe_at(self, t: float) -> float:
        """The front toe-in at time t [rad]."""
        return self.toe if t >= self.brake_at else 0.0


def check_pedal(name: str, pedal: float, at: float, key: str = "brake_at") -> None:
    """ValueError naming the scenario and the key of a pedal out of range, or of its time
    (``key``) before the start."""
    if not 0.0 <= pedal <= 1.0:
        raise ValueError(f"scenario {name}: pedal must be in [0, 1], got {pedal!r}")
    if not at >= 0.0:
        raise ValueError(f"scenario {name}: {key} must be >= 0 s, got {at!r}")
