"""Side-wind gust with the steering fixed: the disturbance a yaw controller exists for.

Straight ahead (δf = 0 throughout) through a crosswind section (``aero.Crosswind``): wind of
``wind_speed`` m/s from the left over ``length`` metres of road from X = ``start`` (the car
reaches it after start / v seconds: 2.8 s at 90 km/h with the defaults). In the spirit of
ISO 12021 (crosswind sensitivity, open loop): the figures are the peak yaw rate and the lateral
drift over the section.
"""

from __future__ import annotations

from dataclasses import dataclass

from acm_vehicle_model.aero import Crosswind


@dataclass(frozen=True)
class WindSection:
    """The keys of a side-wind manoeuvre's crosswind section, with their defaults, checked when
    the manoeuvre is made (``check_wind``), and the ``Crosswind`` they describe: ``side_wind``
    and ``side_wind_driven`` derive from it (named first among the bases, so its keys follow a
    closed-loop base's). ``name`` is the manoeuvre's own (each sets it)."""

    wind_speed: float = 10.0
    start: float = 70.0
    length: float = 50.0
    name: str = ""

    def __post_init__(self) -> None:
        check_wind(self.name, self.wind_speed, self.start, self.length)

    @property
    def crosswind(self) -> Crosswind:
        return Crosswind(self.wind_speed, self.start, self.length)


@dataclass(frozen=True)
class SideWind(WindSection):
    name: str = "side_wind"
    duration: float = 8.0

    def front_steer(self, t: float) -> float:
        return 0.0


def check_wind(name: str, wind_speed: float, start: float, length: float) -> None:
    """ValueError naming the scenario and the key of a wind section out of range."""
    if not (-60.0 <= wind_speed <= 60.0):
        raise ValueError(f"scenario {name}: wind_speed must be in [-60, 60] m/s, got "
                         f"{wind_speed!r}")
    if not (length > 0.0 and start >= 0.0):
        raise ValueError(f"scenario {name}: start must be >= 0 m and length > 0 m, got "
                         f"start={start!r}, length={length!r}")
