"""The lockstep exchange of N vehicles, compiled: what ``simulate`` and the batch sweeps run.

Every vehicle runs ``lockstep.exchange_step`` — the kernels the nodes call, in the graph's
order — between the plant's ``corner_inputs`` and its integration (``rk4_into``, the kernels
of ``RigidBodyPlant``), so a vehicle here computes the bits a node graph computes (tests
compare the digests). Vehicles are independent and run in parallel over the cores
(``prange``); the per-step loop allocates nothing but the LQG estimate update.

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

from acm_vehicle_model.chassis import N_STATES, corner_inputs, rk4_into
from acm_vehicle_model.jit import kernel, parallel_kernel, prange
from acm_vehicle_model.series import N_COLUMNS, record_row

from .lockstep import N_CONTROL, exchange_step

Array = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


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
    """One vehicle's whole run: the plant (``RigidBodyPlant``'s kernels) around
    ``exchange_step``."""
    steps = front.shape[0] - 1
    dt = dt_ns * 1e-9
    x = x0.copy()
    angles = np.zeros(4)
    commands = np.zeros(4)
    stuck = np.full(4, math.nan)
    loads = np.zeros((4, 3))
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
        h, active = exchange_step(
            k, corner_inputs(x), x[11], yaw_noise[k], front[k], corners, actuators,
            fault_kind, fault_value, fault_step, angles, stuck, commands, loads, law,
            n_estimate, p_gain, ad, bd, lq, beta_row, ref, z, mem, last, have_last,
            handovers, h, active, control[k])
        record_row(series[k], (k * dt_ns) * 1e-9, x, loads)
        if k == steps:
            break
        rk4_into(chassis, x, loads, dt, substeps, forces, scratch)
