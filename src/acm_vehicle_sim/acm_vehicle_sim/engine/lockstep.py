"""The lockstep exchange of one vehicle, compiled: every exchange step k in the graph's order
(docs/architecture.md, "One exchange step"), with the kernels the nodes call.

Step k: the plant gives the corners its state (``corner_inputs``, as the chassis node
publishes it); each corner answers (``corner_step``, as each corner node), its angle read as
it comes off the wire (``steer_angle_on_wire``); each controller hands over where scheduled
(``take_over``), schedules its gains (``schedule``) and steps (``control_step``, as each
controller node) on the gyro
(``gyro_reading``, as the chassis node) and the rear axle's angle (``axle_angle``); the
commands of step k are accepted for step k+1 (``saturate_command``, as ``CornerModule``);
the plant integrates with the loads held (``rk4_into``, as ``RigidBodyPlant``).

The phases are calls in one loop rather than a per-step function: a call taking the ~20
state arrays costs their reference counting every step (+20 % on the engine, measured).

What the graph has and this loop leaves out: the watchdogs. In-process every command arrives
on time, so the command in force is always the one of the previous step (a rear corner that
never got one holds 0 rad, which is also the watchdog's neutral).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from acm_corner_modules.corner_module import corner_step, full_corner_step
from acm_corner_modules.corner_wheel import K_RE, W_OMEGA, friction_of
from acm_vehicle_model.actuator import corrected_command, saturate_command
from acm_vehicle_model.corners import axle_angle
from acm_vehicle_model.geometry import steer_angle_on_wire
from acm_vehicle_model.jit import kernel
from acm_vehicle_model.rigid_body import N_STATES, corner_inputs, rk4_into
from acm_vehicle_model.series import record_row, record_wheels
from acm_vehicle_sim.chassis.core import gyro_reading
from driver_scenarios.longitudinal import toe_angles
from driver_scenarios.speed_hold import hold_request
from yaw_controller.controllers import (
    N_MEMORY,
    S_ERROR,
    S_MU,
    S_SPEED,
    S_TORQUE,
    controller_step,
    schedule,
    speed_fade,
    take_over,
)
from yaw_controller.stability import (
    C_FN,
    C_FX,
    C_FY,
    C_HEALTH,
    C_MU,
    C_OMEGA,
    C_REQUEST,
    C_STEER,
    N_CORNER_IN,
)

Array = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
# Controller row per step: active controller index (-1: none), δr, Ψ̇des, ΔΨ̇, β̂, Δδf, the
# torque changes ΔT of the four corners (FL..RR), and the friction estimate μ̂ it used (NaN:
# a law that reads none).
N_CONTROL = 11


@kernel
def run_vehicle(chassis: Array, corners: Array, actuators: Array, x0: Array, front: Array,
                yaw_noise: Array, fault_kind: IntArray, fault_value: Array,
                fault_step: IntArray, law: IntArray, n_estimate: IntArray, gains: Array,
                table: Array, speeds_kmh: Array, kr_model: Array, ref: Array,
                handovers: IntArray, dt_ns: int, substeps: int, full: int, wheels: Array,
                wheel_packs: Array, requests: Array, hold: Array, toe: Array,
                stability: Array, fault_health: IntArray, series: Array,
                control: Array) -> None:
    """One vehicle's run (the inputs of ``engine.Vehicle``): ``series`` (steps + 1,
    N_COLUMNS, or N_FULL_COLUMNS with the full corner) and ``control`` (steps + 1,
    N_CONTROL; NaN where no controller acts)."""
    steps = front.shape[0] - 1
    dt = dt_ns * 1e-9
    x = x0.copy()
    angles = np.zeros(4)
    commands = np.zeros(4)
    stuck = np.full(4, math.nan)
    longitudinal = full != 0
    # The full corner: the wheels' states (advanced in place: the caller reads the final
    # ones, energies included), the torque requests in force, the driver's speed-holding
    # integral (it holds the speed at the steps whose ``requests`` are NaN).
    torques = np.zeros(4)
    integral = hold[1] if longitudinal else 0.0
    loads = np.zeros((4, 4 if longitudinal else 3))
    forces = np.empty((5, 3))
    scratch = np.empty((5, N_STATES))
    n_ctrl = law.shape[0]
    z = np.zeros((n_ctrl, n_estimate.max() if n_ctrl else 0))
    gains = gains.copy()  # scheduled at every step with free speed
    # (the check outside the loop: a call with four array views costs the held engine 25 %)
    scheduled = np.array([longitudinal and not math.isnan(speeds_kmh[c, 0])
                          if speeds_kmh.shape[1] else False for c in range(n_ctrl)])
    mem = np.zeros((n_ctrl, N_MEMORY))
    mem[:, S_SPEED] = math.nan
    mem[:, S_MU] = math.nan
    mem[:, S_ERROR] = math.nan
    last = np.full(n_ctrl, math.nan)  # each controller's command of the step before
    last_correction = np.full(n_ctrl, math.nan)  # and its front correction
    last_torques = np.zeros((n_ctrl, 4))  # and its torque changes
    ci = np.full((4, N_CORNER_IN), math.nan)  # the corners' inputs of the stability laws
    driver = np.zeros(4)  # the driver's torque requests of the step
    active = -1
    h = 0
    for k in range(steps + 1):
        # Corners: actuator over [t_{k-1}, t_k] with the command in force, then the forces.
        position, orientation, velocity, omega = corner_inputs(x)
        for i in range(4):
            if longitudinal:
                angles[i], stuck[i], fn, fx, fy = full_corner_step(
                    k, k > 0, angles[i], stuck[i], commands[i], fault_kind[i],
                    fault_value[i], fault_step[i], actuators[i, 0], actuators[i, 1],
                    actuators[i, 2], corners[i], position, orientation, velocity, omega,
                    wheels[i], wheel_packs[i], torques[i], dt)
                loads[i, 3] = fx
            else:
                angles[i], stuck[i], fn, fy = corner_step(
                    k, k > 0, angles[i], stuck[i], commands[i], fault_kind[i],
                    fault_value[i], fault_step[i], actuators[i, 0], actuators[i, 1],
                    actuators[i, 2], corners[i], position, orientation, velocity, omega)
            loads[i, 0], loads[i, 1], loads[i, 2] = steer_angle_on_wire(angles[i]), fn, fy
        record_row(series[k], (k * dt_ns) * 1e-9, x, loads)
        if longitudinal:
            record_wheels(series[k], loads[:, 3], wheels[:, W_OMEGA])
        # Controllers: hand over where scheduled, then every one steps (hot standby).
        while h < handovers.shape[0] and handovers[h, 0] == k:
            new, previous = handovers[h, 1], handovers[h, 2]
            take_over(mem[new], last[previous] if previous >= 0 else math.nan,
                      last_correction[previous] if previous >= 0 else math.nan)
            for i in range(4):
                mem[new, S_TORQUE + i] = last_torques[previous, i] if previous >= 0 else 0.0
            active = new
            h += 1
        if longitudinal:  # the driver's wheel-torque requests of step k, from its odometry
            if math.isnan(requests[k, 0]):  # no pedal: it holds the speed
                torque, integral = hold_request(hold[0], integral, velocity[0], hold[2],
                                                hold[3], hold[4])
                driver[:] = torque
            else:
                driver[:] = requests[k]
        for i in range(4):  # as the corner states carry them
            ci[i, C_STEER], ci[i, C_FN], ci[i, C_FY] = loads[i, 0], loads[i, 1], loads[i, 2]
            if longitudinal:
                ci[i, C_FX], ci[i, C_OMEGA] = loads[i, 3], wheels[i, W_OMEGA]
                ci[i, C_MU] = friction_of(wheels[i])
                ci[i, C_HEALTH] = fault_health[i] if k >= fault_step[i] else 0
                ci[i, C_REQUEST] = driver[i]
            else:
                ci[i, C_FX] = ci[i, C_OMEGA] = ci[i, C_HEALTH] = ci[i, C_REQUEST] = 0.0
        rear_angle = axle_angle(loads[2, 0], loads[3, 0])
        gyro = gyro_reading(x[11], yaw_noise[k])
        # the rear wheels' speed (ControllerInput.wheel_speed), as the rear corners report it
        wheel_speed = (max(wheels[2, W_OMEGA], wheels[3, W_OMEGA]) * wheel_packs[2, K_RE]
                       if longitudinal else math.nan)
        for c in range(n_ctrl):
            m = n_estimate[c]
            fade = speed_fade(mem[c], wheel_speed, ref[c, 5])  # the controller's own dt
            kr = ref[c, 1]
            if scheduled[c]:
                kr = schedule(gains[c], table[c], speeds_kmh[c], kr_model[c], kr, mem[c])
            command, correction, desired, error, beta = controller_step(
                law[c], gains[c], m, z[c, :m], mem[c], stability[c], ci, last_torques[c],
                ref[c, 0], kr, ref[c, 2], ref[c, 3], ref[c, 4], gyro, front[k], rear_angle,
                fade, wheel_speed, ref[c, 5])
            last[c] = command
            last_correction[c] = correction
            if c == active:
                control[k, 0] = c
                control[k, 1], control[k, 2], control[k, 3] = command, desired, error
                control[k, 4], control[k, 5] = beta, correction
                control[k, 6:10] = last_torques[c]
                control[k, 10] = mem[c, S_MU]
        if k == steps:
            break
        # The commands of step k, in force from step k+1.
        correction = last_correction[active] if active >= 0 else 0.0
        # each front wheel's own angle, as the driver sends it: δf ∓ toe (left, right)
        own = toe_angles(front[k], toe[k] if k < toe.shape[0] else 0.0)
        for i in range(2):
            commands[i] = saturate_command(corrected_command(own[i], correction),
                                           actuators[i, 2])
        if active >= 0:
            for i in range(2, 4):
                commands[i] = saturate_command(last[active], actuators[i, 2])
        if longitudinal:  # the driver's requests and the active controller's changes
            for i in range(4):  # (a change of 0 leaves the request's bits, −0.0 too)
                change = last_torques[active, i] if active >= 0 else 0.0
                torques[i] = driver[i] + change if change != 0.0 else driver[i]
        # Plant: integrate to k+1 with the loads of step k held.
        rk4_into(chassis, x, loads, dt, substeps, forces, scratch)
