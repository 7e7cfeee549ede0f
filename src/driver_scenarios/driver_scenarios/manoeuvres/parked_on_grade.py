"""A car parked on a grade (the full corner): at rest on a road rising at ``grade`` (tan of
the angle, 10 %: 5.7°) along its heading, the brake pedal held at ``pedal`` from the start.
Each tread's deflection is a spring at standstill (docs/corner.md): the brakes hold the
wheels, the tires hold the car; how far it creeps is the figure."""

from __future__ import annotations

from dataclasses import dataclass

from .acceleration import check_start_speed
from .straight_braking import check_pedal


@dataclass(frozen=True)
class ParkedOnGrade:
    grade: float = 0.10
    pedal: float = 0.5  # brake pedal, 0..1
    start_speed: float = 0.0  # [m/s]
    name: str = "parked_on_grade"
    duration: float = 10.0
    longitudinal = True

    def __post_init__(self) -> None:
        check_pedal(self.name, self.pedal, 0.0)
        check_road(self.name, self.grade, 0.0)
        check_start_speed(self.name, self.start_speed)

    def front_steer(self, t: float) -> float:
        return 0.0

    def pedals(self, t: float) -> tuple[float, float]:
        """(accelerator, brake): the brake held throughout."""
        return 0.0, self.pedal


def check_road(name: str, grade: float, bank: float) -> None:
    """ValueError naming the scenario and the key of a road too steep to model: a grade
    within ±100 % (45°), a bank within ±0.5 rad (29°)."""
    if not -1.0 <= grade <= 1.0:
        raise ValueError(f"scenario {name}: grade must be in [-1, 1] (tan of the angle), "
                         f"got {grade!r}")
    if not -0.5 <= bank <= 0.5:
        raise ValueError(f"scenario {name}: bank must be in [-0.5, 0.5] rad, got {bank!r}")
