"""Side-wind gust with the closed-loop driver: the second case of the crosswind test.

The gust of ``side_wind`` (same keys, same defaults), but the path-following driver
(``path_driver``) holds the car on a straight lane (the built-in course ``straight``: its
centre line y = 0, no cones) instead of a fixed steering wheel — how a yaw controller and a
driver share the correction (in the spirit of ISO 12021's closed-loop variant). The figures
are those of ``side_wind``: peak yaw rate and the lateral drift over the section.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..closed_loop import ClosedLoop
from .side_wind import WindSection


@dataclass(frozen=True)
class SideWindDriven(WindSection, ClosedLoop):
    """The gust of ``side_wind`` on the closed-loop run: ``ClosedLoop``'s keys, then the wind
    section's (``WindSection``)."""

    name: str = "side_wind_driven"
    course: str = "straight"
    duration: float = 8.0
