"""Manoeuvre library: the driver's road-wheel front steering angle δf(t) (pure core), one file
per manoeuvre.

Angles are road-wheel angles [rad] (the steering ratio is the caller's: ``params.steering``),
positive = steer left. A manoeuvre is named by a spec, ``NAME`` or ``NAME:KEY=VALUE,...``
(e.g. ``step_steer:amplitude=0.01,start=2``): the keys are its numeric fields, and
``spec(manoeuvre)`` writes the canonical spec back — what the CLI, the driver node's
``scenario`` parameter and a bag's custom data carry, so every reader rebuilds the same one.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Protocol

from acm_vehicle_model.aero import Crosswind

from ..closed_loop import ClosedLoop
from .acceleration import Acceleration
from .banked_road import BankedRoad
from .braking_in_turn import BrakingInTurn
from .chirp import Chirp
from .lane_change import LaneChange
from .mu_split_braking import MuSplitBraking
from .parked_on_grade import ParkedOnGrade
from .side_wind import SideWind
from .side_wind_driven import SideWindDriven
from .sine_with_dwell import SineWithDwell, SineWithDwellCoasting
from .slowly_increasing_steer import SlowlyIncreasingSteer
from .soak import RepeatedLaneChange
from .step_steer import StepSteer
from .straight import Straight
from .straight_braking import StraightBraking


class Manoeuvre(Protocol):
    @property
    def name(self) -> str: ...

    @property
    def duration(self) -> float:
        """Default length of the run [s]."""
        ...

    def front_steer(self, t: float) -> float: ...


SCENARIOS: dict[str, Manoeuvre] = {
    m.name: m for m in (LaneChange(), StepSteer(), Straight(), RepeatedLaneChange(),
                        SideWind(), SideWindDriven(), SlowlyIncreasingSteer(),
                        SineWithDwell(), Chirp(),
                        ClosedLoop("iso3888_1", "iso3888_1", 9.0),
                        ClosedLoop("iso3888_2", "iso3888_2", 5.5),
                        StraightBraking(), MuSplitBraking(), BrakingInTurn(), Acceleration(),
                        ParkedOnGrade(), BankedRoad(), SineWithDwellCoasting(),
                        ClosedLoop("iso3888_2_coasting", "iso3888_2", 5.5, coast=True))
}


def crosswind(manoeuvre: Manoeuvre) -> Crosswind | None:
    """The wind section a manoeuvre drives through (``side_wind``, ``side_wind_driven``),
    None for the others."""
    wind = getattr(manoeuvre, "crosswind", None)
    return wind if isinstance(wind, Crosswind) else None


def get(text: str) -> Manoeuvre:
    """The manoeuvre of spec ``text`` (ValueError naming the scenario or the key)."""
    name, _, args = text.partition(":")
    try:
        base = SCENARIOS[name]
    except KeyError:
        raise ValueError(
            f"scenario: unknown {name!r}; choose one of {', '.join(SCENARIOS)}"
        ) from None
    if not args:
        return base
    keys = _numeric_fields(base)
    changes: dict[str, float] = {}
    for item in args.split(","):
        key, eq, value = item.partition("=")
        if key not in keys or not eq:
            raise ValueError(f"scenario {name}: {item!r} is not KEY=VALUE with KEY one of "
                             f"{', '.join(keys) or '(none)'}")
        try:
            number = float(value)
        except ValueError:
            raise ValueError(f"scenario {name}: {key}={value!r} is not a number") from None
        if not math.isfinite(number):
            raise ValueError(f"scenario {name}: {key} must be finite, got {value!r}")
        changes[key] = number
    made: Manoeuvre = dataclasses.replace(base, **changes)  # type: ignore[type-var]
    return made


def spec(manoeuvre: Manoeuvre) -> str:
    """The canonical spec of ``manoeuvre``: its name, then each numeric field that differs
    from the registered default (``repr`` of the float: ``get`` rebuilds the same bits)."""
    base = SCENARIOS.get(manoeuvre.name)
    if base is None or not dataclasses.is_dataclass(manoeuvre):
        return manoeuvre.name
    changed = [f"{key}={getattr(manoeuvre, key)!r}" for key in _numeric_fields(base)
               if getattr(manoeuvre, key) != getattr(base, key)]
    return manoeuvre.name + (":" + ",".join(changed) if changed else "")


def _numeric_fields(manoeuvre: Any) -> list[str]:
    if not dataclasses.is_dataclass(manoeuvre):
        return []
    return [f.name for f in dataclasses.fields(manoeuvre)
            if isinstance(getattr(manoeuvre, f.name), float)]


__all__ = ["SCENARIOS", "Acceleration", "BankedRoad", "BrakingInTurn", "LaneChange",
           "Manoeuvre", "MuSplitBraking", "ParkedOnGrade", "RepeatedLaneChange", "SideWind",
           "SideWindDriven", "SineWithDwellCoasting", "StepSteer", "Straight",
           "StraightBraking", "crosswind", "get", "spec"]
