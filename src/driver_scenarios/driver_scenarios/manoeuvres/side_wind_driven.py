"""Side-wind gust with the closed-loop driver: the second case of the crosswind test.

The gust of ``side_wind`` (same keys, same defaults), but the path-following driver
(``path_driver``) holds the car on a straight lane (the built-in course ``straight``: its
centre line y = 0, no cones) instead of a fixed steering wheel — how a yaw controller and a
driver share the correction (in the spirit of ISO 12021's closed-loop variant). The figures
are those of ``side_wind``: peak yaw rate and the lateral drift over the section.
"""

from __future__ import annotations

from dataclasses import dataclass

from acm_vehicle_model.aero import Crosswind

from ..closed_loop import ClosedLoop
from .side_wind import check_wind


@dataclass(frozen=True)
class SideWindDriven(ClosedLoop):
    name: str = "side_wind_driven"
    course: str = "straight"
    duration: float = 8.0
    wind_speed: float = 10.0
    start: float = 70.0
    length: float = 50.0

    def __post_init__(self) -> None:
        check_wind(self.name, self.wind_speed, self.start, self.length)

    @property
    def crosswind(self) -> Crosswind:
        return Crosswind(self.wind_speed, self.start, self.length)
