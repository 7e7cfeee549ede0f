"""Corner-module watchdog, command validation and actuator faults (pure core and in-process)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from acm_corner_modules.corner_module import CornerModule
from acm_corner_modules.faults import Fault, FaultKind
from acm_vehicle_model import params as vp
from acm_vehicle_model.corners import Corner
from acm_vehicle_model.rigid_body import initial_state, to_wire

PARAMS = vp.load()
STATE = initial_state(PARAMS)


def drive(module: CornerModule, commands: dict[int, float], steps: int) -> list[float]:
    """Step the module with commands sent for the given steps (lockstep order)."""
    angles = []
    for k in range(steps):
        angles.append(module.step(to_wire(k, STATE)).steer_angle)
        if k in commands:
            module.set_command(commands[k], k)
    return angles


def test_rear_goes_to_neutral_after_the_watchdog_time_within_the_rate_limit() -> None:
    rear = CornerModule(PARAMS, Corner.RL, command_max_age=0.05)
    angles = drive(rear, {k: 0.02 for k in range(100)}, 200)  # commands stop after step 99
    assert angles[100] == pytest.approx(angles[99], abs=1e-4)  # still steering at first
    assert rear.fallback == "neutral" and abs(angles[-1]) < 1e-9
    max_step = PARAMS.actuator_rear.max_rate * PARAMS.simulation.dt
    assert np.max(np.abs(np.diff(angles))) <= max_step + 1e-15
    # the fallback starts only once the command is older than 50 ms = 10 steps
    still = [a for a in angles[100:111]]
    assert min(still) > 0.019
    assert rear.status(200).command_age == pytest.approx(100 * PARAMS.simulation.dt)


def test_front_holds_then_goes_straight() -> None:
    front = CornerModule(PARAMS, Corner.FL, command_max_age=0.05, front_hold_time=0.2)
    angles = drive(front, {k: 0.05 for k in range(50)}, 200)
    dt = PARAMS.simulation.dt
    hold_end = 49 + round(0.05 / dt) + round(0.2 / dt)
    assert angles[hold_end] == pytest.approx(0.05, rel=1e-3)  # held
    assert abs(angles[-1]) < 1e-6 and front.fallback == "neutral"


def test_non_finite_commands_are_rejected_and_out_of_range_saturated() -> None:
    m = CornerModule(PARAMS, Corner.RR)
    m.set_command(0.01, 0)
    for bad in (math.nan, math.inf, -math.inf):
        m.set_command(bad, 1)
    assert m.command == 0.01 and m.rejected_commands == 3
    m.set_command(1.0, 2)
    assert m.command == PARAMS.actuator_rear.max_angle and m.saturated_commands == 1


@pytest.mark.parametrize(
    ("text", "fault"),
    [("stuck@2.5", Fault(FaultKind.STUCK, 0.0, 2.5)),
     ("offset:0.002", Fault(FaultKind.OFFSET, 0.002)),
     ("reduced_rate:0.3@4", Fault(FaultKind.REDUCED_RATE, 0.3, 4.0)),
     ("none", Fault(FaultKind.NONE))],
)
def test_fault_syntax(text: str, fault: Fault) -> None:
    assert Fault.parse(text) == fault


@pytest.mark.parametrize(("text", "message"), [
    ("melted", "unknown kind 'melted'"), ("offset", "offset needs a value"),
    ("reduced_rate:2", "factor in (0, 1]"), ("stuck@-1", "time >= 0"), ("stuck@x", "not KIND"),
])
def test_bad_fault_syntax_names_the_problem(text: str, message: str) -> None:
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace("]", r"\]")):
        Fault.parse(text)


def test_each_fault_kind_acts_from_its_start_time() -> None:
    dt = PARAMS.simulation.dt
    commands = {k: 0.03 for k in range(400)}
    stuck = CornerModule(PARAMS, Corner.RL)
    stuck.set_fault(Fault.parse("stuck@0.1"))
    a = drive(stuck, commands, 400)
    assert a[-1] == a[round(0.1 / dt)] < 0.03  # frozen mid-way
    free = CornerModule(PARAMS, Corner.RL)
    free.set_fault(Fault.parse("free@0.5"))
    assert abs(drive(free, commands, 400)[-1]) < 1e-6  # unpowered: back to neutral
    offset = CornerModule(PARAMS, Corner.RL)
    offset.set_fault(Fault.parse("offset:0.01"))
    assert drive(offset, commands, 400)[-1] == pytest.approx(0.04)
    slow = CornerModule(PARAMS, Corner.RL)
    slow.set_fault(Fault.parse("reduced_rate:0.1"))
    assert np.max(np.diff(drive(slow, commands, 400))) == pytest.approx(
        0.1 * PARAMS.actuator_rear.max_rate * dt)




def test_a_full_corners_torque_request_gives_way_to_none_once_it_is_too_old() -> None:
    """The full corner's watchdog on the wheel-torque request: in force while at most
    ``command_max_age`` old (the step before's, or within 50 ms), then no torque."""
    corner = CornerModule(PARAMS, Corner.FL, longitudinal=True, command_max_age=0.05)
    corner.set_torque_request(-500.0, 0)
    assert corner.torque_in_force(1) == -500.0  # sent for step 0, in force at step 1
    assert corner.torque_in_force(11) == -500.0  # 10 steps = 50 ms old: still in force
    assert corner.torque_in_force(12) == 0.0  # older: the driver went silent, no torque
    corner.set_torque_request(math.nan, 12)  # rejected: the last valid one stays
    assert corner.rejected_torques == 1 and corner.torque_in_force(12) == 0.0
