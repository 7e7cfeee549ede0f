"""Driving straight on a banked road (the thesis's road-slope case, sec. 1: "a vehicle
travelling on a sloped surface"; the full corner): the road falls to the right by ``bank``
[rad] (> 0: it rises to the left), the steering held straight, the driver holding the run's
speed. Gravity's component down the slope pushes the car sideways; the tires need a slip
angle to hold it, so the car drifts and turns down the slope unless something steers
against it. How far it drifts, and how much a controller takes out, are the figures."""

from __future__ import annotations

from dataclasses import dataclass

from .parked_on_grade import check_road


@dataclass(frozen=True)
class BankedRoad:
    bank: float = 0.05  # [rad] (2.9°: a 5 % crossfall)
    grade: float = 0.0
    name: str = "banked_road"
    duration: float = 6.0
    longitudinal = True

    def __post_init__(self) -> None:
        check_road(self.name, self.grade, self.bank)

    def front_steer(self, t: float) -> float:
        return 0.0
