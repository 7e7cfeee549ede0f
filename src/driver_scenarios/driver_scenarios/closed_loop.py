"""Closed-loop manoeuvres (pure core): a cone course and the path-following driver.

A closed-loop manoeuvre satisfies the ``Manoeuvre`` protocol (``name``, ``duration``) and
marks itself with ``closed_loop = True``; it has no δf(t) (``front_steer`` is NaN): its driver
(``driver(params)``, a ``PathDriver``) answers each step from the vehicle state of that step.
The course is a built-in (``course``: ``iso3888_1``, ``iso3888_2``) unless ``course_file``
names a course YAML; ``driver_file`` a driver YAML (default: the packaged driver.yaml).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import numpy.typing as npt

from acm_vehicle_model.exchange import ChassisState
from acm_vehicle_model.params import VehicleParams, check_dimensions
from acm_vehicle_model.rigid_body import corner_inputs

from .courses import Course, Footprint, built_in, load_course
from .path_driver import PathDriver, load_driver


@dataclass(frozen=True)
class ClosedLoop:
    name: str
    course: str
    duration: float  # default run length [s] (the course at 60 km/h, with its run-in)
    course_file: str = ""
    driver_file: str = ""
    # The full corner: the driver holds the entry speed, then releases the throttle as the
    # car's front reaches the first gate's entry line (ISO 3888-2 sec. 7.2) and coasts.
    coast: bool = False
    closed_loop: ClassVar[bool] = True

    @property
    def longitudinal(self) -> bool:
        return self.coast

    def release_x(self, params: VehicleParams) -> float:
        """x of the CG [m] at which the car's front reaches the first gate (coasting from
        there); inf without gates or without ``coast``."""
        gates = self.layout(params).gates
        if not self.coast or not gates:
            return math.inf
        return gates[0].x - footprint(params).front

    def front_steer(self, t: float) -> float:
        """No open-loop δf: the driver steers from the state (NaN)."""
        return math.nan

    def layout(self, params: VehicleParams) -> Course:
        """The course for the vehicle of ``params`` (the ISO lane widths scale with its width)."""
        if self.course_file:
            return load_course(self.course_file)
        return built_in(self.course, check_dimensions(params).width)

    def driver(self, params: VehicleParams) -> PathDriver:
        return PathDriver(self.layout(params).centre_line, params.body.wheelbase,
                          load_driver(self.driver_file or None))


def footprint(params: VehicleParams) -> Footprint:
    dims = check_dimensions(params)
    b = params.body
    return Footprint(b.cg_to_front_axle + dims.front_overhang,
                     b.cg_to_rear_axle + dims.rear_overhang, dims.width / 2.0)


def is_closed_loop(manoeuvre: object) -> bool:
    return bool(getattr(manoeuvre, "closed_loop", False))


def closed_loop_driver(manoeuvre: object, params: VehicleParams) -> PathDriver | None:
    """The driver of a closed-loop manoeuvre; None for an open-loop one."""
    return manoeuvre.driver(params) if isinstance(manoeuvre, ClosedLoop) else None


def front_from_states(driver: PathDriver, states: npt.NDArray[np.float64]) -> np.ndarray:
    """δf per step that ``driver`` answers to the body states (steps, 12) of a run: the
    odometry the driver node decodes is ``corner_inputs`` of the state, so these are the
    bits it published (a graph run without a bag recovers its δf from its series)."""
    return np.array([driver.steer(ChassisState(k, *corner_inputs(x)))
                     for k, x in enumerate(np.asarray(states, dtype=np.float64))])
