"""The lockstep exchange of N vehicles, compiled: what ``simulate`` and the batch sweeps run.

Every vehicle runs the lockstep step of docs/architecture.md in the graph's order: each
phase is the kernel the node of that role calls — ``corner_step`` (corner modules),
``take_over`` and ``control_step`` (yaw controllers), ``gyro_reading`` and the plant's
``corner_inputs``/``rk4_into`` (chassis, ``RigidBodyPlant``) — and each corner's angle is
read as it comes off the wire (``steer_angle_on_wire``), so a vehicle here computes the bits
a node graph computes (tests compare the digests). Vehicles are independent and run in
parallel over the cores (``prange``); the per-step loop allocates nothing but the LQG
estimate update.

What the graph has and this loop leaves out: the watchdogs. In-process every command arrives
on time, so the command in force is always the one of the previous step (a rear corner that
never got one holds 0 rad, which is also the watchdog's neutral).

Inputs are stacked over a leading vehicle axis; ``Batch.stack`` builds them from per-vehicle
``Vehicle`` packs, and ``run`` returns per vehicle the recorded series
(``acm_vehicle_model.series``) and one controller row per step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import numpy.typing as npt

from acm_corner_modules.corner_module import corner_step
from acm_vehicle_model.actuator import saturate_command
from acm_vehicle_model.chassis import N_STATES, corner_inputs, rk4_into
from acm_vehicle_model.corners import axle_angle
from acm_vehicle_model.geometry import steer_angle_on_wire
from acm_vehicle_model.jit import kernel, parallel_kernel, prange
from acm_vehicle_model.series import N_COLUMNS, record_row
from yaw_controller.controllers import control_step, take_over

from .chassis_sim import gyro_reading

Array = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
# Controller row per step: active controller index (-1: none), δr, Ψ̇des, ΔΨ̇, β̂.
N_CONTROL = 5


@dataclass
class Vehicle:
    """One vehicle's inputs (arrays without the vehicle axis)."""

    chassis: Array  # chassis_params
    corners: Array  # (4, N_CORNER_PARAMS) corner_params
    actuators: Array  # (4, 3) gain, max step, max angle of each corner's ActuatorStep
    x0: Array  # (12,) initial state
    front: Array  # (steps + 1,) driver's δf per step
    yaw_noise: Array  # (steps + 1,) gyro noise added to r per step
    fault_kind: IntArray  # (4,) FaultKind.code
    fault_value: Array  # (4,)
    fault_step: IntArray  # (4,) first step the fault acts in
    law: IntArray  # (C,) per controller: P_LAW or LQG_LAW
    n_estimate: IntArray  # (C,) LQG estimate size (0 for P)
    p_gain: Array  # (C,)
    ad: Array  # (C, n, n), zero-padded to the largest n of the batch
    bd: Array  # (C, n, 2)
    lq: Array  # (C, n)
    beta_row: Array  # (C, n)
    ref: Array  # (C, 4): ref_a, Kr, handover decay, max angle
    handovers: IntArray  # (H, 3): step, controller becoming active, previous (-1: none)
    dt_ns: int
    substeps: int


def pad_stack(values: Sequence[npt.ArrayLike], fill: float = 0, shape: tuple[int, ...] = ()
              ) -> npt.NDArray[Any]:
    """Stack arrays of one rank along a new leading axis, padded with ``fill`` to the largest
    size (at least ``shape``) in every dimension."""
    arrays = [np.asarray(v) for v in values]
    dims = [a.shape for a in arrays] + ([shape] if shape else [])
    size = tuple(max(d) for d in zip(*dims, strict=True)) if dims else shape
    dtype = arrays[0].dtype if arrays else np.float64
    out = np.full((len(arrays), *size), fill, dtype=dtype)
    for i, a in enumerate(arrays):
        index: tuple[int | slice, ...] = (i, *(slice(0, n) for n in a.shape))
        out[index] = a
    return out


@dataclass
class Batch:
    """``Vehicle`` fields stacked over a leading vehicle axis (padded where sizes differ)."""

    arrays: dict[str, Any]

    @classmethod
    def stack(cls, vehicles: Sequence[Vehicle]) -> Batch:
        if not vehicles:
            raise ValueError("batch: no vehicles")
        steps = {len(v.front) for v in vehicles}
        if len(steps) != 1:
            raise ValueError(f"batch: every vehicle needs the same step count, got {steps}")
        # Padded handover rows never fire (step -1); padded controllers are never active.
        return cls({f.name: pad_stack([getattr(v, f.name) for v in vehicles],
                                      fill=-1 if f.name == "handovers" else 0)
                    for f in fields(Vehicle)})

    def __len__(self) -> int:
        return len(self.arrays["x0"])


def run(batch: Batch) -> tuple[Array, Array]:
    """(series (N, steps+1, N_COLUMNS), control (N, steps+1, N_CONTROL)) of every vehicle."""
    a = batch.arrays
    n, steps = a["front"].shape
    series = np.full((n, steps, N_COLUMNS), np.nan)
    control = np.full((n, steps, N_CONTROL), np.nan)
    _run_all(a["chassis"], a["corners"], a["actuators"], a["x0"], a["front"], a["yaw_noise"],
             a["fault_kind"], a["fault_value"], a["fault_step"], a["law"], a["n_estimate"],
             a["p_gain"], a["ad"], a["bd"], a["lq"], a["beta_row"], a["ref"], a["handovers"],
             a["dt_ns"], a["substeps"], series, control)
    return series, control


@parallel_kernel
def _run_all(chassis: Array, corners: Array, actuators: Array, x0: Array, front: Array,
             yaw_noise: Array, fault_kind: IntArray, fault_value: Array, fault_step: IntArray,
             law: IntArray, n_estimate: IntArray, p_gain: Array, ad: Array, bd: Array,
             lq: Array, beta_row: Array, ref: Array, handovers: IntArray, dt_ns: IntArray,
             substeps: IntArray, series: Array, control: Array) -> None:
    for v in prange(x0.shape[0]):
        run_vehicle(chassis[v], corners[v], actuators[v], x0[v], front[v], yaw_noise[v],
                    fault_kind[v], fault_value[v], fault_step[v], law[v], n_estimate[v],
                    p_gain[v], ad[v], bd[v], lq[v], beta_row[v], ref[v], handovers[v],
                    dt_ns[v], substeps[v], series[v], control[v])


@kernel
def run_vehicle(chassis: Array, corners: Array, actuators: Array, x0: Array, front: Array,
                yaw_noise: Array, fault_kind: IntArray, fault_value: Array,
                fault_step: IntArray, law: IntArray, n_estimate: IntArray, p_gain: Array,
                ad: Array, bd: Array, lq: Array, beta_row: Array, ref: Array,
                handovers: IntArray, dt_ns: int, substeps: int, series: Array,
                control: Array) -> None:
    """One vehicle's whole run, in the exchange order of ``inprocess``."""
    steps = front.shape[0] - 1
    dt = dt_ns * 1e-9
    x = x0.copy()
    angles = np.zeros(4)
    commands = np.zeros(4)
    stuck = np.full(4, math.nan)
    loads = np.zeros((4, 3))
    fn = fy = 0.0
    forces = np.empty((4, 3))
    scratch = np.empty((5, N_STATES))
    n_ctrl = law.shape[0]
    z = np.zeros((n_ctrl, ad.shape[1]))
    mem = np.zeros((n_ctrl, 3))
    last = np.zeros(n_ctrl)
    have_last = np.zeros(n_ctrl, dtype=np.bool_)
    active = -1
    h = 0
    for k in range(steps + 1):
        # Corners (corner_step, as each corner node): actuator over [t_{k-1}, t_k] with the
        # command in force, then the forces for the state of step k; the chassis and the
        # controllers read each angle as it comes off the wire.
        position, orientation, velocity, omega = corner_inputs(x)
        for i in range(4):
            angles[i], stuck[i], fn, fy = corner_step(
                k, k > 0, angles[i], stuck[i], commands[i], fault_kind[i], fault_value[i],
                fault_step[i], actuators[i, 0], actuators[i, 1], actuators[i, 2], corners[i],
                position, orientation, velocity, omega)
            loads[i, 0], loads[i, 1], loads[i, 2] = steer_angle_on_wire(angles[i]), fn, fy
        record_row(series[k], (k * dt_ns) * 1e-9, x, loads)
        # Controllers (take_over and control_step, as each controller node): hand over where
        # scheduled, then every controller steps (hot standby).
        while h < handovers.shape[0] and handovers[h, 0] == k:
            new, previous = handovers[h, 1], handovers[h, 2]
            take_over(mem[new], last[previous] if previous >= 0 and have_last[previous]
                      else math.nan)
            active = new
            h += 1
        rear_angle = axle_angle(loads[2, 0], loads[3, 0])
        yaw_rate = gyro_reading(x[11], yaw_noise[k])
        for c in range(n_ctrl):
            m = n_estimate[c]
            command, desired, error, beta = control_step(
                law[c], p_gain[c], ad[c, :m, :m], bd[c, :m], lq[c, :m], beta_row[c, :m],
                z[c, :m], mem[c], ref[c, 0], ref[c, 1], ref[c, 2], ref[c, 3], yaw_rate,
                front[k], rear_angle)
            last[c] = command
            have_last[c] = True
            if c == active:
                control[k, 0] = c
                control[k, 1], control[k, 2], control[k, 3] = command, desired, error
                control[k, 4] = beta
        if k == steps:
            break
        # Plant (RigidBodyPlant.integrate, as the chassis node): loads held over the step.
        rk4_into(chassis, x, loads, dt, substeps, forces, scratch)
        # The commands of step k, in force from step k+1 (saturated as CornerModule does).
        for i in range(2):
            commands[i] = saturate_command(front[k], actuators[i, 2])
        if active >= 0:
            for i in range(2, 4):
                commands[i] = saturate_command(last[active], actuators[i, 2])
