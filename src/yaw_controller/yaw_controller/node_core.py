"""The controller node's functional core (``controller_node`` is its ROS shell): the controller
core its parameters make, its swap schedule, and the lockstep bookkeeping of the inputs it
collects per exchange step — which steps are complete, which one comes next, which are only
replayed after a cold join, and what a handover takes over from. Plain values in and out.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from acm_vehicle_model.corners import axle_angle
from acm_vehicle_model.exchange import CornerReport, SteerCommand
from acm_vehicle_model.params import VehicleParams
from acm_vehicle_model.reference_model import ReferenceParams, reference_for

from . import user
from .controllers import ControllerInput, YawController, create, warm_up
from .gains import Design

STEP_INPUTS = ("r", "front", "rl", "rr")
_STEP_KEYS = frozenset(STEP_INPUTS)  # a subset test per message: the hot path
# A graph whose controllers act on the wheel torques: every corner's state and the driver's
# requests too (each corner's fields stored before its angle, the requests before REQUESTS).
TORQUE_INPUTS = ("fl", "fr", "requests")
_TORQUE_KEYS = frozenset((*STEP_INPUTS, *TORQUE_INPUTS))
CORNER_FIELDS = ("fx", "fy", "fn", "mu", "health", "omega")
REQUESTS = "requests"
PREVIOUS = "previous"  # input key: the previous controller's command of the step before
PREVIOUS_CORRECTION = "previous_correction"  # and its front correction (front_correction)
PREVIOUS_TORQUES = "previous_torques"  # and its torque changes (wheel_torques; + _0.._3)

Inputs = dict[int, dict[str, float]]  # exchange step -> input key -> value
Schedule = dict[int, tuple[str, bool]]  # exchange step -> (lifecycle state, takes over)


def parse_schedule(items: list[str]) -> Schedule:
    """``["STEP:active[:from]", "STEP:inactive", ...]`` -> {step: (state, takes over)}:
    ``:from`` = another controller was active before, its command is taken over."""
    out: Schedule = {}
    for item in items:
        parts = item.split(":")
        try:
            step = int(parts[0])
        except ValueError:
            step = -1
        if step < 0 or len(parts) not in (2, 3) or parts[1] not in ("active", "inactive") \
                or (len(parts) == 3 and (parts[1] != "active" or parts[2] != "from")):
            raise ValueError(f"schedule: expected 'STEP:active[:from]' or 'STEP:inactive' "
                             f"with STEP >= 0, got {item!r}")
        out[step] = (parts[1], len(parts) == 3)
    return out


def make_core(kind: str, params: VehicleParams, *, design_file: str, p_gain: float, kr: float,
              tau_r: float, handover_time: float, step_budget: float,
              controller_path: str, free_speed: bool = False,
              bounded: bool = False) -> YawController:
    """The controller core of the node's parameters (ParameterError, ValueError if there is
    none): its design from ``design_file``, else from the vehicle (``kr`` 0: its Kr(v)),
    with its grid if the speed is ``free_speed``; ``bounded``: the friction-bounded
    reference."""
    if design_file:
        gains = Design.load(Path(design_file))
        if abs(gains.dt - params.simulation.dt) > 1e-12:
            raise ValueError(f"design_file: designed for dt = {gains.dt:g} s, the graph "
                             f"runs at {params.simulation.dt:g} s")
    else:  # design from the vehicle file (imports python-control: slower start)
        from .schedule import scheduled_design
        ref = ReferenceParams(kr, tau_r) if kr != 0.0 else reference_for(params, tau_r)
        gains = scheduled_design(params, ref=ref, p_gain=p_gain, with_hinf=kind == "hinf",
                                 with_schedule=free_speed)
    limit = params.actuator_rear.max_angle
    if user.is_user_spec(kind):  # imported and constructed now (configure fails else)
        return user.host(kind, gains, params, max_angle=limit, handover_time=handover_time,
                         budget=step_budget,
                         path=[d for d in controller_path.split(os.pathsep) if d])
    core = create(kind, gains, max_angle=limit, handover_time=handover_time, params=params,
                  bounded=bounded)
    warm_up(kind, gains, params)  # kernel loaded now, not at the first step
    return core


def takes_over(schedule: Schedule, step: int) -> bool:
    """Whether a scheduled activation at ``step`` takes over another controller's command."""
    return schedule.get(step) == ("active", True)


def complete(step: int, values: dict[str, float], schedule: Schedule, active: bool,
             front_correction: bool, wheel_torques: bool = False,
             corners: bool = False) -> bool:
    """Whether ``step`` can be answered: all of STEP_INPUTS there (and TORQUE_INPUTS where
    the controller reads every corner: a graph with wheel torques, a bounded reference), and
    for a scheduled takeover by an inactive controller the previous one's command (and
    correction, and torque changes)."""
    if not values.keys() >= (_TORQUE_KEYS if corners or wheel_torques else _STEP_KEYS):
        return False
    takes = not active and takes_over(schedule, step)
    return not takes or (PREVIOUS in values and (
        not front_correction or PREVIOUS_CORRECTION in values) and (
        not wheel_torques or PREVIOUS_TORQUES in values))


def complete_steps(inputs: Inputs, schedule: Schedule, active: bool,
                   front_correction: bool, wheel_torques: bool = False,
                   corners: bool = False) -> list[int]:
    """The steps of ``inputs`` that can be answered (``complete``)."""
    return [s for s, v in inputs.items()
            if complete(s, v, schedule, active, front_correction, wheel_torques, corners)]


def corner_values(corner: str, report: CornerReport) -> list[tuple[str, float]]:
    """The input keys and values of a corner's state that the stability laws read (its
    angle apart: the caller stores it last, it completes the corner)."""
    return [(f"{corner}_fx", report.longitudinal_force), (f"{corner}_fy", report.lateral_force),
            (f"{corner}_fn", report.normal_force), (f"{corner}_mu", report.friction),
            (f"{corner}_health", float(report.health)), (f"{corner}_omega", report.wheel_speed)]


def previous_torques(values: dict[str, float]) -> tuple[float, ...] | None:
    """The previous controller's torque changes a scheduled takeover stored, if any."""
    if PREVIOUS_TORQUES not in values:
        return None
    return tuple(values[f"{PREVIOUS_TORQUES}_{i}"] for i in range(4))


def pop_step(inputs: Inputs, step: int) -> dict[str, float]:
    """The inputs of complete ``step``, removed with those of every step before it: each topic
    arrives in order (reliable), so once a later step is complete, the inputs still missing
    for the steps before it will never come (lost, or sent while nobody answered)."""
    values = inputs.pop(step)
    for old in [s for s in inputs if s < step]:
        del inputs[old]
    return values


def stale(inputs: Inputs, step: int, catching_up: bool) -> bool:
    """While catching up: the chassis has already published a later state, so a command for
    ``step`` would come too late for the corners."""
    return catching_up and any(s > step and "r" in v for s, v in inputs.items())


def reaches(newest: int | None, target: int | None) -> bool:
    """A step ``newest`` at or past ``target`` (neither unknown)."""
    return newest is not None and target is not None and newest >= target


def newest_inputs(inputs: Inputs) -> dict[str, int | None]:
    """The newest step each of STEP_INPUTS arrived for (None: not yet)."""
    return {key: max((s for s, v in inputs.items() if key in v), default=None)
            for key in STEP_INPUTS}


def core_input(step: int, v: dict[str, float]) -> ControllerInput:
    """The core's input of ``step``; with the full corner the rear wheels' speed too (the
    faster one's, as ``controllers.rear_wheel_speed``), and in a graph with wheel torques
    every corner's state and the driver's requests."""
    speed = max(v["rl_speed"], v["rr_speed"]) if "rl_speed" in v and "rr_speed" in v \
        else math.nan
    if REQUESTS not in v:
        return ControllerInput(step, v["r"], v["front"], axle_angle(v["rl"], v["rr"]), speed)
    corners = [CornerReport(step, v[c], 0.0, v[f"{c}_fn"], v[f"{c}_fy"], v[f"{c}_fx"],
                            v[f"{c}_omega"], 0.0, int(v[f"{c}_health"]), v[f"{c}_mu"])
               for c in ("fl", "fr", "rl", "rr")]
    return ControllerInput(step, v["r"], v["front"], axle_angle(v["rl"], v["rr"]), speed,
                           corners, tuple(v[f"{REQUESTS}_{i}"] for i in range(4)))


def scheduled_handover(values: dict[str, float], seen: SteerCommand | None,
                       takes: bool) -> tuple[float, float]:
    """(command, front correction) a scheduled activation hands the core: the previous
    controller's of the step before (else the last command seen) if it ``takes`` over, NaN
    (none: start from the law) if not."""
    previous = values.get(PREVIOUS, math.nan if seen is None else seen.angle)
    correction = values.get(PREVIOUS_CORRECTION, math.nan)
    return (previous if takes else math.nan), (correction if takes else math.nan)


def in_force(seen: SteerCommand | None, step: int, v: dict[str, float]) -> float:
    """The rear command a joiner's first live ``step`` fades from: a live controller's (of
    the step before or later), else the corners' angle on its way to neutral."""
    if seen is not None and seen.step >= step - 1:
        return seen.angle
    return axle_angle(v["rl"], v["rr"])
