"""Exchange step k of the lockstep protocol, after the plant has given the corners its state
and before it integrates: every corner answers, every controller steps, the commands of step
k are accepted for step k+1 (docs/architecture.md, "One exchange step").

The phases are the kernels the nodes call (``corner_step`` in each corner node,
``take_over``/``control_step`` in each controller node, ``gyro_reading`` in the chassis
node); ``exchange_step`` composes them in the graph's order for one vehicle, compiled. It
takes the plant only through what a ``Plant`` gives (the corners' inputs, the true yaw rate)
and leaves ``loads`` for the plant to integrate with — so the compiled engine and any other
plant loop run the same step.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from acm_corner_modules.corner_module import corner_step
from acm_vehicle_model.actuator import saturate_command
from acm_vehicle_model.corners import axle_angle
from acm_vehicle_model.geometry import Quat, Vec3, steer_angle_on_wire
from acm_vehicle_model.jit import kernel
from yaw_controller.controllers import control_step, take_over

from .chassis_sim import gyro_reading

Array = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]
# Controller row per step: active controller index (-1: none), δr, Ψ̇des, ΔΨ̇, β̂.
N_CONTROL = 5


@kernel
def exchange_step(k: int, inputs: tuple[Vec3, Quat, Vec3, Vec3], yaw_rate: float,
                  yaw_noise: float, front: float, corners: Array, actuators: Array,
                  fault_kind: IntArray, fault_value: Array, fault_step: IntArray,
                  angles: Array, stuck: Array, commands: Array, loads: Array,
                  law: IntArray, n_estimate: IntArray, p_gain: Array, ad: Array, bd: Array,
                  lq: Array, beta_row: Array, ref: Array, z: Array, mem: Array, last: Array,
                  have_last: BoolArray, handovers: IntArray, h: int, active: int,
                  control: Array) -> tuple[int, int]:
    """Step ``k`` of one vehicle; updates the corner state (``angles``, ``stuck``,
    ``commands``), ``loads`` (4, 3: δ as read off the wire, F_N, F_y), the controller state
    (``z``, ``mem``, ``last``, ``have_last``) and the ``control`` row (N_CONTROL) in place.
    Returns the next handover row and the active controller (-1: none)."""
    position, orientation, velocity, omega = inputs
    # Corners: actuator over [t_{k-1}, t_k] with the command in force, then the forces.
    for i in range(4):
        angles[i], stuck[i], fn, fy = corner_step(
            k, k > 0, angles[i], stuck[i], commands[i], fault_kind[i], fault_value[i],
            fault_step[i], actuators[i, 0], actuators[i, 1], actuators[i, 2], corners[i],
            position, orientation, velocity, omega)
        loads[i, 0], loads[i, 1], loads[i, 2] = steer_angle_on_wire(angles[i]), fn, fy
    # Controllers: hand over where scheduled, then every one steps (hot standby).
    while h < handovers.shape[0] and handovers[h, 0] == k:
        new, previous = handovers[h, 1], handovers[h, 2]
        take_over(mem[new], last[previous] if previous >= 0 and have_last[previous]
                  else math.nan)
        active = new
        h += 1
    rear_angle = axle_angle(loads[2, 0], loads[3, 0])
    gyro = gyro_reading(yaw_rate, yaw_noise)
    for c in range(law.shape[0]):
        m = n_estimate[c]
        command, desired, error, beta = control_step(
            law[c], p_gain[c], ad[c, :m, :m], bd[c, :m], lq[c, :m], beta_row[c, :m], z[c, :m],
            mem[c], ref[c, 0], ref[c, 1], ref[c, 2], ref[c, 3], gyro, front, rear_angle)
        last[c] = command
        have_last[c] = True
        if c == active:
            control[0] = c
            control[1], control[2], control[3], control[4] = command, desired, error, beta
    # The commands of step k, in force from step k+1 (saturated as CornerModule does).
    for i in range(2):
        commands[i] = saturate_command(front, actuators[i, 2])
    if active >= 0:
        for i in range(2, 4):
            commands[i] = saturate_command(last[active], actuators[i, 2])
    return h, active
