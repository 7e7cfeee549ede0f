"""What a manoeuvre asks of the full corner (pure core): the road (grade, bank, friction per
corner) and the driver's wheel-torque requests each step — its pedals where it has them
(``pedals(t)``: straight braking, μ-split), else speed holding at the run's speed.

A manoeuvre's road keys: ``grade`` (tan of the angle, > 0 uphill along the start heading),
``bank`` [rad, > 0: the road rises to the left]; a manoeuvre with ``friction(corner)`` sets
the road's μ under each corner, replacing the vehicle's (``--mu``) there; ``start_speed``
[m/s] the speed it starts at (else the run's; the run's speed stays the speed the driver
holds and the controllers' design speed).
"""

from __future__ import annotations

import math
from collections.abc import Callable

from acm_vehicle_model.corners import Corner
from acm_vehicle_model.exchange import ChassisState
from acm_vehicle_model.jit import kernel
from acm_vehicle_model.params import VehicleParams
from acm_vehicle_model.rigid_body import Road

from .pedals import corner_requests
from .speed_hold import SpeedHold

Requests = tuple[float, float, float, float]
TorqueDriver = Callable[[int, ChassisState], Requests]


def road(manoeuvre: object) -> Road:
    return Road(float(getattr(manoeuvre, "grade", 0.0)), float(getattr(manoeuvre, "bank", 0.0)))


def start_speed(manoeuvre: object) -> float | None:
    """The speed [m/s] a free-speed manoeuvre starts at (``start_speed``: 0 from rest), or
    None: the run's speed."""
    speed = getattr(manoeuvre, "start_speed", None)
    return None if speed is None else float(speed)


def front_toe(manoeuvre: object, t: float) -> float:
    """The manoeuvre's front toe at time t [rad] (``toe(t)``: maximum toe braking, the
    ACM's third brake; the front wheels steer δf − toe (left) and δf + toe (right)), else 0."""
    toe = getattr(manoeuvre, "toe_at", None)
    return float(toe(t)) if callable(toe) else 0.0


@kernel
def toe_angles(angle: float, toe: float) -> tuple[float, float]:
    """(left, right) front wheel angles [rad] for the axle's ``angle`` toed in by ``toe``
    (the driver node and both engines); without toe the axle's own bits (−0.0 stays)."""
    if toe == 0.0:
        return angle, angle
    return angle - toe, angle + toe


def friction(manoeuvre: object, corner: Corner) -> float | None:
    """The road's μ under ``corner`` where the manoeuvre sets it, else None (the vehicle's)."""
    of = getattr(manoeuvre, "friction", None)
    return float(of(corner)) if callable(of) else None


def pedal_requests(manoeuvre: object, params: VehicleParams, step: int) -> Requests | None:
    """The four requests of the manoeuvre's pedals at step k; None where the driver holds
    the speed instead (a manoeuvre without ``pedals``, or whose ``pedals(t)`` is None)."""
    pedals = getattr(manoeuvre, "pedals", None)
    if not callable(pedals):
        return None
    pressed = pedals(step * params.simulation.dt_ns * 1e-9)
    return None if pressed is None else corner_requests(params, *pressed)


def torque_driver(manoeuvre: object, params: VehicleParams) -> TorqueDriver:
    """The driver's four wheel-torque requests for step k, from the odometry of step k:
    the pedals where the manoeuvre presses them, else speed holding (its integral runs on
    the steps it holds); a closed-loop course that coasts (``release_x``) releases the
    throttle once the CG is that far along x, and coasts from then on."""
    hold = SpeedHold.create(params)
    release = getattr(manoeuvre, "release_x", None)
    release_x = float(release(params)) if callable(release) else math.inf
    coasting = False

    def requests(step: int, state: ChassisState) -> Requests:
        nonlocal coasting
        coasting = coasting or state.position[0] >= release_x
        if coasting:
            return corner_requests(params, 0.0, 0.0)
        pressed = pedal_requests(manoeuvre, params, step)
        if pressed is not None:
            return pressed
        torque = hold.request(state.linear_velocity[0])
        return torque, torque, torque, torque
    return requests
